#include <cmath>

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
    : previous_(VecX::Zero(size)), raw_(VecX::Zero(size)), filter_(size, gamma) {}

const VecX& FilteredDifferentiator::update(const Eigen::Ref<const VecX>& signal, double dt) {
  DS_REQUIRE(signal.size() == previous_.size(), "FilteredDifferentiator::update",
             describe("signal has ", signal.size(), " entries, expected ", previous_.size()));
  DS_REQUIRE(dt > 0, "FilteredDifferentiator::update", describe("dt must be positive, got ", dt));
  if (has_previous_) {
    raw_ = (signal - previous_) / dt;
  } else {
    raw_.setZero();
    has_previous_ = true;
  }
  previous_ = signal;
  return filter_.update(raw_, dt);
}

void FilteredDifferentiator::reset() {
  has_previous_ = false;
  filter_.reset();
}

}  // namespace deformservo
