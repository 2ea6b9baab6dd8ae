#pragma once
// deformservo run's progress line: the exploration's share of its length, then the servo
// phase's way from its first ||dy|| to small_val, with the time left bounded by the duration.

#include <string>

#include <deformservo/runner/runner.hpp>

namespace deformservo::apps {

/// A bar on a terminal (rewritten in place), else a line per tenth of the way.
class ProgressPrinter {
 public:
  explicit ProgressPrinter(bool quiet);
  void operator()(const runner::Progress& p);
  /// Ends the terminal's line.
  void finish();

  /// How far the servo phase is, 0..1: log(e0 / e) / log(e0 / threshold), the share of the
  /// decades from its first error e0 to the threshold that it has come down (an exponential
  /// decay fills the bar at a constant pace). 0 while e >= e0, 1 at or below the threshold.
  static double servoFraction(double e0, double e, double threshold);

 private:
  bool quiet_, tty_;
  std::string name_;
  double e0_ = 0.0;  ///< the first servo ||dy|| of this experiment
  std::string phase_;
  int next_decile_ = 0;
};

}  // namespace deformservo::apps
