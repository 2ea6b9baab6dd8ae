#pragma once
// The flow-based perspective estimator of section 4 (eqs 21-32).

#include <vector>

#include <deformservo/estimation/estimator.hpp>

namespace deformservo {

struct FlowEstimatorConfig {
  /// How theta-hat adapts. kGradient: eq 27 with the constant gain Gamma_1 (the paper).
  /// kLeastSquares (an extension): eq 27 with Gamma_1 replaced by a covariance P_i per marker,
  /// updated as recursive least squares on e_i = 0 with measurement weight K_1 dt. P_i shrinks
  /// along the directions the regressor F_i excites and relaxes back to its prior
  /// P0 = diag(gamma) with time constant `memory`, so that every excited direction
  /// is learnt at the rate the data allows (eq 27's rates span five decades), and unexcited
  /// ones stay ready to learn (no covariance wind-up). It ignores `integration`.
  enum class Adaptation { kGradient, kLeastSquares };
  Adaptation adaptation = Adaptation::kGradient;
  /// kLeastSquares: s, P's relaxation to P0. The model is the plant's only locally (a
  /// bending beam's markers are not linear in x), so the fit forgets what is older than this.
  double memory = 10.0;
  /// What eq 23's regression is built from. kFlow: eq 26 with the measured x-dot and optical
  /// flow s-dot (the paper). kFiltered (an extension): eq 23 is d/dt(a s_i + (s_i x^T) g3C_i -
  /// T_i x) = 0, so it holds as well for the same first-order filter 1/(filter_time p + 1) of
  /// every derivative in it; each filtered derivative is (q - q_f) / filter_time of a filtered
  /// signal q_f (of x, s_i and s_i x^T, started at their first sample), so no velocity is
  /// measured or differentiated: pixel noise enters about filter_time x 30 times less than
  /// through s-dot at 30 fps, and the flow's noise no longer sits in the regressor (the paper's
  /// own explanation of this estimator's noise sensitivity). in.xdot and in.sdot are unused.
  enum class Regressor { kFlow, kFiltered };
  Regressor regressor = Regressor::kFlow;
  double filter_time = 0.5;  ///< kFiltered: s

  /// Diagonal of the per-marker block N_j of Gamma_1 (eqs 67-68), in the theta order of eq 15.
  Vec11 gamma = (Vec11() << 5000, 5000, 5000, 5000, 5000, 5000, 0.1, 0.1, 0.1, 0.1, 0.1).finished();
  /// Per-marker 2x2 block of K_1 (symmetric positive definite); empty means I for all (sec 6.3).
  std::vector<Mat2> K1;
  /// The fixed scalar a_i of eq 15.
  double a_fixed = 1.0;
  /// |z-hat_i| below this is treated as this value (with its sign) in eq 32.
  double min_depth = 1e-3;
  Integration integration = Integration::kImplicit;
  /// Throws std::invalid_argument naming the field unless the gains, memory and filter_time
  /// are positive, K1 has 0 or k blocks, and min_depth > 0.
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
  /// Flow error e of the last update (2k, px/s, eq 23; with kFiltered, eq 23 on the filtered
  /// derivatives), evaluated before the step.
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
  /// kLeastSquares: marker i's covariance P_i (11 x 11, the gain in theta's units per
  /// (px/s)^2); kGradient: diag(gamma).
  Mat11 gain(int i) const;

 private:
  void refreshJacobian(int i, const Vec2& s, const Vec3& x);

  FlowEstimatorConfig config_;
  VecX theta_;
  VecX e_;
  VecX z_;
  std::vector<Mat11> P_;  ///< kLeastSquares: P_i per marker
  /// kFiltered, per marker: the filtered x, s_i and s_i x^T, and whether they hold a sample
  /// (not before the marker's first). A gap of at most a fifth of filter_time (a few lost
  /// frames) is bridged by filtering the last pixel held, which errs by about the gap's
  /// share of filter_time in the filtered flow; a longer one restarts the filters, which is
  /// exact but needs filter_time to build up again.
  struct RegressorFilter {
    bool started = false;
    double gap = 0.0;  ///< s since the last valid pixel
    Vec3 x = Vec3::Zero();
    Vec2 s = Vec2::Zero();
    Vec2 last = Vec2::Zero();  ///< the last valid pixel
    Mat23 sx = Mat23::Zero();
  };
  /// Advances marker i's filters by dt with pixel s at x (started at the sample if not yet).
  void filterRegressor(int i, double dt, const Vec3& x, const Vec2& s);
  std::vector<RegressorFilter> filters_;
  int guarded_ = 0;
};

}  // namespace deformservo
