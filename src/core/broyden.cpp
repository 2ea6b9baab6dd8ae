#include <cmath>

#include <deformservo/core/check.hpp>
#include <deformservo/estimation/broyden.hpp>

namespace deformservo {

void BroydenConfig::validate() const {
  DS_REQUIRE(gain > 0 && gain < 2, "BroydenConfig.gain",
             describe("Gamma_B must be in (0, 2) for a contracting secant step, got ", gain));
  DS_REQUIRE(min_step > 0 && std::isfinite(min_step), "BroydenConfig.min_step",
             describe("must be positive, got ", min_step));
}

BroydenEstimator::BroydenEstimator(int k, BroydenConfig config)
    : PointJacobianEstimator(k), config_(config), ds_(VecX::Zero(2 * k)) {
  config_.validate();
}

void BroydenEstimator::setJacobian(const Eigen::Ref<const PointJacobian>& Js) {
  DS_REQUIRE(Js.rows() == 2 * k_, "BroydenEstimator::setJacobian", "Js must be 2k x 3");
  Js_ = Js;
}

void BroydenEstimator::update(const EstimatorInput& in) {
  checkInput(in, "BroydenEstimator::update");
  if (!in.xdot.allFinite() || !in.sdot.allFinite()) return;
  // Increments since the last applied update; markers not seen this tick contribute nothing,
  // so their accumulated ds only covers the ticks they were seen.
  dx_ += in.xdot * in.dt;
  for (int i = 0; i < k_; ++i) {
    if (markerValid(in.valid, i)) ds_.segment<2>(2 * i) += in.sdot.segment<2>(2 * i) * in.dt;
  }
  const double dx2 = dx_.squaredNorm();
  if (dx2 < config_.min_step * config_.min_step) return;  // tiny motion: secant ill-posed
  for (int i = 0; i < k_; ++i) {
    auto J = Js_.block<2, kDof>(2 * i, 0);
    const Vec2 residual = ds_.segment<2>(2 * i) - J * dx_;
    J += config_.gain * residual * dx_.transpose() / dx2;
  }
  dx_.setZero();
  ds_.setZero();
  ++updates_;
}

}  // namespace deformservo
