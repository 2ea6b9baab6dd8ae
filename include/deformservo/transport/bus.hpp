#pragma once
// A small publish/subscribe interface over LCM, so that components and tests do not depend on
// how bytes travel: LcmBus (udpm:// between processes, memq:// inside one), RecordingBus (any
// bus, with everything published through it also written to an LCM log) and LogReplayBus
// (an LCM log read back, as fast as the reader asks, for offline replay).
//
// A bus is used from one thread: publish, subscribe and handle are not synchronised.

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <deformservo/transport/translation.hpp>

namespace deformservo {

/// A message as received; the bytes are valid only during the handler call.
struct ReceivedMessage {
  std::string_view channel;
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;
  /// Receive time, microseconds since the Unix epoch (for a log: the event's timestamp).
  std::int64_t recv_utime = 0;
};

/// Who publishes on a bus: every Publisher stamps it into header.run_id / header.source, every
/// Subscriber drops messages of another run_id.
struct BusIdentity {
  std::int64_t run_id = 0;  ///< the run (the launcher picks one; 0: by hand, or embedded)
  std::int64_t source = 0;  ///< this publisher: the process id, 0 inside an embedded run
  bool any_run = false;     ///< take every run's messages (a log read back)
};

/// A fresh random run id (> 0) for BusIdentity::run_id.
std::int64_t newRunId();

/// Why a received message was dropped.
enum class DropKind {
  kUndecodable,       ///< wrong type, truncated, counts beyond the limits, bad values
  kOtherRun,          ///< header.run_id is another run's
  kForeignPublisher,  ///< another source than the channel's publisher
  kRefused,           ///< decodes, but does not fit this run (the subscriber's check)
};
const char* toString(DropKind kind);

class Bus {
 public:
  using Handler = std::function<void(const ReceivedMessage&)>;
  using SubscriptionId = int;

  virtual ~Bus() = default;

  /// Sends size bytes on channel; false when the transport refused them.
  virtual bool publish(std::string_view channel, const void* data, std::size_t size) = 0;
  /// Calls handler for every message on channel. LCM buses take channel as a regular
  /// expression matched against the whole name (".*" is every channel).
  virtual SubscriptionId subscribe(std::string_view channel, Handler handler) = 0;
  virtual void unsubscribe(SubscriptionId id) = 0;
  /// Waits up to timeout for a message, then dispatches it and the others already waiting
  /// (LcmBus: at most 1000). Returns how many were dispatched (0: timeout), or -1 on error or
  /// end of log.
  virtual int handle(std::chrono::milliseconds timeout) = 0;

  void setIdentity(const BusIdentity& identity) { identity_ = identity; }
  const BusIdentity& identity() const { return identity_; }

  /// Dropped messages of one channel, source and kind.
  struct DropCount {
    std::string channel;
    std::int64_t source = -1;  ///< -1: not known (the message did not decode)
    DropKind kind = DropKind::kUndecodable;
    std::int64_t count = 0;
    std::string last_reason;
  };
  /// Received messages dropped by the Subscribers (none reaches a callback), in all.
  std::int64_t droppedCount() const { return dropped_; }
  /// "<channel>: <reason>" of the last dropped message, or empty.
  const std::string& lastDropReason() const { return last_drop_; }
  /// The drops per channel, source and kind, in the order first seen.
  const std::vector<DropCount>& drops() const { return drops_; }
  /// One line per DropCount ("FEATURE_POINTS from 4242: 3 foreign publisher (last: ...)"),
  /// or "none".
  std::string dropSummary() const;
  void countDropped(std::string_view channel, std::int64_t source, DropKind kind,
                    const std::string& reason);

 private:
  BusIdentity identity_;
  std::int64_t dropped_ = 0;
  std::string last_drop_;
  std::vector<DropCount> drops_;
};

/// LCM's default udpm URL, usable on loopback (ttl=0), with a receive buffer large enough for
/// camera images (bench/RESULTS.md, "Transport").
std::string defaultUdpmUrl();

/// Why `url` cannot carry a run (empty: it can): a provider LCM does not have (udpm, mpudpm,
/// tcpq, memq, file), or, when the run is several processes, a bus that joins none (memq://
/// lives in one process, file:// is a log). "" is LCM's default URL.
std::string lcmUrlError(const std::string& url, bool across_processes);

/// A udpm URL of a run's own, so that concurrent runs on one machine do not hear each other
/// (as ROS_DOMAIN_ID): defaultUdpmUrl's group on the first port of 17667..18666 that no other
/// live run holds, held by an advisory lock (/tmp/deformservo-lcm-PORT.lock) for the lease's
/// lifetime; a run that dies frees it. Throws std::runtime_error when every port is taken.
class RunUrlLease {
 public:
  RunUrlLease();
  ~RunUrlLease();
  RunUrlLease(const RunUrlLease&) = delete;
  RunUrlLease& operator=(const RunUrlLease&) = delete;
  const std::string& url() const { return url_; }
  int port() const { return port_; }

