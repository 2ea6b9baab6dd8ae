#pragma once
// SIGINT and SIGTERM, one way for every program: the processes, the launcher and deformservo
// run end their loops at the next check of g_stop and shut down cleanly (a zero command, the
// log flushed) instead of dying where they are.

#include <atomic>
#include <csignal>

namespace deformservo::apps {

/// The signal (SIGINT or SIGTERM) that asked this program to stop; 0 while none did.
inline std::atomic<int> g_stop{0};

inline void onStopSignal(int sig) { g_stop = sig; }

/// Sets g_stop on SIGINT and SIGTERM while it lives; the previous handlers come back after.
class StopSignals {
 public:
  StopSignals() {
    struct sigaction sa {};
    sa.sa_handler = onStopSignal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old_int_);
    sigaction(SIGTERM, &sa, &old_term_);
  }
  ~StopSignals() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

 private:
  struct sigaction old_int_ {
  }, old_term_{};
};

}  // namespace deformservo::apps
