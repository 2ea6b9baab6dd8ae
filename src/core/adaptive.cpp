#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>

#include <deformservo/control/adaptive.hpp>
#include <deformservo/core/check.hpp>
#include <deformservo/model/parameters.hpp>

namespace deformservo {

void AdaptiveControllerConfig::validate() const {
  DS_REQUIRE(ks > 0 && std::isfinite(ks), "AdaptiveControllerConfig.ks",
             describe("k_s (eq 53) must be positive, got ", ks));
  DS_REQUIRE(K2.size() > 0 && (K2.array() > 0).all() && K2.allFinite(),
             "AdaptiveControllerConfig.K2",
             "every entry of K_2 (eq 58) must be positive and finite");
  DS_REQUIRE((Gamma2.array() > 0).all() && Gamma2.allFinite(), "AdaptiveControllerConfig.Gamma2",
             "every entry of Gamma_2 (eq 72) must be positive and finite");
  DS_REQUIRE(std::isfinite(a_fixed) && a_fixed != 0.0, "AdaptiveControllerConfig.a_fixed",
             "must be finite and non-zero");
  DS_REQUIRE(theta0.size() == 0 || (theta0.size() == kParamsPerPoint && theta0.allFinite()),
             "AdaptiveControllerConfig.theta0",
             describe("must be empty or have 11 finite entries, got ", theta0.size()));
  DS_REQUIRE(rate > 0 && std::isfinite(rate), "AdaptiveControllerConfig.rate",
             describe("the preconditioned adaptation rate must be positive (1/s), got ", rate));
  DS_REQUIRE(min_relative_sigma > 0, "AdaptiveControllerConfig.min_relative_sigma",
             "must be positive");
}

Mat2x11 AdaptiveController::regressionW(const Vec3& x, const Vec2& s) {
  Mat2x11 W = Mat2x11::Zero();  // eq 46
  W.block<1, 3>(0, 0) = x.transpose();
  W.block<1, 3>(1, 3) = x.transpose();
  W.block<1, 3>(0, 6) = -s.x() * x.transpose();
  W.block<1, 3>(1, 6) = -s.y() * x.transpose();
  W(0, 9) = 1.0;
  W(1, 10) = 1.0;
  return W;
}

Mat2x11 AdaptiveController::regressionY(const Vec3& v, const Vec2& s, const Vec2& s_star) {
  Mat2x11 Y = Mat2x11::Zero();  // eq 57
  Y.block<1, 3>(0, 0) = -v.transpose();
  Y.block<1, 3>(1, 3) = -v.transpose();
  Y.block<1, 3>(0, 6) = 0.5 * (s.x() + s_star.x()) * v.transpose();
  Y.block<1, 3>(1, 6) = 0.5 * (s.y() + s_star.y()) * v.transpose();
  return Y;
}

AdaptiveController::AdaptiveController(std::vector<AdaptiveSample> samples,
                                       AdaptiveControllerConfig config)
    : samples_(std::move(samples)), config_(std::move(config)) {
  config_.validate();
  prepare();
  previous_.reserve(samples_.size());
  reset();
}

bool AdaptiveController::setSamples(const std::vector<AdaptiveSample>& samples) {
  previous_ = samples_;  // no allocation when P is unchanged
  samples_ = samples;
  try {
    prepare();
  } catch (const std::invalid_argument&) {
    samples_ = previous_;  // the model it had: those samples passed prepare() before
    prepare();
    return false;
  }
  if (config_.theta0_fit) theta_ = theta_fit_;
  return true;
}

void AdaptiveController::prepare() {
  const int P = static_cast<int>(samples_.size());
  DS_REQUIRE(P >= 6, "AdaptiveController",
             describe("needs P >= 6 offline samples (Assumption 5.1), got ", P));
  for (int j = 0; j < P; ++j) {
    DS_REQUIRE(samples_[j].x.allFinite() && samples_[j].s.allFinite(), "AdaptiveController",
               describe("sample ", j, " is not finite"));
  }
  const int rows = 2 + 2 * P;
  DS_REQUIRE(config_.K2.size() == 1 || config_.K2.size() == rows, "AdaptiveControllerConfig.K2",
             describe("needs 1 or 2 + 2P = ", rows, " entries, got ", config_.K2.size()));
  if (config_.K2.size() == 1) {
    K2_.setConstant(rows, config_.K2(0));  // no allocation when P is unchanged
  } else {
    K2_ = config_.K2;
  }

  // Remark 6: W-bar must have rank 11. Test the sample rows with columns scaled to unit norm,
  // since metres, pixels and pixel-metres differ by orders of magnitude.
  Mat11 WtW = Mat11::Zero();
  WtKW_P_.setZero();
  WtKc_P_.setZero();
  for (int j = 0; j < P; ++j) {
    const Mat2x11 W = regressionW(samples_[j].x, samples_[j].s);
    const Mat2 K = K2_.segment<2>(2 + 2 * j).asDiagonal();
    WtW += W.transpose() * W;
    WtKW_P_ += W.transpose() * K * W;
    WtKc_P_ += W.transpose() * K * (config_.a_fixed * samples_[j].s);  // eps_j = W_j th - a s_j
  }
  const Vec11 scale = WtW.diagonal().cwiseSqrt().cwiseMax(1e-300).cwiseInverse();
  scale_ = scale;
  const Mat11 normalised = scale.asDiagonal() * WtW * scale.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Mat11> es(normalised);
  const double lo = std::max(es.eigenvalues()(0), 0.0);
  const double hi = es.eigenvalues()(kParamsPerPoint - 1);
  DS_REQUIRE(
      hi > 0 && std::sqrt(lo / hi) > config_.min_relative_sigma, "AdaptiveController",
      describe("the offline samples are collinear or degenerate: W-bar (eq 49) has rank < 11 "
               "(relative singular value ",
               hi > 0 ? std::sqrt(lo / hi) : 0.0, "); choose P >= 6 non-collinear x(t_j)"));
  // Positive definite by the rank test; the Cholesky of the scaled matrix is well conditioned.
  const Mat11 scaled_M = scale.asDiagonal() * WtKW_P_ * scale.asDiagonal();
  const Eigen::LLT<Mat11> fit(scaled_M);
  DS_REQUIRE(fit.info() == Eigen::Success, "AdaptiveController",
             "sum_j W_j^T K_2j W_j is not positive definite");
  theta_fit_ = scale.asDiagonal() * fit.solve(scale.asDiagonal() * WtKc_P_);
  if (config_.preconditioned) {
    Gamma_inv_ = WtKW_P_ / config_.rate;
  } else {
    Gamma_inv_ = config_.Gamma2.cwiseInverse().asDiagonal();
  }
}

void AdaptiveController::reset() {
  if (config_.theta0_fit) {
    theta_ = theta_fit_;
  } else {
    theta_ =
        config_.theta0.size() == kParamsPerPoint ? Vec11(config_.theta0) : Vec11::Constant(0.1);
  }
}

double AdaptiveController::sampleResidual(const Vec11& theta) const {
  double sum = 0.0;
  for (const AdaptiveSample& q : samples_) {
    sum += (regressionW(q.x, q.s) * theta - config_.a_fixed * q.s).squaredNorm();
  }
  return std::sqrt(sum / static_cast<double>(samples_.size()));
}

Mat23 AdaptiveController::inputMatrix(const Vec2& s, const Vec2& s_star) const {
  return params::GC(theta_) - 0.5 * (s + s_star) * params::g3C(theta_).transpose();  // eq 52
}

Vec2 AdaptiveController::projectionError(const Vec3& x, const Vec2& s) const {
  return regressionW(x, s) * theta_ - config_.a_fixed * s;  // eq 43 = W theta-hat - a_1 s_1
}

double AdaptiveController::lyapunov(double z1, const Vec2& ds, const Vec11& theta_true) const {
  const Vec11 d = theta_ - theta_true;
  return 0.5 * config_.ks * z1 * ds.squaredNorm() + 0.5 * d.dot(Gamma_inv_ * d);
}

Vec3 AdaptiveController::step(const Vec3& x, const Vec2& s, const Vec2& s_star, double dt) {
  DS_REQUIRE(dt > 0 && std::isfinite(dt), "AdaptiveController::step",
             describe("dt must be positive, got ", dt));
  if (!x.allFinite() || !s.allFinite()) return Vec3::Zero();
  const Vec2 ds = s - s_star;
  const Vec3 v = -inputMatrix(s, s_star).transpose() * (config_.ks * ds);  // eq 53
  const Mat2x11 Y = regressionY(v, s, s_star);
  const Mat2x11 W = regressionW(x, s);
  const Mat2 K0 = K2_.head<2>().asDiagonal();
  // eq 58, backward Euler on the W-bar term:
  // (Gamma^-1 + dt W-bar^T K W-bar) theta+ = Gamma^-1 theta - dt Y^T k_s ds + dt W-bar^T K c.
  Mat11 M = WtKW_P_ + W.transpose() * K0 * W;
  M *= dt;
  M += Gamma_inv_;
  const Vec11 rhs = Gamma_inv_ * theta_ - dt * Y.transpose() * (config_.ks * ds) +
                    dt * (WtKc_P_ + W.transpose() * K0 * (config_.a_fixed * s));
  // Solved on S M S: M's diagonal spans orders of magnitude (metre, pixel-metre and unit
  // columns).
  llt_.compute(scale_.asDiagonal() * M * scale_.asDiagonal());
  if (llt_.info() != Eigen::Success) return v;  // theta-hat kept rather than made non-finite
  theta_ = scale_.asDiagonal() * llt_.solve(scale_.asDiagonal() * rhs);
  return v;
}

}  // namespace deformservo
