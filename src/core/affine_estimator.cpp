#include <cmath>

#include <Eigen/Dense>

#include <deformservo/core/check.hpp>
#include <deformservo/estimation/affine_estimator.hpp>

namespace deformservo {

void AffineEstimatorConfig::validate(int k) const {
  DS_REQUIRE(gamma > 0 && std::isfinite(gamma), "AffineEstimatorConfig.gamma",
             describe("Gamma_A must be positive, got ", gamma));
  DS_REQUIRE(K.empty() || static_cast<int>(K.size()) == k, "AffineEstimatorConfig.K",
             describe("needs 0 or k = ", k, " blocks, got ", K.size()));
  for (std::size_t i = 0; i < K.size(); ++i) {
    DS_REQUIRE(K[i].allFinite() && K[i](0, 0) > 0 && K[i].determinant() > 0 &&
                   (K[i] - K[i].transpose()).norm() <= 1e-12 * K[i].norm(),
               "AffineEstimatorConfig.K",
               describe("block ", i, " must be symmetric positive definite"));
  }
}

AffineEstimator::AffineEstimator(int k, AffineEstimatorConfig config)
    : PointJacobianEstimator(k), config_(std::move(config)), e_(VecX::Zero(2 * k)) {
  config_.validate(k);
  if (config_.K.empty()) config_.K.assign(static_cast<std::size_t>(k), Mat2::Identity());
}

void AffineEstimator::setJacobian(const Eigen::Ref<const PointJacobian>& Js) {
  DS_REQUIRE(Js.rows() == 2 * k_, "AffineEstimator::setJacobian", "Js must be 2k x 3");
  Js_ = Js;
}

void AffineEstimator::update(const EstimatorInput& in) {
  checkInput(in, "AffineEstimator::update");
  if (!in.xdot.allFinite()) return;
  const double g = config_.gamma;
  const double xx = in.xdot.squaredNorm();
  for (int i = 0; i < k_; ++i) {
    const Vec2 sdot = in.sdot.segment<2>(2 * i);
    if (!markerValid(in.valid, i) || !sdot.allFinite()) continue;
    auto A = Js_.block<2, kDof>(2 * i, 0);
    const Vec2 e = A * in.xdot - sdot;  // flow error of the affine camera
    e_.segment<2>(2 * i) = e;
    const Mat2& K = config_.K[static_cast<std::size_t>(i)];
    if (config_.integration == Integration::kExplicit) {
      A -= in.dt * g * (K * e) * in.xdot.transpose();
    } else {
      // Backward Euler: the regressor of each row is xdot^T, so
      // A+ = A - g (K^-1/dt + g |xdot|^2 I)^-1 e xdot^T.
      const Mat2 S = K.inverse() / in.dt + g * xx * Mat2::Identity();
      A -= g * (S.inverse() * e) * in.xdot.transpose();
    }
  }
}

}  // namespace deformservo
