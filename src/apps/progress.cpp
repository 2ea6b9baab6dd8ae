#include "progress.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <unistd.h>

namespace deformservo::apps {

ProgressPrinter::ProgressPrinter(bool quiet) : quiet_(quiet), tty_(isatty(STDERR_FILENO) != 0) {}

double ProgressPrinter::servoFraction(double e0, double e, double threshold) {
  if (!(std::isfinite(e0) && std::isfinite(e) && threshold > 0 && e0 > threshold)) return 0.0;
  if (e <= threshold) return 1.0;
  return std::clamp(std::log(e0 / e) / std::log(e0 / threshold), 0.0, 1.0);
}

void ProgressPrinter::operator()(const runner::Progress& p) {
  if (quiet_) return;
  const std::string phase = p.phase;
  if (p.experiment != name_) {
    if (tty_ && !name_.empty()) std::fputc('\n', stderr);
    name_ = p.experiment;
    e0_ = 0.0;
    phase_.clear();
  }
  if (phase != phase_) {  // each phase has its own bar
    phase_ = phase;
    next_decile_ = 0;
  }
  const bool servo = phase == "servo";
  if (servo && !(e0_ > 0) && std::isfinite(p.error_norm)) e0_ = p.error_norm;
  // The exploration: its share of its length; the servo phase: its way to the threshold.
  double frac = 0.0;
  if (phase == "done") {
    frac = 1.0;
  } else if (servo) {
    frac = servoFraction(e0_, p.error_norm, p.threshold);
  } else if (std::isfinite(p.servo_start) && p.servo_start > 0) {
    frac = std::min(1.0, p.sim_time / p.servo_start);
  }
  // At most: the run may converge before its duration is up.
  const double left = phase == "done" ? 0.0 : std::max(0.0, p.total_time - p.sim_time);
  char err[64];
  if (std::isfinite(p.error_norm)) {
    std::snprintf(err, sizeof err, "%.4g -> %.3g", p.error_norm, p.threshold);
  } else {
    std::snprintf(err, sizeof err, "-");
  }
  if (tty_) {
    constexpr int kWidth = 24;
    const int fill = static_cast<int>(frac * kWidth);
    std::fprintf(stderr,
                 "\r%-24.24s %-6s [%.*s%*s] %3.0f %%  |dy| %-18s t %6.1f s, <= %6.1f s left  "
                 "%6.0f ticks/s",
                 p.experiment.c_str(), p.phase, fill, "########################", kWidth - fill, "",
                 100 * frac, err, p.sim_time, left, p.ticks_per_s);
    std::fflush(stderr);
  } else if (frac * 10 >= next_decile_ || phase == "done") {
    std::fprintf(stderr,
                 "%s: %-6s |dy| = %-18s %3.0f %%  t = %6.1f s, at most %6.1f s left  %6.0f "
                 "ticks/s\n",
                 p.experiment.c_str(), p.phase, err, 100 * frac, p.sim_time, left, p.ticks_per_s);
    next_decile_ = static_cast<int>(frac * 10) + 1;
  }
}

void ProgressPrinter::finish() {
  if (!quiet_ && tty_ && !name_.empty()) std::fputc('\n', stderr);
}

}  // namespace deformservo::apps