 private:
  int fd_ = -1;
  int port_ = 0;
  std::string url_;
};

/// A bus on one LCM instance: "udpm://...", "memq://", or anything LCM's URL accepts.
class LcmBus final : public Bus {
 public:
  /// Throws std::invalid_argument naming the URL when LCM has no such provider
  /// (lcmUrlError) or cannot start on it (udpm: no multicast route).
  explicit LcmBus(const std::string& url);
  ~LcmBus() override;
  LcmBus(const LcmBus&) = delete;
  LcmBus& operator=(const LcmBus&) = delete;

  bool publish(std::string_view channel, const void* data, std::size_t size) override;
  SubscriptionId subscribe(std::string_view channel, Handler handler) override;
  void unsubscribe(SubscriptionId id) override;
  int handle(std::chrono::milliseconds timeout) override;

  /// Messages LCM queues per subscription before it drops (LCM's default is 30).
  void setQueueCapacity(int messages);
  const std::string& url() const { return url_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string url_;
};

/// Appends events to an LCM log file (readable by lcm-logplayer and Python's lcm.EventLog).
class LogWriter {
 public:
  /// Throws std::runtime_error naming the path when the file cannot be created.
  explicit LogWriter(const std::string& path);
  ~LogWriter();
  LogWriter(const LogWriter&) = delete;
  LogWriter& operator=(const LogWriter&) = delete;

  /// timestamp: microseconds (wall clock, or the run clock for a deterministic log).
  bool write(std::int64_t timestamp, std::string_view channel, const void* data, std::size_t size);
  std::int64_t eventCount() const { return events_; }
  void flush();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::int64_t events_ = 0;
};

/// Microseconds since the Unix epoch.
std::int64_t wallClockUtime();

/// Forwards to an inner bus and writes everything published through it to a log.
class RecordingBus final : public Bus {
 public:
  using Clock = std::function<std::int64_t()>;
  /// clock stamps the log events (default: wall clock). Both references must outlive this.
  RecordingBus(Bus& inner, LogWriter& log, Clock clock = wallClockUtime);

  bool publish(std::string_view channel, const void* data, std::size_t size) override;
  SubscriptionId subscribe(std::string_view channel, Handler handler) override;
  void unsubscribe(SubscriptionId id) override;
  int handle(std::chrono::milliseconds timeout) override;

 private:
  Bus& inner_;
  LogWriter& log_;
  Clock clock_;
};

/// Plays an LCM log back: each handle() dispatches the next event to the subscribers of its
/// channel (exact channel names here, no regular expressions; "" or ".*" is every channel).
/// The timeout is ignored: replay is as fast as the caller. publish() is refused. Its
/// subscribers take the messages of whatever run the log holds (BusIdentity::any_run).
class LogReplayBus final : public Bus {
 public:
  /// Throws std::runtime_error naming the path when the file cannot be read.
  explicit LogReplayBus(const std::string& path);
  ~LogReplayBus() override;
  LogReplayBus(const LogReplayBus&) = delete;
  LogReplayBus& operator=(const LogReplayBus&) = delete;

  bool publish(std::string_view channel, const void* data, std::size_t size) override;
  SubscriptionId subscribe(std::string_view channel, Handler handler) override;
  void unsubscribe(SubscriptionId id) override;
  /// 1 when an event was read (dispatched or not), -1 at the end of the log.
  int handle(std::chrono::milliseconds timeout) override;

  bool atEnd() const { return at_end_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::map<SubscriptionId, std::pair<std::string, Handler>> handlers_;
  SubscriptionId next_id_ = 1;
  bool at_end_ = false;
};

/// Sends values of one type on one channel; numbers them with header.seq = 0, 1, 2, ... and
/// stamps the bus's identity (run_id, source).
template <typename T>
class Publisher {
 public:
  Publisher(Bus& bus, std::string channel) : bus_(bus), channel_(std::move(channel)) {}

