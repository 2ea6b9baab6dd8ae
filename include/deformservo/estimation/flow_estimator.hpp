#pragma once
// The flow-based perspective estimator of section 4 (eqs 21-32).

#include <vector>

#include <deformservo/estimation/estimator.hpp>

namespace deformservo {

struct FlowEstimatorConfig {
  /// Diagonal of the per-marker block N_j of Gamma_1 (eqs 67-68), in the theta order of eq 15.
  Vec11 gamma = (Vec11() << 5000, 5000, 5000, 5000, 5000, 5000, 0.1, 0.1, 0.1, 0.1, 0.1).finished();
  /// Per-marker 2x2 block of K_1 (symmetric positive definite); empty means I for all (sec 6.3).
  std::vector<Mat2> K1;
  /// The fixed scalar a_i of eq 15.
  double a_fixed = 1.0;
  /// |z-hat_i| below this is treated as this value (with its sign) in eq 32.
  double min_depth = 1e-3;
  Integration integration = Integration::kImplicit;
  /// Throws std::invalid_argument naming the field unless the gains are positive, K1 has 0 or
  /// k blocks, and min_depth > 0.
  void validate(int k) const;
};

/// theta-hat_dot = -Gamma_1 Q^T K_1 e (eq 27) with e = T-hat xdot - Z-hat sdot (eq 23), run per
/// marker on the blocks F_i of Q (eqs 25-26): e_i = F_i theta_i - a_i sdot_i exactly, so the
/// cost is linear in k and Q is never formed. J-hat_s = Z-hat^-1 T-hat (eq 32).
class FlowEstimator final : public PointJacobianEstimator {
 public:
  FlowEstimator(int k, FlowEstimatorConfig config = {});
  std::string name() const override { return "perspective"; }
  void update(const EstimatorInput& in) override;

  /// Parameters theta-hat (11k, eq 15 layout). theta(0) is all ones (section 6.3).
  const VecX& theta() const { return theta_; }
  /// Sets theta-hat (11k) and recomputes J-hat_s at x (m) and pixels s (2k).
  void setTheta(const Eigen::Ref<const VecX>& theta, const Vec3& x,
                const Eigen::Ref<const VecX>& s);
  /// Flow error e of the last update (2k, eq 23), evaluated before the step.
  const VecX& flowError() const { return e_; }
  /// Depth estimates z-hat_i = g3C_i x + a_i at the last update (k).
  const VecX& depthEstimates() const { return z_; }
  /// Markers whose |z-hat| fell below min_depth at the last update.
  int guardedMarkers() const { return guarded_; }
  const FlowEstimatorConfig& config() const { return config_; }

  /// F_i of eq 26 (2x11) with d/dt(mu x^T) = mudot x^T + mu xdot^T.
  static Mat2x11 regressionBlock(const Vec3& x, const Vec3& xdot, const Vec2& s, const Vec2& sdot);
  /// Lyapunov function of eq 29, L = 1/2 dtheta^T Gamma_1^-1 dtheta, against a true theta.
  double lyapunov(const Eigen::Ref<const VecX>& theta_true) const;

 private:
  void refreshJacobian(int i, const Vec2& s, const Vec3& x);

  FlowEstimatorConfig config_;
  VecX theta_;
  VecX e_;
  VecX z_;
  int guarded_ = 0;
};

}  // namespace deformservo
