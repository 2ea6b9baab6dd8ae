#pragma once
// The adaptive point controller of section 5 (eqs 43-62).

#include <vector>

#include <Eigen/Cholesky>

#include <deformservo/core/types.hpp>

namespace deformservo {

/// One offline sample of Assumption 5.1: end-effector position and the marker's pixel.
struct AdaptiveSample {
  Vec3 x;  ///< m
  Vec2 s;  ///< px
};

struct AdaptiveControllerConfig {
  double ks = 3e-5;  ///< k_s of eq 53
  /// Diagonal of K_2 (eq 58), 2 + 2P entries; a single entry is used for all (300 in sec 6.4).
  VecX K2 = VecX::Constant(1, 300.0);
  /// Diagonal of Gamma_2 (eq 72); used unless `preconditioned`.
  Vec11 Gamma2 = (Vec11() << 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 1e-4, 1e-4, 1e-4, 1e-4, 1e-4).finished();
  /// Gamma_2 = rate (sum_j W_j^T K_2j W_j)^-1 over the P samples instead of the diagonal.
  /// Prop 5.2 needs only a constant symmetric positive-definite Gamma_2. With the paper's
  /// diagonal, Gamma_2 W-bar^T K_2 W-bar has eigenvalues from ~1e-7 to ~1e3 1/s for samples a
  /// few cm apart (metres, pixels and pixel-metres in one regressor), so Delta theta -> 0 in
  /// principle only; preconditioned, every direction of the samples' fit error decays at
  /// `rate`.
  bool preconditioned = false;
  double rate = 2.0;  ///< 1/s, with `preconditioned`
  /// theta-hat(0) = the samples' weighted least-squares fit (Remark 8) instead of theta0.
  bool theta0_fit = false;
  double a_fixed = 1.0;  ///< the fixed scalar a_1
  /// theta-hat(0) = i (Algorithm 2); empty means 0.1 everywhere (section 5.4).
  VecX theta0;
  /// Rank test of W-bar: its smallest singular value relative to the largest must exceed this.
  double min_relative_sigma = 1e-9;
  void validate() const;
};

/// v = -A-hat^T k_s ds (eq 53), A-hat = G C-hat - 1/2 (s + s*) g3^T C-hat (eq 52), and
/// theta-hat_dot = -Gamma_2 (Y^T k_s ds + W-bar^T K_2 eps-bar) (eq 58). The term W-bar^T K_2
/// eps-bar is linear in theta-hat and stiff (pixels times metres), so it is integrated by
/// backward Euler (an 11x11 Cholesky solve); the Y term explicitly. Identical to the continuous
/// law as dt -> 0.
class AdaptiveController {
 public:
  /// samples: P >= 6 non-collinear offline samples; throws std::invalid_argument if fewer, or if
  /// W-bar (eq 49) does not have rank 11 (Remark 6).
  AdaptiveController(std::vector<AdaptiveSample> samples, AdaptiveControllerConfig config = {});

  /// New offline samples (a waypoint's, AdaptiveServoConfig::waypoints): the W-bar terms, the
  /// fit and a preconditioned Gamma_2 are re-derived (Gamma_2 is then constant per waypoint);
  /// theta-hat is kept, or with theta0_fit starts from the new fit. False, and the model as it
  /// was, when they fail the constructor's checks. No allocation when P is unchanged.
  bool setSamples(const std::vector<AdaptiveSample>& samples);
  const std::vector<AdaptiveSample>& samples() const { return samples_; }

  /// One tick from x (m), s_1 (px) to the target s_star (px); returns v (m/s). No allocation.
  Vec3 step(const Vec3& x, const Vec2& s, const Vec2& s_star, double dt);
  void reset();

  const Vec11& theta() const { return theta_; }
  void setTheta(const Vec11& theta) { theta_ = theta; }
  int sampleCount() const { return static_cast<int>(samples_.size()); }

  /// W of eq 46 (2x11).
  static Mat2x11 regressionW(const Vec3& x, const Vec2& s);
  /// Y of eq 57 (2x11) for the command v.
  static Mat2x11 regressionY(const Vec3& v, const Vec2& s, const Vec2& s_star);
  /// Projection error eps (eq 43), 2.
  Vec2 projectionError(const Vec3& x, const Vec2& s) const;
  /// A-hat (eq 52), 2x3.
  Mat23 inputMatrix(const Vec2& s, const Vec2& s_star) const;
  /// RMS over the P samples of ||eps_j|| (eq 43) for theta (px): how well theta fits them.
  double sampleResidual(const Vec11& theta) const;
  /// The samples' weighted least-squares theta (Remark 8), where the W-bar term of eq 58 pulls
  /// theta-hat; on an analytic plant the true theta.
  const Vec11& fittedTheta() const { return theta_fit_; }
  /// Gamma_2^-1 (11x11): diagonal, or the preconditioned one.
  const Mat11& gammaInverse() const { return Gamma_inv_; }

  /// R = 1/2 k_s z_1 ds^T ds + 1/2 dtheta^T Gamma_2^-1 dtheta, with the true (scaled) depth z_1
  /// and true theta. Eq 61 prints the first term without k_s; but Y (eq 57) already carries k_s
  /// through v, and the cross terms of eq 62 cancel only with this weighting (for k_s = 1 the
  /// two agree).
  double lyapunov(double z1, const Vec2& ds, const Vec11& theta_true) const;

 private:
  void prepare();  // checks the samples, sums their W-bar terms, fits them; sets Gamma_2^-1

  std::vector<AdaptiveSample> samples_;
  std::vector<AdaptiveSample> previous_;  // setSamples' way back
  AdaptiveControllerConfig config_;
  VecX K2_;       // 2 + 2P diagonal
  Mat11 WtKW_P_;  // sum over the P samples of W_j^T K_2j W_j
  Vec11 WtKc_P_;  // sum of W_j^T K_2j c_j, where eps_j = W_j theta - c_j
  Mat11 Gamma_inv_;
  Vec11 scale_;  // 1 / W-bar's column norms: the solves are done on S M S, S = diag(scale_)
  Vec11 theta_fit_;
  Vec11 theta_;
  Eigen::LLT<Mat11> llt_;
};

}  // namespace deformservo