  /// Encodes value with its header.utime and this publisher's next seq, and sends it. false
  /// (nothing sent, *error says why) for a value that validate() refuses or a bus error.
  bool publish(const T& value, std::string* error = nullptr) {
    if (!toMessage(value, &msg_, error)) return false;
    msg_.header.seq = seq_;
    msg_.header.run_id = bus_.identity().run_id;
    msg_.header.source = bus_.identity().source;
    const int n = msg_.getEncodedSize();
    bytes_.resize(static_cast<std::size_t>(n));
    if (msg_.encode(bytes_.data(), 0, n) != n ||
        !bus_.publish(channel_, bytes_.data(), bytes_.size())) {
      if (error) *error = "publish on " + channel_ + " failed";
      return false;
    }
    ++seq_;
    return true;
  }
  std::int64_t nextSeq() const { return seq_; }
  const std::string& channel() const { return channel_; }

 private:
  Bus& bus_;
  std::string channel_;
  LcmType<T> msg_;
  std::vector<std::uint8_t> bytes_;
  std::int64_t seq_ = 0;
};

/// Receives values of one type from one channel. Dropped, counted here and on the bus
/// (Bus::countDropped) and never passed to the callback: a message that does not decode, one
/// of another run (header.run_id), one from a foreign publisher (a source other than the first
/// this subscriber heard, unless it takes every source: STATUS), and one that the check
/// refuses (e.g. another marker count than the run's).
template <typename T>
class Subscriber {
 public:
  using Callback = std::function<void(const T&)>;
  /// true to take the value; false (with *why) to drop it as not fitting the run.
  using Check = std::function<bool(const T&, std::string* why)>;
  enum class Sources { kOne, kAny };

  Subscriber(Bus& bus, std::string channel, Callback callback = {}, Check check = {},
             Sources sources = Sources::kOne)
      : bus_(bus),
        channel_(std::move(channel)),
        callback_(std::move(callback)),
        check_(std::move(check)),
        sources_(sources) {
    id_ = bus_.subscribe(channel_, [this](const ReceivedMessage& m) { onMessage(m); });
  }
  ~Subscriber() { bus_.unsubscribe(id_); }
  Subscriber(const Subscriber&) = delete;
  Subscriber& operator=(const Subscriber&) = delete;

  /// The last value received, or nullptr before the first.
  const T* latest() const { return received_ > 0 ? &value_ : nullptr; }
  std::int64_t received() const { return received_; }
  std::int64_t dropped() const { return dropped_; }
  const std::string& lastError() const { return last_error_; }
  /// The channel's publisher (header.source of the first message taken), or -1.
  std::int64_t publisher() const { return publisher_; }

 private:
  void drop(std::int64_t source, DropKind kind) {
    ++dropped_;
    bus_.countDropped(channel_, source, kind, last_error_);
  }
  void onMessage(const ReceivedMessage& m) {
    const DecodeResult r = decode<T>(m.data, m.size, &msg_, &incoming_, &last_error_);
    if (r != DecodeResult::kOk) return drop(-1, DropKind::kUndecodable);
    const Header& h = incoming_.header;
    if (!bus_.identity().any_run && h.run_id != bus_.identity().run_id) {
      last_error_ = "from run " + std::to_string(h.run_id) + ", this is run " +
                    std::to_string(bus_.identity().run_id);
      return drop(h.source, DropKind::kOtherRun);
    }
    if (sources_ == Sources::kOne && publisher_ >= 0 && h.source != publisher_) {
      last_error_ = "foreign publisher " + std::to_string(h.source) + ", the channel's is " +
                    std::to_string(publisher_);
      return drop(h.source, DropKind::kForeignPublisher);
    }
    if (check_ && !check_(incoming_, &last_error_)) return drop(h.source, DropKind::kRefused);
    if (publisher_ < 0) publisher_ = h.source;
    std::swap(value_, incoming_);
    ++received_;
    if (callback_) callback_(value_);
  }

  Bus& bus_;
  std::string channel_;
  Callback callback_;
  Check check_;
  Sources sources_;
  Bus::SubscriptionId id_ = 0;
  LcmType<T> msg_;
  T incoming_;
  T value_;
  std::int64_t received_ = 0;
  std::int64_t dropped_ = 0;
  std::int64_t publisher_ = -1;
  std::string last_error_;
};

}  // namespace deformservo
