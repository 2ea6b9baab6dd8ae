#pragma once
// First-order low-pass filter of eq 70 and the filtered numerical differentiator built on it.

#include <deformservo/core/types.hpp>

namespace deformservo {

/// df/dt = -gamma (f - f_m) (eq 70), integrated exactly over each step (zero-order hold on the
/// measurement f_m), so it is stable for any gamma * dt. The first sample initialises f.
class LowPassFilter {
 public:
  /// size: signal length; gamma: smoothing factor (1/s, > 0).
  LowPassFilter(int size, double gamma);
  /// Feeds one measurement taken dt seconds after the previous one; returns the filtered value.
  const VecX& update(const Eigen::Ref<const VecX>& measured, double dt);
  void reset();
  void reset(const Eigen::Ref<const VecX>& value);
  const VecX& value() const { return f_; }
  bool initialised() const { return initialised_; }
  double gamma() const { return gamma_; }

 private:
  VecX f_;
  double gamma_;
  bool initialised_ = false;
};

/// Velocity of a sampled signal: backward difference, then the filter of eq 70. The first
/// sample gives a zero velocity.
class FilteredDifferentiator {
 public:
  FilteredDifferentiator(int size, double gamma);
  /// Feeds the signal value at this tick (dt s after the previous); returns its filtered rate.
  const VecX& update(const Eigen::Ref<const VecX>& signal, double dt);
  void reset();
  const VecX& rate() const { return filter_.value(); }

 private:
  VecX previous_;
  VecX raw_;
  LowPassFilter filter_;
  bool has_previous_ = false;
};

}  // namespace deformservo
