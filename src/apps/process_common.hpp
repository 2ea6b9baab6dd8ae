#pragma once
// What the four process mains share: flags into a SystemConfig (or an experiment file with
// --experiment FILE [--set KEY=VALUE]...), the bus, Ctrl-C / SIGTERM, and the STATUS heartbeat
// (10 Hz) that the launcher waits for.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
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

 private:
  static constexpr std::chrono::milliseconds kBeat{100}, kBeatLatest{500};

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

/// A process's command line: the system flags, optionally an experiment, and the process's own
/// flags.
struct ProcessArgs {
  /// With an experiment: the flags given, then the experiment's period, duration, law,
  /// estimator, tracker, arm and seed (systemConfigFor). Mode, URL, stale and hold ticks and
  /// timeouts are the flags'.
  SystemConfig config;
  std::optional<runner::ExperimentSpec> experiment;
  /// --experiment FILE and its --set KEY=VALUE flags, as given (for the launcher to forward).
  std::vector<std::string> experiment_flags;
  /// The flags of `extra`, with their values, in order.
  std::vector<std::string> rest;
};

/// Parses args; `extra` are the process's own flags. --set needs --experiment. Throws
/// std::invalid_argument (config::ConfigError for the experiment file) naming the flag or key.
inline ProcessArgs parseProcessArgs(const std::vector<std::string>& args,
                                    std::vector<std::string> extra = {}) {
  ProcessArgs a;
  extra.push_back("--experiment");
  extra.push_back("--set");
  std::vector<std::string> rest;
  parseSystemFlags(args, &a.config, &rest, extra);
  std::string file;
  std::vector<std::string> sets;
  for (std::size_t i = 0; i + 1 < rest.size(); i += 2) {
    if (rest[i] == "--experiment") {
      if (!file.empty()) throw std::invalid_argument("--experiment: one experiment file at a time");
      file = rest[i + 1];
    } else if (rest[i] == "--set") {
      sets.push_back(rest[i + 1]);
    } else {
      a.rest.push_back(rest[i]);
      a.rest.push_back(rest[i + 1]);
      continue;
    }
    a.experiment_flags.push_back(rest[i]);
    a.experiment_flags.push_back(rest[i + 1]);
  }
  if (file.empty()) {
    if (!sets.empty()) throw std::invalid_argument("--set: needs --experiment FILE");
    return a;
  }
  a.experiment = runner::loadExperiment(file, sets);
  DS_REQUIRE(!a.experiment->isComparison(), file,
             "a comparison runs embedded; give the processes one of its members");
  a.config = systemConfigFor(*a.experiment, a.config);
  return a;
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
