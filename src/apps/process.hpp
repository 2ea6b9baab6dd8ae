#pragma once
// What the four process mains share: the command line (command_line.hpp), the bus,
// Ctrl-C / SIGTERM, the STATUS heartbeat (10 Hz) that the launcher waits for, and the peers'
// pids from their STATUS, so that each input is taken only from the process that publishes it.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <unistd.h>
#include <vector>

#include <deformservo/core/check.hpp>
#include <deformservo/system/config.hpp>
#include <deformservo/system/experiment.hpp>
#include <deformservo/transport/bus.hpp>
#include <deformservo/transport/channels.hpp>

#include "command_line.hpp"
#include "signals.hpp"

namespace deformservo::apps {

using Clock = std::chrono::steady_clock;

/// The URL a process of a run takes: the given one, which must join processes, else the
/// default udpm one.
inline std::string processUrl(const std::string& url) {
  if (url.empty()) return defaultUdpmUrl();
  const std::string why = lcmUrlError(url, true);
  if (!why.empty()) throw std::invalid_argument("--lcm-url: " + why);
  return url;
}

/// One process: its config, bus and heartbeat.
class Process {
 public:
  /// Throws std::invalid_argument for a URL that joins no processes (lcmUrlError).
  Process(std::string name, const SystemConfig& config)
      : name_(std::move(name)),
        bus_(processUrl(config.lcm_url)),
        status_pub_(bus_, std::string(channels::kStatus)),
        peers_sub_(
            bus_, std::string(channels::kStatus),
            [this](const ProcessStatus& s) { peers_.emplace(s.process, s.header.source); }, {},
            Subscriber<ProcessStatus>::Sources::kAny) {
    status_.process = name_;
    status_.pid = static_cast<std::int32_t>(::getpid());
    bus_.setIdentity({config.run_id, static_cast<std::int64_t>(::getpid())});
  }
  /// Says on stderr what was dropped and why, when anything was.
  ~Process() {
    if (bus_.droppedCount() > 0)
      std::fprintf(stderr, "deformservo-%s: dropped %lld messages: %s\n", name_.c_str(),
                   static_cast<long long>(bus_.droppedCount()), bus_.dropSummary().c_str());
  }

  LcmBus& bus() { return bus_; }

  /// Beats STARTING until every one of `names` has sent its STATUS (or a stop signal came):
  /// only then can this process tell their messages from forged ones, so it says RUNNING
  /// (which the sim waits for before tick 0) only after this.
  void waitForPeers(const std::vector<std::string>& names) {
    auto missing = [&] {
      std::string m;
      for (const std::string& n : names)
        if (!peers_.count(n)) m += " " + n;
      return m;
    };
    setState(ProcessState::kStarting, "waiting for the STATUS of" + missing());
    while (!g_stop && !missing().empty()) handle(std::chrono::milliseconds(20));
  }

  /// For a Subscriber's check: whether `source` is the pid that `process` announced in its
  /// STATUS (the first it sent). Refused, with *why, before that process has announced itself:
  /// a message that claims to be from it cannot be told from a forged one.
  bool fromPeer(const std::string& process, std::int64_t source, std::string* why) const {
    const auto it = peers_.find(process);
    if (it == peers_.end()) {
      *why = process + " has not announced itself on STATUS yet";
      return false;
    }
    if (it->second == source) return true;
    *why = describe("not from ", process, " (pid ", it->second, ") but from ", source);
    return false;
  }
  ProcessStatus& status() { return status_; }
  const std::string& name() const { return name_; }

  /// Handles the bus for up to `timeout` (LcmBus::handle's result) and sends the due heartbeat
  /// in the quiet part of a tick: once none of this process's channels has had a message for
  /// 1 ms, so that STATUS does not add to the latency of the tick in flight (bench/RESULTS.md,
  /// "System"), or after 500 ms on a bus that is never quiet (then 2 Hz instead of 10 Hz).
  int handle(std::chrono::milliseconds timeout) {
    constexpr std::chrono::milliseconds kQuiet{1};
    const auto since = Clock::now() - last_;
    const bool due = since >= kBeat;
    const auto wait = due ? std::min(timeout, kQuiet) : timeout;
    const int n = bus_.handle(wait);
    if (due && ((n == 0 && wait >= kQuiet) || since >= kBeatLatest)) heartbeat(true);
    return n;
  }

  /// Publishes STATUS when 100 ms have passed since the last one (or when forced).
  void heartbeat(bool force = false) {
    const auto now = Clock::now();
    if (!force && now - last_ < kBeat) return;
    last_ = now;
    status_.header.utime = wallClockUtime();
    status_.messages_dropped = bus_.droppedCount();
    status_pub_.publish(status_);
  }
  void setState(ProcessState s, const std::string& detail = {}) {
    status_.state = s;
    if (!detail.empty()) status_.detail = detail;
    heartbeat(true);
  }

  /// RUNNING with `detail`, then the bus handled (the subscribers' callbacks do the work) until
  /// a stop signal; STOPPING. Returns the exit code.
  int serve(const std::string& detail) {
    setState(ProcessState::kRunning, detail);
    while (!g_stop) {
      if (handle(std::chrono::milliseconds(20)) < 0 && !g_stop)
        throw std::runtime_error("LCM failed");
    }
    setState(ProcessState::kStopping, "stopped");
    return 0;
  }

 private:
  static constexpr std::chrono::milliseconds kBeat{100}, kBeatLatest{500};

  std::string name_;
  StopSignals signals_;  // first: SIGINT and SIGTERM stop the loops from the start
  LcmBus bus_;
  Publisher<ProcessStatus> status_pub_;
  std::map<std::string, std::int64_t> peers_;  ///< process name -> pid, from STATUS
  Subscriber<ProcessStatus> peers_sub_;
  ProcessStatus status_;
  Clock::time_point last_{};
};

}  // namespace deformservo::apps
