#pragma once
// Broyden's rank-one secant update of the Jacobian (Navarro-Alarcon et al. 2013, TRO).

#include <deformservo/estimation/estimator.hpp>

namespace deformservo {

struct BroydenConfig {
  double gain = 0.02;      ///< Gamma_B (section 6.6), in (0, 2)
  double min_step = 1e-5;  ///< m: increments shorter than this accumulate instead of updating
  void validate() const;
};

/// J <- J + Gamma_B (ds - J dx) dx^T / (dx^T dx) on the point Jacobian, with ds and dx the
/// increments measured since the last update (ds = integral of sdot, dx of xdot). Applied to
/// the 2x3 block of each marker: linear in k. The deformation Jacobian is dy/ds times it, which
/// for the point task of section 6.6 (y = s_1) is the TRO paper's update itself.
class BroydenEstimator final : public PointJacobianEstimator {
 public:
  explicit BroydenEstimator(int k, BroydenConfig config = {});
  std::string name() const override { return "broyden"; }
  void update(const EstimatorInput& in) override;
  /// Sets the current estimate (2k x 3), e.g. from an initial exploratory motion.
  void setJacobian(const Eigen::Ref<const PointJacobian>& Js);
  /// Updates applied so far (steps with motion below min_step only accumulate).
  long updates() const { return updates_; }

 private:
  BroydenConfig config_;
  Vec3 dx_ = Vec3::Zero();
  VecX ds_;
  long updates_ = 0;
};

}  // namespace deformservo
