#pragma once
// The affine-camera estimator (Navarro-Alarcon and Liu 2013, IROS): s_i = G C_i x + a_i, so the
// flow sdot_i = G C_i xdot is linear in the 6 entries of G C_i and the flow-error gradient law
// applies without depth terms.

#include <vector>

#include <deformservo/estimation/estimator.hpp>

namespace deformservo {

struct AffineEstimatorConfig {
  double gamma = 1e4;   ///< Gamma_A = gamma I (section 6.6), (px/m)^0 s^-1 m^-2 scale
  std::vector<Mat2> K;  ///< per-marker 2x2 weights; empty means I
  Integration integration = Integration::kImplicit;
  void validate(int k) const;
};

/// A_i_dot = -Gamma_A e_i xdot^T with e_i = A_i xdot - sdot_i; J-hat_s block i = A_i.
class AffineEstimator final : public PointJacobianEstimator {
 public:
  explicit AffineEstimator(int k, AffineEstimatorConfig config = {});
  std::string name() const override { return "affine"; }
  void update(const EstimatorInput& in) override;
  /// Sets A (2k x 3) directly.
  void setJacobian(const Eigen::Ref<const PointJacobian>& Js);
  /// Flow error e (2k) of the last update, before the step.
  const VecX& flowError() const { return e_; }

 private:
  AffineEstimatorConfig config_;
  VecX e_;
};

}  // namespace deformservo
