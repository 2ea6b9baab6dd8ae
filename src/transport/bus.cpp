#include <fcntl.h>
#include <random>
#include <stdexcept>
#include <sys/file.h>
#include <unistd.h>
#include <utility>

#include <lcm/lcm-cpp.hpp>

#include <deformservo/transport/bus.hpp>

namespace deformservo {

const char* toString(DropKind kind) {
  switch (kind) {
    case DropKind::kUndecodable:
      return "undecodable";
    case DropKind::kOtherRun:
      return "other run";
    case DropKind::kForeignPublisher:
      return "foreign publisher";
    case DropKind::kRefused:
      return "refused";
  }
  return "unknown";
}

void Bus::countDropped(std::string_view channel, std::int64_t source, DropKind kind,
                       const std::string& reason) {
  ++dropped_;
  last_drop_ = std::string(channel) + ": " + reason;
  // Bounded: a flood from ever new sources is counted under "?" beyond the first entries.
  constexpr std::size_t kMaxEntries = 32;
  for (int pass = 0; pass < 2; ++pass) {
    for (DropCount& d : drops_) {
      if (d.channel == channel && d.source == source && d.kind == kind) {
        ++d.count;
        d.last_reason = reason;
        return;
      }
    }
    if (drops_.size() < kMaxEntries || source == -1) break;
    source = -1;
  }
  drops_.push_back({std::string(channel), source, kind, 1, reason});
}

std::int64_t newRunId() {
  std::random_device rd;
  std::int64_t id = 0;
  while (id == 0) id = static_cast<std::int64_t>((std::uint64_t{rd()} << 32 | rd()) >> 1);
  return id;
}

std::string Bus::dropSummary() const {
  if (drops_.empty()) return "none";
  std::string out;
  for (const DropCount& d : drops_) {
    if (!out.empty()) out += "; ";
    out += d.channel + " from " + (d.source < 0 ? std::string("?") : std::to_string(d.source)) +
           ": " + std::to_string(d.count) + " " + toString(d.kind) + " (last: " + d.last_reason +
           ")";
  }
  return out;
}

std::string lcmUrlError(const std::string& url, bool across_processes) {
  if (url.empty()) return {};  // LCM's own default (its $LCM_DEFAULT_URL, else udpm)
  const std::size_t sep = url.find("://");
  const std::string provider = sep == std::string::npos ? std::string() : url.substr(0, sep);
  if (provider != "udpm" && provider != "mpudpm" && provider != "tcpq" && provider != "memq" &&
      provider != "file") {
    return "'" + url + "' is no LCM URL: expected udpm://GROUP:PORT[?options] (or mpudpm://, " +
           "tcpq://, memq://, file://)";
  }
  if (across_processes && (provider == "memq" || provider == "file")) {
    return "'" + url + "' joins no processes (" +
           (provider == "memq" ? "memq:// is the bus of one process"
                               : "file:// reads or writes a log") +
           "): the processes need udpm://GROUP:PORT (deformservo-embedded runs them in one)";
  }
  return {};
}

std::string defaultUdpmUrl() {
  // 4 MiB: the largest receive buffer an unprivileged process gets here (net.core.rmem_max);
  // see bench/RESULTS.md, "Transport".
  return "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304";
}

RunUrlLease::RunUrlLease() {
  for (int port = 17667; port < 18667; ++port) {
    const std::string path = "/tmp/deformservo-lcm-" + std::to_string(port) + ".lock";
    const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
    if (fd < 0) continue;
    if (::flock(fd, LOCK_EX | LOCK_NB) == 0) {
      fd_ = fd;
      port_ = port;
      url_ = "udpm://239.255.76.67:" + std::to_string(port) + "?ttl=0&recv_buf_size=4194304";
      return;
    }
    ::close(fd);
  }
  throw std::runtime_error(
      "RunUrlLease: every LCM port of 17667..18666 is held by a live run; give --lcm-url");
}

RunUrlLease::~RunUrlLease() {
  if (fd_ >= 0) ::close(fd_);  // closing releases the lock
}

std::int64_t wallClockUtime() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// ---------------------------------------------------------------- LcmBus

struct LcmBus::Impl {
  struct Entry {
    Handler handler;
    lcm::Subscription* subscription = nullptr;
  };

  explicit Impl(const std::string& url) : lcm(url) {}

  static void dispatch(const lcm::ReceiveBuffer* rbuf, const std::string& channel, Entry* e) {
    ReceivedMessage m;
    m.channel = channel;
    m.data = static_cast<const std::uint8_t*>(rbuf->data);
    m.size = rbuf->data_size;
    m.recv_utime = rbuf->recv_utime;
    e->handler(m);
  }

