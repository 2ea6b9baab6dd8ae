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
  /// A non-finite entry is no sample: its raw rate is 0, as for a held value, and the first
  /// finite sample after it has raw rate 0 (as an entry's very first), so a gap gives no jump of
  /// the whole gap's motion in one tick and a NaN never enters the filter.
  const VecX& update(const Eigen::Ref<const VecX>& signal, double dt);
  void reset();
  const VecX& rate() const { return filter_.value(); }

 private:
  VecX previous_;  ///< the previous sample per entry, NaN before the first and after a gap
  VecX raw_;
  LowPassFilter filter_;
};

/// How the optical flow s-dot (and, through dy/ds, y-dot) is obtained from tracked pixels.
enum class RateObserverKind {
  kFilteredDifference,  ///< backward difference, then eq 70 (section 6.3)
  kKalman,              ///< a constant-velocity Kalman filter per coordinate (a velocity observer)
};

struct RateObserverConfig {
  RateObserverKind kind = RateObserverKind::kFilteredDifference;
  /// kKalman: white-noise acceleration (px/s^2, the process noise's spectral density is its
  /// square) and the measurement noise (px, one sigma) of each pixel coordinate.
  double accel_sd = 10.0;
  double noise_sd = 0.2;
  /// Throws std::invalid_argument naming the field unless both are positive and finite.
  void validate() const;
};

/// Rate of each coordinate of a sampled signal, by the configured observer. The Kalman filter
/// runs per coordinate on (position, velocity) with F = [1 dt; 0 1], the continuous white-noise
/// acceleration model, and H = [1 0]; a coordinate whose value repeats exactly (a held frame or
/// a lost marker's held pixel) or is not finite is predicted only. O(n), no allocation after
/// construction. The first sample gives a zero velocity.
class RateObserver {
 public:
  /// size: signal length; gamma: eq 70's factor (1/s) of the filtered difference.
  RateObserver(int size, double gamma, RateObserverConfig config = {});
  /// Feeds the signal value at this tick (dt s after the previous); returns its rate.
  const VecX& update(const Eigen::Ref<const VecX>& signal, double dt);
  void reset();
  const VecX& rate() const;
  const RateObserverConfig& config() const { return config_; }

 private:
  RateObserverConfig config_;
  FilteredDifferentiator difference_;
  VecX p_, v_, Ppp_, Ppv_, Pvv_, last_;
  bool started_ = false;
};

}  // namespace deformservo
