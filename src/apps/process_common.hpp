#pragma once
// What the four process mains share: flags into a SystemConfig, the bus, Ctrl-C / SIGTERM,
// and the STATUS heartbeat (10 Hz) that the launcher waits for.

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <unistd.h>
#include <vector>

#include <deformservo/system/config.hpp>
#include <deformservo/transport/bus.hpp>
#include <deformservo/transport/channels.hpp>

namespace deformservo::apps {

inline std::atomic<bool> g_stop{false};

inline void onSignal(int) { g_stop = true; }

inline void installSignalHandlers() {
  struct sigaction sa {};
  sa.sa_handler = onSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

using Clock = std::chrono::steady_clock;

/// One process: its config, bus and heartbeat.
class Process {
 public:
  Process(std::string name, const SystemConfig& config)
      : name_(std::move(name)),
        bus_(config.lcm_url.empty() ? defaultUdpmUrl() : config.lcm_url),
        status_pub_(bus_, std::string(channels::kStatus)) {
    status_.process = name_;
    status_.pid = static_cast<std::int32_t>(::getpid());
    installSignalHandlers();
  }

  LcmBus& bus() { return bus_; }
  ProcessStatus& status() { return status_; }
  const std::string& name() const { return name_; }

  /// Publishes STATUS when 100 ms have passed since the last one (or when forced).
  void heartbeat(bool force = false) {
    const auto now = Clock::now();
    if (!force && now - last_ < std::chrono::milliseconds(100)) return;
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

 private:
  std::string name_;
  LcmBus bus_;
  Publisher<ProcessStatus> status_pub_;
  ProcessStatus status_;
  Clock::time_point last_{};
};

/// argv[1..] as strings.
inline std::vector<std::string> arguments(int argc, char** argv) {
  return std::vector<std::string>(argv + 1, argv + argc);
}

/// Runs body(); prints an error naming the process and returns 2 (bad input) or 1.
template <typename Body>
int guarded(const char* name, Body&& body) {
  try {
    return body();
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "%s: %s\n", name, e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", name, e.what());
    return 1;
  }
}

}  // namespace deformservo::apps