  lcm::LCM lcm;
  std::map<SubscriptionId, std::unique_ptr<Entry>> entries;
  SubscriptionId next_id = 1;
  int queue_capacity = 0;  // 0: LCM's default
};

namespace {
/// The URL, refused before LCM sees it when it has no such provider (LCM would print its own
/// error and fail).
const std::string& knownLcmUrl(const std::string& url) {
  const std::string why = lcmUrlError(url, false);
  if (!why.empty()) throw std::invalid_argument("LCM could not start: " + why);
  return url;
}
}  // namespace

LcmBus::LcmBus(const std::string& url)
    : impl_(std::make_unique<Impl>(knownLcmUrl(url))), url_(url) {
  if (!impl_->lcm.good()) {
    // A URL LCM cannot start on is bad input (exit 2).
    throw std::invalid_argument("LCM could not start on '" + url + "'" +
                                (url.rfind("udpm://", 0) == 0
                                     ? " (udpm needs a multicast route: ip route add "
                                       "224.0.0.0/4 dev lo)"
                                     : ""));
  }
}

LcmBus::~LcmBus() {
  for (auto& [id, e] : impl_->entries) impl_->lcm.unsubscribe(e->subscription);
}

bool LcmBus::publish(std::string_view channel, const void* data, std::size_t size) {
  if (size > static_cast<std::size_t>(INT32_MAX)) return false;
  return impl_->lcm.publish(std::string(channel), data, static_cast<unsigned int>(size)) == 0;
}

Bus::SubscriptionId LcmBus::subscribe(std::string_view channel, Handler handler) {
  auto e = std::make_unique<Impl::Entry>();
  e->handler = std::move(handler);
  e->subscription = impl_->lcm.subscribeFunction(std::string(channel), &Impl::dispatch, e.get());
  if (e->subscription == nullptr) {
    throw std::runtime_error("LCM could not subscribe to '" + std::string(channel) + "'");
  }
  if (impl_->queue_capacity > 0) e->subscription->setQueueCapacity(impl_->queue_capacity);
  const SubscriptionId id = impl_->next_id++;
  impl_->entries.emplace(id, std::move(e));
  return id;
}

void LcmBus::unsubscribe(SubscriptionId id) {
  auto it = impl_->entries.find(id);
  if (it == impl_->entries.end()) return;
  impl_->lcm.unsubscribe(it->second->subscription);
  impl_->entries.erase(it);
}

int LcmBus::handle(std::chrono::milliseconds timeout) {
  const int first = impl_->lcm.handleTimeout(static_cast<int>(timeout.count()));
  if (first <= 0) return first < 0 ? -1 : 0;
  // Drain what is already waiting, bounded so that a flood cannot hold the caller forever.
  constexpr int kMaxPerCall = 1000;
  int n = 1;
  while (n < kMaxPerCall && impl_->lcm.handleTimeout(0) > 0) ++n;
  return n;
}

void LcmBus::setQueueCapacity(int messages) {
  impl_->queue_capacity = messages;
  for (auto& [id, e] : impl_->entries) e->subscription->setQueueCapacity(messages);
}

// ---------------------------------------------------------------- LogWriter

struct LogWriter::Impl {
  explicit Impl(const std::string& path) : file(path, "w") {}
  lcm::LogFile file;
};

LogWriter::LogWriter(const std::string& path) : impl_(std::make_unique<Impl>(path)) {
  if (!impl_->file.good()) {
    throw std::runtime_error("cannot create LCM log '" + path + "'");
  }
}

LogWriter::~LogWriter() = default;

bool LogWriter::write(std::int64_t timestamp, std::string_view channel, const void* data,
                      std::size_t size) {
  if (size > static_cast<std::size_t>(INT32_MAX)) return false;
  lcm::LogEvent ev;
  ev.eventnum = events_;
  ev.timestamp = timestamp;
  ev.channel = std::string(channel);
  ev.datalen = static_cast<int32_t>(size);
  ev.data = const_cast<void*>(data);  // LogEvent's field is non-const; writeEvent only reads
  if (impl_->file.writeEvent(&ev) != 0) return false;
  ++events_;
  return true;
}

void LogWriter::flush() { std::fflush(impl_->file.getFilePtr()); }

// ---------------------------------------------------------------- RecordingBus

RecordingBus::RecordingBus(Bus& inner, LogWriter& log, Clock clock)
    : inner_(inner), log_(log), clock_(std::move(clock)) {}

bool RecordingBus::publish(std::string_view channel, const void* data, std::size_t size) {
  const bool logged = log_.write(clock_(), channel, data, size);
  return inner_.publish(channel, data, size) && logged;
}

Bus::SubscriptionId RecordingBus::subscribe(std::string_view channel, Handler handler) {
  return inner_.subscribe(channel, std::move(handler));
}

void RecordingBus::unsubscribe(SubscriptionId id) { inner_.unsubscribe(id); }

int RecordingBus::handle(std::chrono::milliseconds timeout) { return inner_.handle(timeout); }

// ---------------------------------------------------------------- LogReplayBus

struct LogReplayBus::Impl {
  explicit Impl(const std::string& path) : file(path, "r") {}
  lcm::LogFile file;
};

LogReplayBus::LogReplayBus(const std::string& path) : impl_(std::make_unique<Impl>(path)) {
  if (!impl_->file.good()) throw std::runtime_error("cannot read LCM log '" + path + "'");
  BusIdentity any;
  any.any_run = true;
  setIdentity(any);
}

LogReplayBus::~LogReplayBus() = default;

bool LogReplayBus::publish(std::string_view, const void*, std::size_t) { return false; }

Bus::SubscriptionId LogReplayBus::subscribe(std::string_view channel, Handler handler) {
  const SubscriptionId id = next_id_++;
  handlers_.emplace(id, std::make_pair(std::string(channel), std::move(handler)));
  return id;
}

void LogReplayBus::unsubscribe(SubscriptionId id) { handlers_.erase(id); }

int LogReplayBus::handle(std::chrono::milliseconds) {
  if (at_end_) return -1;
  const lcm::LogEvent* ev = impl_->file.readNextEvent();
  if (ev == nullptr) {
    at_end_ = true;
    return -1;
  }
  ReceivedMessage m;
  m.channel = ev->channel;
  m.data = static_cast<const std::uint8_t*>(ev->data);
  m.size = static_cast<std::size_t>(ev->datalen);
  m.recv_utime = ev->timestamp;
  // Copy the matching handlers first: one may unsubscribe while it runs.
  std::vector<Handler*> matching;
  for (auto& [id, entry] : handlers_) {
    if (entry.first.empty() || entry.first == ".*" || entry.first == ev->channel) {
      matching.push_back(&entry.second);
    }
  }
  for (Handler* h : matching) (*h)(m);
  return 1;
}

}  // namespace deformservo
