#include <cmath>
#include <limits>

#include <deformservo/core/check.hpp>
#include <deformservo/estimation/filter.hpp>

namespace deformservo {

LowPassFilter::LowPassFilter(int size, double gamma) : f_(VecX::Zero(size)), gamma_(gamma) {
  DS_REQUIRE(size > 0, "LowPassFilter", describe("size must be positive, got ", size));
  DS_REQUIRE(gamma > 0 && std::isfinite(gamma), "LowPassFilter",
             describe("gamma (eq 70) must be positive, got ", gamma));
}

const VecX& LowPassFilter::update(const Eigen::Ref<const VecX>& measured, double dt) {
  DS_REQUIRE(measured.size() == f_.size(), "LowPassFilter::update",
             describe("measurement has ", measured.size(), " entries, expected ", f_.size()));
  DS_REQUIRE(dt > 0, "LowPassFilter::update", describe("dt must be positive, got ", dt));
  if (!initialised_) {
    f_ = measured;
    initialised_ = true;
    return f_;
  }
  const double blend = -std::expm1(-gamma_ * dt);  // 1 - exp(-gamma dt): exact for a held input
  f_ += blend * (measured - f_);
  return f_;
}

void LowPassFilter::reset() {
  f_.setZero();
  initialised_ = false;
}

void LowPassFilter::reset(const Eigen::Ref<const VecX>& value) {
  DS_REQUIRE(value.size() == f_.size(), "LowPassFilter::reset", "size mismatch");
  f_ = value;
  initialised_ = true;
}

FilteredDifferentiator::FilteredDifferentiator(int size, double gamma)
    : previous_(VecX::Constant(size, std::numeric_limits<double>::quiet_NaN())),
      raw_(VecX::Zero(size)),
      filter_(size, gamma) {}

const VecX& FilteredDifferentiator::update(const Eigen::Ref<const VecX>& signal, double dt) {
  DS_REQUIRE(signal.size() == previous_.size(), "FilteredDifferentiator::update",
             describe("signal has ", signal.size(), " entries, expected ", previous_.size()));
  DS_REQUIRE(dt > 0, "FilteredDifferentiator::update", describe("dt must be positive, got ", dt));
  for (Eigen::Index i = 0; i < signal.size(); ++i) {
    const double z = signal(i);
    if (!std::isfinite(z)) {  // a gap: the next sample starts again, not a jump over the gap
      raw_(i) = 0.0;
      previous_(i) = z;
      continue;
    }
    raw_(i) = std::isfinite(previous_(i)) ? (z - previous_(i)) / dt : 0.0;
    previous_(i) = z;
  }
  return filter_.update(raw_, dt);
}

void FilteredDifferentiator::reset() {
  previous_.setConstant(std::numeric_limits<double>::quiet_NaN());
  filter_.reset();
}

void RateObserverConfig::validate() const {
  DS_REQUIRE(accel_sd > 0 && std::isfinite(accel_sd), "RateObserverConfig.accel_sd",
             describe("must be positive, got ", accel_sd));
  DS_REQUIRE(noise_sd > 0 && std::isfinite(noise_sd), "RateObserverConfig.noise_sd",
             describe("must be positive, got ", noise_sd));
}

RateObserver::RateObserver(int size, double gamma, RateObserverConfig config)
    : config_(config),
      difference_(size, gamma),
      p_(VecX::Zero(size)),
      v_(VecX::Zero(size)),
      Ppp_(VecX::Zero(size)),
      Ppv_(VecX::Zero(size)),
      Pvv_(VecX::Zero(size)),
      last_(VecX::Zero(size)) {
  config_.validate();
}

const VecX& RateObserver::update(const Eigen::Ref<const VecX>& signal, double dt) {
  if (config_.kind == RateObserverKind::kFilteredDifference) return difference_.update(signal, dt);
  DS_REQUIRE(signal.size() == p_.size(), "RateObserver::update",
             describe("signal has ", signal.size(), " entries, expected ", p_.size()));
  DS_REQUIRE(dt > 0, "RateObserver::update", describe("dt must be positive, got ", dt));
  const double r2 = config_.noise_sd * config_.noise_sd;
  const double q = config_.accel_sd * config_.accel_sd;
  for (Eigen::Index i = 0; i < p_.size(); ++i) {
    const double z = signal(i);
    if (!started_ || !std::isfinite(p_(i))) {  // first sample: at rest, velocity unknown
      p_(i) = std::isfinite(z) ? z : std::numeric_limits<double>::quiet_NaN();
      v_(i) = 0.0;
      Ppp_(i) = r2;
      Ppv_(i) = 0.0;
      Pvv_(i) = q;  // (accel_sd * 1 s)^2: a generous prior on the speed
      last_(i) = z;
      continue;
    }
    // Predict over dt (continuous white-noise acceleration).
    p_(i) += v_(i) * dt;
    const double a = Ppp_(i) + 2.0 * dt * Ppv_(i) + dt * dt * Pvv_(i) + q * dt * dt * dt / 3.0;
    const double b = Ppv_(i) + dt * Pvv_(i) + q * dt * dt / 2.0;
    const double c = Pvv_(i) + q * dt;
    Ppp_(i) = a;
    Ppv_(i) = b;
    Pvv_(i) = c;
    if (!std::isfinite(z) || z == last_(i)) continue;  // no new measurement
    last_(i) = z;
    const double S = a + r2;
    const double kp = a / S, kv = b / S, innovation = z - p_(i);
    p_(i) += kp * innovation;
    v_(i) += kv * innovation;
    Ppp_(i) = (1.0 - kp) * a;
    Ppv_(i) = (1.0 - kp) * b;
    Pvv_(i) = c - kv * b;
  }
  started_ = true;
  return v_;
}

void RateObserver::reset() {
  difference_.reset();
  started_ = false;
  v_.setZero();
}

const VecX& RateObserver::rate() const {
  return config_.kind == RateObserverKind::kFilteredDifference ? difference_.rate() : v_;
}

}  // namespace deformservo
