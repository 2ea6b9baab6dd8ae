// Estimators of ds/dx (section 4, section 6.6) and the filter of eq 70, on analytic plants with
// known parameters: the identities the paper proves (eqs 24, 30) and convergence.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <random>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include <deformservo/estimation/affine_estimator.hpp>
#include <deformservo/estimation/broyden.hpp>
#include <deformservo/estimation/filter.hpp>
#include <deformservo/estimation/flow_estimator.hpp>
#include <deformservo/estimation/registry.hpp>
#include <deformservo/model/analytic_scenes.hpp>
#include <deformservo/model/parameters.hpp>
#include <deformservo/servo/loops.hpp>

#include "support/alloc_counter.hpp"
#include "support/seeded.hpp"

namespace deformservo {
namespace {

// A smooth, persistently exciting end-effector trajectory: three sines of distinct frequencies
// (rad/s: 1.1, 1.7, 2.3 times `rate`). The transverse directions of J are learnt at the rate at
// which the motion direction turns, so identification tests use a faster rate.
struct Excitation {
  Vec3 x0;
  double amplitude = 0.02;  // m
  double rate = 1.0;
  Vec3 w() const { return rate * Vec3(1.1, 1.7, 2.3); }
  Vec3 x(double t) const {
    const Vec3 f = w();
    return x0 +
           amplitude * Vec3(std::sin(f(0) * t), std::sin(f(1) * t + 0.5), std::sin(f(2) * t + 1));
  }
  Vec3 xdot(double t) const {
    const Vec3 f = w();
    return amplitude * Vec3(f(0) * std::cos(f(0) * t), f(1) * std::cos(f(1) * t + 0.5),
                            f(2) * std::cos(f(2) * t + 1));
  }
};

MatX denseQ(const Vec3& x, const Vec3& xdot, const VecX& s, const VecX& sdot) {
  const int k = static_cast<int>(s.size() / 2);
  MatX Q = MatX::Zero(2 * k, 11 * k);  // eq 25
  for (int i = 0; i < k; ++i) {
    Q.block<2, 11>(2 * i, 11 * i) =
        FlowEstimator::regressionBlock(x, xdot, s.segment<2>(2 * i), sdot.segment<2>(2 * i));
  }
  return Q;
}

TEST(FlowEstimator, FlowErrorIsLinearInTheParameterError) {  // eq 24
  DS_SEEDED_RNG(rng);
  std::normal_distribution<double> n(0.0, 1.0);
  const AnalyticPlant plant = makeSheetPlant(5);
  const VecX theta = plant.trueTheta(1.0);
  for (int trial = 0; trial < testing::testCases(20); ++trial) {
    const Vec3 x = Vec3(0.5, 0.15, -0.15) + 0.03 * Vec3(n(rng), n(rng), n(rng));
    const Vec3 xdot = 0.02 * Vec3(n(rng), n(rng), n(rng));
    const VecX s = plant.pixels(x);
    const VecX sdot = plant.pointJacobian(x) * xdot;  // the true flow (eq 10)
    VecX theta_hat = theta;
    for (Eigen::Index j = 0; j < theta.size(); ++j)
      theta_hat(j) += 0.1 * std::abs(theta(j)) * n(rng);
    FlowEstimator est(5);
    est.setTheta(theta_hat, x, s);
    est.update({0.004, x, xdot, s, sdot});
    const VecX expected = denseQ(x, xdot, s, sdot) * (theta_hat - theta);
    EXPECT_LT((est.flowError() - expected).norm(), 1e-9 * std::max(1.0, expected.norm()));
  }
}

class FlowLyapunov : public ::testing::TestWithParam<Integration> {};

TEST_P(FlowLyapunov, NeverIncreasesAndFollowsEq30) {
  const AnalyticPlant plant = makeSheetPlant(4);
  const VecX theta = plant.trueTheta(1.0);
  FlowEstimatorConfig cfg;
  cfg.integration = GetParam();
  FlowEstimator est(4, cfg);
  const Excitation ex{Vec3(0.5, 0.15, -0.15)};
  const double dt = GetParam() == Integration::kExplicit ? 1e-4 : 4e-3;
  est.setTheta(VecX::Ones(44), ex.x(0), plant.pixels(ex.x(0)));
  double L = est.lyapunov(theta);
  const double L0 = L;
  int checked = 0;
  for (int i = 0; i < static_cast<int>(5.0 / dt); ++i) {
    const double t = i * dt;
    const Vec3 x = ex.x(t), xdot = ex.xdot(t);
    const VecX s = plant.pixels(x);
    const VecX sdot = plant.pointJacobian(x) * xdot;
    est.update({dt, x, xdot, s, sdot});
    const double L_next = est.lyapunov(theta);
    ASSERT_LE(L_next, L * (1 + 1e-12) + 1e-12) << "tick " << i;  // eq 30: L-dot <= 0
    if (GetParam() == Integration::kExplicit && i % 100 == 0) {
      const double eKe = est.flowError().squaredNorm();  // K_1 = I
      if (eKe > 1e-6 * L0) {
        EXPECT_NEAR((L_next - L) / dt, -eKe, 0.05 * eKe) << "tick " << i;  // eq 30 itself
        ++checked;
      }
    }
    L = L_next;
  }
  EXPECT_LT(L, L0);
  if (GetParam() == Integration::kExplicit) {
    EXPECT_GT(checked, 10);
  }
}

INSTANTIATE_TEST_SUITE_P(BothIntegrations, FlowLyapunov,
                         ::testing::Values(Integration::kExplicit, Integration::kImplicit));

// Runs an estimator over the excitation with exact flows; returns the relative flow error of
// J-hat xdot against the true sdot over the last second, and the relative Jacobian error.
template <typename E>
std::pair<double, double> runExcited(E& est, const AnalyticPlant& plant, double duration,
                                     Excitation ex = {Vec3(0.5, 0.15, -0.15)},
                                     double flow_noise = 0.0) {
  const double dt = 0.004;
  std::mt19937_64 rng(7);  // fixed: the noise is part of the set-up, not a random test
  std::normal_distribution<double> noise(0.0, flow_noise > 0 ? flow_noise : 1.0);
  double num = 0, den = 0, jac = 0;
  int tail = 0;
  for (int i = 0; i < static_cast<int>(duration / dt); ++i) {
    const double t = i * dt;
    const Vec3 x = ex.x(t), xdot = ex.xdot(t);
    const VecX s = plant.pixels(x);
    const PointJacobian Jtrue = plant.pointJacobian(x);
    const VecX sdot = Jtrue * xdot;
    VecX measured = sdot;
    if (flow_noise > 0)
      for (Eigen::Index j = 0; j < measured.size(); ++j) measured(j) += noise(rng);
    est.update({dt, x, xdot, s, measured});
    if (t > duration - 1.0) {
      num += (est.pointJacobian() * xdot - sdot).squaredNorm();
      den += sdot.squaredNorm();
      jac += (est.pointJacobian() - Jtrue).norm() / Jtrue.norm();
      ++tail;
    }
  }
  return {std::sqrt(num / den), jac / tail};
}

TEST(FlowEstimator, ReconstructsTheFlowUnderExcitingMotion) {
  const AnalyticPlant plant = makeSheetPlant(6);
  FlowEstimator est(6);
  const auto [flow, jac] = runExcited(est, plant, 60.0, {Vec3(0.5, 0.15, -0.15), 0.01, 5.0});
  EXPECT_LT(flow, 1e-2) << "J-hat xdot must reconstruct the flow";
  EXPECT_LT(jac, 5e-2) << "with persistent excitation J-hat tends to J";
  EXPECT_LT(est.flowError().norm(), 1.0);  // px * (depth units) per s
}

// Identifiability under persistent excitation, exact flows: the rates at which eq 27 learns
// theta-hat are the eigenvalues of Gamma^1/2 (sum F^T K F dt / T) Gamma^1/2 over the motion
// (eq 26's regressor F, the 9 entries it excites); they span many decades, so theta-hat stays
// far from the plant's theta along the slow directions while J-hat_s, which the fast ones carry,
// tends to the plant's. The same motion teaches the affine estimator about twice as fast, which
// is why step 1's few seconds leave the perspective estimate off (README, Sweeps).
TEST(FlowEstimator, PersistentExcitationIdentifiesJButNotTheta) {
  const AnalyticPlant plant = makeSheetPlant(6);
  const Excitation ex{Vec3(0.5, 0.15, -0.15), 0.01, 5.0};
  FlowEstimator longer(6), brief(6);
  AffineEstimator affine(6);
  const double jac_long = runExcited(longer, plant, 60.0, ex).second;
  const double jac_brief = runExcited(brief, plant, 6.0, ex).second;
  const double jac_affine = runExcited(affine, plant, 6.0, ex).second;
  const VecX theta = plant.trueTheta();
  const double theta_err = (longer.theta() - theta).norm() / theta.norm();
  // Marker 0's learning rates over the same 60 s (K_1 = I).
  const double dt = 0.004, T = 60.0;
  Eigen::Matrix<double, 9, 9> info = Eigen::Matrix<double, 9, 9>::Zero();
  for (int i = 0; i < static_cast<int>(T / dt); ++i) {
    const Vec3 x = ex.x(i * dt), xdot = ex.xdot(i * dt);
    const VecX s = plant.pixels(x);
    const VecX sdot = plant.pointJacobian(x) * xdot;
    const Mat2x11 F = FlowEstimator::regressionBlock(x, xdot, s.head<2>(), sdot.head<2>());
    info += F.leftCols<9>().transpose() * F.leftCols<9>() * (dt / T);
  }
  const Eigen::Matrix<double, 9, 1> g = FlowEstimatorConfig{}.gamma.head<9>().cwiseSqrt();
  const Eigen::Matrix<double, 9, 9> scaled = g.asDiagonal() * info * g.asDiagonal();
  const Eigen::Matrix<double, 9, 1> rates =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 9, 9>>(scaled).eigenvalues();
  std::printf(
      "[  STATS   ] J-hat error: perspective %.3f at 6 s, %.3f at 60 s; affine %.3f at 6 s;"
      " theta-hat error at 60 s %.2f; learning rates %.3g .. %.3g 1/s\n",
      jac_brief, jac_long, jac_affine, theta_err, rates(0), rates(8));
  EXPECT_LT(jac_long, 5e-2);
  EXPECT_GT(theta_err, 0.5) << "theta is not identified by the flow";
  EXPECT_LT(rates(0) * T, 1.0) << "some direction of theta is not learnt within the run";
  EXPECT_GT(rates(8) * T, 100.0) << "others are learnt many times over";
  // Measured 0.35 against 0.18.
  EXPECT_GT(jac_brief, 1.5 * jac_affine) << "the affine estimator learns the same motion faster";
}

// The least-squares adaptation (perspective_ls) on the same persistent excitation, against the
// analytic plant's J: every excited direction is learnt at once, so J-hat is within 10 % after
// 2 s where eq 27's gradient is still 0.4 off; with 2 px/s of noise on the measured flow the
// gradient's J-hat drifts (the flow is in its regressor), the least-squares one stays close.
TEST(FlowEstimator, LeastSquaresLearnsEveryExcitedDirectionAtOnce) {
  const AnalyticPlant plant = makeSheetPlant(6);
  const Excitation ex{Vec3(0.5, 0.15, -0.15), 0.01, 5.0};
  FlowEstimatorConfig ls;
  ls.adaptation = FlowEstimatorConfig::Adaptation::kLeastSquares;
  FlowEstimator gradient(6), least_squares(6, ls);
  const double jac_gradient = runExcited(gradient, plant, 2.0, ex).second;
  const double jac_ls = runExcited(least_squares, plant, 2.0, ex).second;
  FlowEstimator noisy_gradient(6), noisy_ls(6, ls);
  const double noisy_jac_gradient = runExcited(noisy_gradient, plant, 20.0, ex, 2.0).second;
  const double noisy_jac_ls = runExcited(noisy_ls, plant, 20.0, ex, 2.0).second;
  std::printf(
      "[  STATS   ] J-hat error after 2 s: gradient %.3f, least squares %.3f; after 20 s with "
      "2 px/s of flow noise: gradient %.3f, least squares %.3f\n",
      jac_gradient, jac_ls, noisy_jac_gradient, noisy_jac_ls);
  EXPECT_GT(jac_gradient, 0.3);
  EXPECT_LT(jac_ls, 0.1);
  EXPECT_GT(noisy_jac_gradient, 0.3);
  EXPECT_LT(noisy_jac_ls, 0.1);
  // P stays between 0 and its prior (no wind-up), symmetric.
  for (int i = 0; i < 6; ++i) {
    const Mat11 P = noisy_ls.gain(i);
    const Mat11 prior = FlowEstimatorConfig{}.gamma.asDiagonal();
    EXPECT_LT((P - P.transpose()).norm(), 1e-9 * P.norm());
    const Eigen::SelfAdjointEigenSolver<Mat11> below(prior - P), above(P);
    EXPECT_GT(below.eigenvalues().minCoeff(), -1e-9 * prior.norm()) << "marker " << i;
    EXPECT_GT(above.eigenvalues().minCoeff(), 0.0) << "marker " << i;
  }
}

// Its first step, from P = Gamma_1, is eq 27's backward Euler step exactly.
TEST(FlowEstimator, LeastSquaresStartsAsTheImplicitGradientStep) {
  const AnalyticPlant plant = makeSheetPlant(3);
  FlowEstimatorConfig ls;
  ls.adaptation = FlowEstimatorConfig::Adaptation::kLeastSquares;
  FlowEstimator gradient(3), least_squares(3, ls);
  const Vec3 x(0.5, 0.15, -0.15), xdot(0.01, -0.02, 0.005);
  const VecX s = plant.pixels(x), sdot = plant.pointJacobian(x) * xdot;
  gradient.update({0.004, x, xdot, s, sdot});
  least_squares.update({0.004, x, xdot, s, sdot});
  EXPECT_GT((gradient.theta() - VecX::Ones(33)).norm(), 1e-6) << "the step moved theta";
  EXPECT_LT((least_squares.theta() - gradient.theta()).norm(), 1e-12);
  EXPECT_LT((least_squares.gain(0) - gradient.gain(0)).norm(), FlowEstimatorConfig{}.gamma.norm())
      << "P moved away from Gamma_1 only by one measurement";
  EXPECT_GT((least_squares.gain(0) - gradient.gain(0)).norm(), 0.0);
}

// Eq 23 through the filter (FlowEstimatorConfig::kFiltered) is an identity of the plant: at the
// plant's theta its error is zero along any motion, also after a marker's gap (the filter
// restarts), so theta-hat stays there; no velocity is given to it.
TEST(FlowEstimator, TheFilteredRegressionHoldsExactlyOnThePlant) {
  const AnalyticPlant plant = makeSheetPlant(3);
  FlowEstimatorConfig c;
  c.regressor = FlowEstimatorConfig::Regressor::kFiltered;
  c.adaptation = FlowEstimatorConfig::Adaptation::kLeastSquares;
  FlowEstimator est(3, c);
  const Excitation ex{Vec3(0.5, 0.15, -0.15), 0.02, 2.0};
  const VecX theta = plant.trueTheta();
  est.setTheta(theta, ex.x(0), plant.pixels(ex.x(0)));
  const Vec3 nan = Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
  const VecX no_flow = VecX::Constant(6, std::numeric_limits<double>::quiet_NaN());
  MarkerMask valid(3, 1);
  double worst = 0.0, scale = 0.0;
  for (int i = 0; i < 1000; ++i) {
    const Vec3 x = ex.x(i * 0.004);
    valid[1] = i >= 300 && i < 400 ? 0 : 1;  // a gap of 0.4 s
    est.update({0.004, x, nan, plant.pixels(x), no_flow, &valid});
    worst = std::max(worst, est.flowError().norm());
    scale = std::max(scale, (plant.pointJacobian(x) * ex.xdot(i * 0.004)).norm());
  }
  EXPECT_LT(worst, 1e-9 * scale) << "the filtered eq 23 at the plant's theta";
  EXPECT_LT((est.theta() - theta).norm(), 1e-9 * theta.norm());
  EXPECT_GT(scale, 1.0) << "the motion moved the markers";
}

// Lost frames: a gap of one or two frames at 30 fps is bridged on the last pixel (the filtered
// eq 23 then errs by a few percent of the flow, and J-hat learns on), a longer one restarts the
// filters (exact, as above). With 30 % of the frames of every marker lost, J-hat after step 1
// is within 15 % of the plant's (measured 0.041; 0.027 with none lost).
TEST(FlowEstimator, FilteredRegressionBridgesLostFrames) {
  const AnalyticPlant plant = makeSheetPlant(6);
  auto run = [&](double dropout, double filter_time, double* worst_share) {
    FlowEstimatorConfig c;
    c.regressor = FlowEstimatorConfig::Regressor::kFiltered;
    c.adaptation = FlowEstimatorConfig::Adaptation::kLeastSquares;
    c.gamma *= 100.0;
    c.filter_time = filter_time;
    FlowEstimator est(6, c);
    std::mt19937_64 rng(5);  // fixed: the lost frames are part of the set-up
    std::bernoulli_distribution lost(dropout);
    const double dt = 0.004;
    const ExplorationMotion step1(Vec3::Constant(0.01), 2.0, dt);
    Vec3 x(0.5, 0.15, -0.15);
    if (worst_share != nullptr) est.setTheta(plant.trueTheta(), x, plant.pixels(x));
    MarkerMask valid(6, 1);
    VecX s = plant.pixels(x);
    const VecX no_flow = VecX::Constant(12, std::numeric_limits<double>::quiet_NaN());
    double worst = 0.0, scale = 0.0;
    for (long i = 0; i < step1.ticks(); ++i) {
      if (i % 8 == 0) {  // a frame every 32 ms, each marker lost with probability `dropout`
        s = plant.pixels(x);
        for (int m = 0; m < 6; ++m) valid[static_cast<std::size_t>(m)] = lost(rng) ? 0 : 1;
      }
      const Vec3 v = step1.velocity(i);
      est.update({dt, x, v, s, no_flow, &valid});
      worst = std::max(worst, est.flowError().norm());
      scale = std::max(scale, (plant.pointJacobian(x) * v).norm());
      x += dt * v;
    }
    if (worst_share != nullptr) *worst_share = worst / scale;
    const PointJacobian J = plant.pointJacobian(x);
    return (est.pointJacobian() - J).norm() / J.norm();
  };
  double share = 0.0;
  run(0.3, 0.5, &share);  // at the plant's theta: the bridged regression's own error
  const double bridged = run(0.3, 0.5, nullptr), clean = run(0.0, 0.5, nullptr);
  std::printf(
      "[  STATS   ] 30 %% of frames lost: filtered eq 23 at the true theta within %.3g of the "
      "largest flow; J-hat error after step 1 %.3f (no frame lost: %.3f)\n",
      share, bridged, clean);
  EXPECT_LT(share, 0.05);
  EXPECT_LT(bridged, 0.15);
  EXPECT_LT(clean, 0.05);
}

// Algorithm 1 step 1 on the analytic sheet with the paper's speeds, pixels with 0.3 px of
// noise at 30 fps and s-dot from eq 70's filter: eq 27 on that flow ends its 6 s far off the
// plant's J (the flow's noise is in its regressor); perspective_ls (the filtered regression,
// least squares, 10 s memory) is within 15 %, like the affine estimator, and within 5 % without
// noise. Measured 0.096 and 0.027 (0.038 with 100 s of memory).
TEST(FlowEstimator, FilteredLeastSquaresIsRobustToPixelNoise) {
  const AnalyticPlant plant = makeSheetPlant(6);
  auto run = [&](const std::string& type, double sigma) {
    const std::unique_ptr<PointJacobianEstimator> est = makeEstimator(type, 6);
    std::mt19937_64 rng(11);  // fixed: the noise is part of the set-up
    std::normal_distribution<double> noise(0.0, 1.0);
    const double dt = 0.004;
    const ExplorationMotion step1(Vec3::Constant(0.01), 2.0, dt);
    FilteredDifferentiator diff(12, 30.0);
    Vec3 x(0.5, 0.15, -0.15);
    VecX s;
    for (long i = 0; i < step1.ticks(); ++i) {
      if (i % 8 == 0) {  // a frame every 32 ms: the last one held in between
        s = plant.pixels(x);
        for (Eigen::Index j = 0; j < s.size(); ++j) s(j) += sigma * noise(rng);
      }
      const Vec3 v = step1.velocity(i);
      est->update({dt, x, v, s, diff.update(s, dt)});
      x += dt * v;
    }
    const PointJacobian J = plant.pointJacobian(x);
    return (est->pointJacobian() - J).norm() / J.norm();
  };
  const double paper = run("perspective", 0.3), ls = run("perspective_ls", 0.3);
  const double affine = run("affine", 0.3), clean = run("perspective_ls", 0.0);
  std::printf(
      "[  STATS   ] J-hat error after step 1, 0.3 px noise: perspective %.3f, perspective_ls "
      "%.3f, affine %.3f; perspective_ls without noise %.3f\n",
      paper, ls, affine, clean);
  EXPECT_GT(paper, 1.0);
  EXPECT_LT(ls, 0.15);
  EXPECT_LT(affine, 0.15);
  EXPECT_LT(clean, 0.05);
}

TEST(FlowEstimator, GuardsDepthEstimatesNearZero) {
  const AnalyticPlant plant = makeSheetPlant(2);
  FlowEstimator est(2);
  const Vec3 x(0.5, 0.15, -0.15);
  VecX theta = plant.trueTheta(1.0);
  // Marker 1: g3C chosen so that z-hat = g3C x + 1 = 0 exactly.
  theta.segment<3>(11 + 6) = -x / x.squaredNorm();
  const VecX s = plant.pixels(x);
  est.setTheta(theta, x, s);
  EXPECT_EQ(est.guardedMarkers(), 1);
  EXPECT_TRUE(est.pointJacobian().allFinite());
  EXPECT_NEAR(est.depthEstimates()(1), 0.0, 1e-12);
}

// z-hat_i swept through zero (by g3^T C_i): eq 32 divides by z-hat_i where |z-hat_i| >= min_depth
// and by min_depth with z-hat_i's sign below it, so J-hat stays bounded and keeps its sign.
TEST(FlowEstimator, DepthGuardKeepsTheSignAndBoundsJHatThroughZero) {
  const AnalyticPlant plant = makeSheetPlant(1);
  FlowEstimator est(1);
  const double min_depth = est.config().min_depth;
  const Vec3 x(0.5, 0.15, -0.15);
  const VecX s = plant.pixels(x);
  VecX theta = plant.trueTheta(1.0);
  int guarded = 0, negative = 0;
  for (double z : {0.5, 0.01, 2e-3, 1.001e-3, 0.999e-3, 5e-4, 1e-9, -1e-9, -5e-4, -0.999e-3,
                   -1.001e-3, -0.02, -0.5}) {
    // z-hat = g3C x + a_fixed: put the whole offset along x.
    theta.segment<3>(6) = (z - est.config().a_fixed) * x / x.squaredNorm();
    est.setTheta(theta, x, s);
    const double z_hat = est.depthEstimates()(0);
    ASSERT_NEAR(z_hat, z, 1e-12);
    const Mat23 T = params::depthIndependentJacobian(Vec11(theta), Vec2(s));
    const double divisor = std::abs(z_hat) >= min_depth ? z_hat
                           : std::signbit(z_hat)        ? -min_depth
                                                        : min_depth;
    const bool guard = std::abs(z_hat) < min_depth;
    guarded += guard ? 1 : 0;
    negative += divisor < 0 ? 1 : 0;
    EXPECT_EQ(est.guardedMarkers(), guard ? 1 : 0) << "z-hat " << z_hat;
    const PointJacobian& J = est.pointJacobian();
    EXPECT_LT((J - T / divisor).norm(), 1e-12 * T.norm() / min_depth) << "z-hat " << z_hat;
    EXPECT_LE(J.norm(), T.norm() / min_depth * (1 + 1e-12)) << "bounded at z-hat " << z_hat;
  }
  EXPECT_EQ(guarded, 6);
  EXPECT_EQ(negative, 6);
}

// The backward Euler step of eq 27 solves theta+ = theta - dt Gamma F^T K (F theta+ - a sdot)
// for theta+ (the flow error at the new parameters), whatever dt, K_1 and Gamma_1.
TEST(FlowEstimator, ImplicitUpdateSolvesTheBackwardEulerEquation) {
  DS_SEEDED_RNG(rng);
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.2, 5.0);
  const AnalyticPlant plant = makeSheetPlant(1);
  for (int trial = 0; trial < testing::testCases(30); ++trial) {
    FlowEstimatorConfig cfg;
    for (int j = 0; j < 11; ++j) cfg.gamma(j) *= u(rng);
    Mat2 A;
    A << n(rng), n(rng), n(rng), n(rng);
    cfg.K1 = {A * A.transpose() + 0.5 * Mat2::Identity()};
    cfg.a_fixed = u(rng);
    FlowEstimator est(1, cfg);
    const Vec3 x = Vec3(0.5, 0.15, -0.15) + 0.03 * Vec3(n(rng), n(rng), n(rng));
    const Vec3 xdot = 0.05 * Vec3(n(rng), n(rng), n(rng));
    const VecX s = plant.pixels(x);
    const VecX sdot = plant.pointJacobian(x) * xdot + 5.0 * Vec2(n(rng), n(rng));
    VecX theta = plant.trueTheta(1.0);
    for (Eigen::Index j = 0; j < theta.size(); ++j)
      theta(j) += 0.3 * (std::abs(theta(j)) + 1e-3) * n(rng);
    est.setTheta(theta, x, s);
    const double dt = trial % 3 == 0 ? 0.004 : (trial % 3 == 1 ? 0.05 : 1e-4);
    est.update({dt, x, xdot, s, sdot});
    const VecX& next = est.theta();
    const Mat2x11 F = FlowEstimator::regressionBlock(x, xdot, Vec2(s), Vec2(sdot));
    const Vec2 e_next = F * next - cfg.a_fixed * sdot;
    const VecX residual =
        next - theta + dt * cfg.gamma.cwiseProduct(F.transpose() * (cfg.K1[0] * e_next));
    const double step = (next - theta).norm();
    ASSERT_GT(step, 0.0);
    EXPECT_LT(residual.norm(), 1e-9 * step) << "dt " << dt << ", step " << step;
  }
}

TEST(FlowEstimator, HoldsMarkersThatWereNotSeen) {
  const AnalyticPlant plant = makeSheetPlant(3);
  FlowEstimator est(3);
  const Vec3 x(0.5, 0.15, -0.15), xdot(0.01, -0.02, 0.01);
  const VecX s = plant.pixels(x), sdot = plant.pointJacobian(x) * xdot;
  const MarkerMask valid = {1, 0, 1};
  const VecX before = est.theta();
  est.update({0.004, x, xdot, s, sdot, &valid});
  EXPECT_TRUE(est.theta().segment<11>(11).isApprox(before.segment<11>(11)));
  EXPECT_FALSE(est.theta().segment<11>(0).isApprox(before.segment<11>(0)));
}

TEST(FlowEstimator, RejectsBadInput) {
  FlowEstimatorConfig bad;
  bad.gamma(3) = 0;
  try {
    FlowEstimator e(2, bad);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("FlowEstimatorConfig.gamma"), std::string::npos);
  }
  FlowEstimatorConfig k1;
  k1.K1 = {Mat2::Identity()};
  EXPECT_THROW(FlowEstimator(2, k1), std::invalid_argument);  // needs k blocks
  k1.K1 = {Mat2::Identity(), -Mat2::Identity()};
  EXPECT_THROW(FlowEstimator(2, k1), std::invalid_argument);  // not positive definite
  FlowEstimator est(2);
  const Vec3 x = Vec3::Zero();
  const VecX s3 = VecX::Zero(6), s4 = VecX::Zero(4);
  EXPECT_THROW(est.update({0.004, x, x, s3, s3}), std::invalid_argument);
  EXPECT_THROW(est.update({0.0, x, x, s4, s4}), std::invalid_argument);
  EXPECT_THROW(FlowEstimator(0), std::invalid_argument);
}

TEST(BroydenEstimator, SecantUpdatesConvergeOnALinearMap) {
  DS_SEEDED_RNG(rng);
  std::normal_distribution<double> n(0.0, 1.0);
  PointJacobian A(4, 3);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 3; ++c) A(r, c) = 500.0 * n(rng);
  BroydenEstimator est(2);
  const Vec3 x = Vec3::Zero();
  const VecX s = VecX::Zero(4);
  for (int i = 0; i < 4000; ++i) {
    const Vec3 xdot = 0.01 * Vec3(n(rng), n(rng), n(rng));
    const VecX sdot = A * xdot;
    est.update({0.004, x, xdot, s, sdot});
  }
  EXPECT_LT((est.pointJacobian() - A).norm() / A.norm(), 1e-6);
  EXPECT_GT(est.updates(), 3900);  // the few steps shorter than min_step accumulate
}

TEST(BroydenEstimator, AccumulatesTinyMotionInsteadOfUpdating) {
  BroydenConfig cfg;
  cfg.min_step = 1e-4;
  BroydenEstimator est(1, cfg);
  const Vec3 x = Vec3::Zero(), xdot(1e-3, 0, 0);  // 4 um per tick
  const VecX s = VecX::Zero(2), sdot = (VecX(2) << 1.0, 0.0).finished();
  for (int i = 0; i < 24; ++i) est.update({0.004, x, xdot, s, sdot});
  EXPECT_EQ(est.updates(), 0);
  est.update({0.004, x, xdot, s, sdot});  // 25 ticks: 100 um
  EXPECT_EQ(est.updates(), 1);
  EXPECT_NEAR(est.pointJacobian()(0, 0), cfg.gain * 1000.0, 1e-9);  // ds/dx = 1 px / 1 mm
  EXPECT_THROW(BroydenEstimator(1, BroydenConfig{2.5, 1e-5}), std::invalid_argument);
}

TEST(AffineEstimator, ConvergesOnAnAffineCamera) {
  DS_SEEDED_RNG(rng);
  std::normal_distribution<double> n(0.0, 1.0);
  PointJacobian A(6, 3);
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 3; ++c) A(r, c) = 400.0 * n(rng);
  for (auto integration : {Integration::kExplicit, Integration::kImplicit}) {
    AffineEstimatorConfig cfg;
    cfg.integration = integration;
    AffineEstimator est(3, cfg);
    const Excitation ex{Vec3::Zero(), 0.01, 5.0};
    const VecX s = VecX::Zero(6);
    for (int i = 0; i < 15000; ++i) {
      const double t = i * 0.004;
      const Vec3 x = ex.x(t), xdot = ex.xdot(t);
      const VecX sdot = A * xdot;  // s = A x + a: the affine camera
      est.update({0.004, x, xdot, s, sdot});
    }
    EXPECT_LT((est.pointJacobian() - A).norm() / A.norm(), 1e-3);
    EXPECT_LT(est.flowError().norm(), 1e-3 * (A * ex.xdot(60.0)).norm());
  }
}

TEST(Estimators, AllThreeReconstructThePerspectiveFlow) {
  // Section 6.6 compares them on a point; on the exact perspective plant each must follow the
  // flow, the perspective one best (its model is exact).
  const AnalyticPlant plant = makeSheetPlant(1);
  FlowEstimator flow(1);
  BroydenEstimator broyden(1);
  AffineEstimator affine(1);
  const double f = runExcited(flow, plant, 60.0).first;
  const double b = runExcited(broyden, plant, 60.0).first;
  const double a = runExcited(affine, plant, 60.0).first;
  EXPECT_LT(f, 0.01);
  EXPECT_LT(b, 0.1);
  EXPECT_LT(a, 0.1);
}

TEST(Estimators, UpdatesDoNotAllocate) {
  if (!testing::allocationCountingAvailable()) GTEST_SKIP() << "allocation counting off";
  const AnalyticPlant plant = makeSheetPlant(6);
  FlowEstimator flow(6);
  const auto flow_ls = makeEstimator("perspective_ls", 6);
  BroydenEstimator broyden(6);
  AffineEstimator affine(6);
  FilteredDifferentiator diff(12, 30.0);
  const Vec3 x(0.5, 0.15, -0.15), xdot(0.01, 0.02, -0.01);
  const VecX s = plant.pixels(x), sdot = plant.pointJacobian(x) * xdot;
  const MarkerMask valid(6, 1);
  diff.update(s, 0.004);
  testing::AllocationCounter counter;
  for (int i = 0; i < 10; ++i) {
    diff.update(s, 0.004);
    flow.update({0.004, x, xdot, s, sdot, &valid});
    flow_ls->update({0.004, x, xdot, s, sdot, &valid});
    broyden.update({0.004, x, xdot, s, sdot, &valid});
    affine.update({0.004, x, xdot, s, sdot, &valid});
  }
  EXPECT_EQ(counter.count(), 0);
}

// The optical flow from noisy pixels, against the true s-dot = ds/dx x-dot (eq 10) of the
// analytic plant: the Kalman velocity observer and eq 70's filtered difference, with pixel
// noise at the tracker's level, with every frame and with a 30 fps camera whose frames are held
// between ticks (the difference then sees a step every 8 ticks).
struct FlowErrors {
  double kalman, difference, flow;  // RMS px/s over the last 15 s
};

FlowErrors observeFlow(double noise_px, int ticks_per_frame, std::uint64_t seed) {
  const AnalyticPlant plant = makeSheetPlant(3);
  const Excitation ex{Vec3(0.5, 0.15, -0.15), 0.02, 1.0};
  const double dt = 0.004;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, noise_px);
  RateObserverConfig kc;
  kc.kind = RateObserverKind::kKalman;
  kc.accel_sd = 10.0;  // px/s^2: the default
  kc.noise_sd = std::max(noise_px, 0.01);
  RateObserver kalman(6, 30.0, kc), difference(6, 30.0);
  VecX s(6);
  double ek = 0, ed = 0, ef = 0;
  int tail = 0;
  for (int i = 0; i < 5000; ++i) {
    const double t = i * dt;
    if (i % ticks_per_frame == 0) {
      s = plant.pixels(ex.x(t));
      for (Eigen::Index j = 0; j < s.size(); ++j) s(j) += n(rng);
    }
    const VecX truth = plant.pointJacobian(ex.x(t)) * ex.xdot(t);
    const VecX& vk = kalman.update(s, dt);
    const VecX& vd = difference.update(s, dt);
    if (t >= 5.0) {
      ek += (vk - truth).squaredNorm();
      ed += (vd - truth).squaredNorm();
      ef += truth.squaredNorm();
      ++tail;
    }
  }
  return {std::sqrt(ek / tail), std::sqrt(ed / tail), std::sqrt(ef / tail)};
}

TEST(RateObserver, KalmanRecoversTheTrueFlowFromNoisyAndHeldFrames) {
  DS_SEEDED_RNG(rng);
  const FlowErrors clean = observeFlow(0.0, 1, rng());
  const FlowErrors noisy = observeFlow(0.2, 1, rng());
  const FlowErrors camera = observeFlow(0.2, 8, rng());
  std::printf(
      "[  STATS   ] flow RMS %.1f px/s; RMS error kalman / difference: clean %.3f / "
      "%.3f, 0.2 px %.3f / %.3f, 0.2 px at 31 fps %.3f / %.3f px/s\n",
      noisy.flow, clean.kalman, clean.difference, noisy.kalman, noisy.difference, camera.kalman,
      camera.difference);
  EXPECT_LT(clean.kalman, 0.05 * clean.flow) << "no noise: the observer follows the flow";
  EXPECT_LT(noisy.kalman, 0.25 * noisy.flow);
  EXPECT_LT(noisy.kalman, 0.5 * noisy.difference) << "less noise than eq 70 on differences";
  EXPECT_LT(camera.kalman, 0.6 * camera.difference) << "held frames are predicted, not steps";
}

TEST(RateObserver, LostCoordinatesArePredictedAndBadConfigsRefused) {
  RateObserverConfig kc;
  kc.kind = RateObserverKind::kKalman;
  RateObserver o(2, 30.0, kc);
  for (int i = 0; i <= 500; ++i) o.update(Vec2(10.0 * i * 0.004, 5.0), 0.004);  // 10 px/s
  EXPECT_NEAR(o.rate()(0), 10.0, 0.05);
  EXPECT_NEAR(o.rate()(1), 0.0, 0.05);
  const double v = o.rate()(0);
  o.update(Vec2(std::nan(""), 5.0), 0.004);  // coordinate 0 lost: predicted at its rate
  EXPECT_TRUE(o.rate().allFinite());
  EXPECT_NEAR(o.rate()(0), v, 1e-12);
  kc.noise_sd = 0;
  EXPECT_THROW(RateObserver(2, 30.0, kc), std::invalid_argument);
  kc.noise_sd = 0.2;
  kc.accel_sd = std::numeric_limits<double>::infinity();
  EXPECT_THROW(RateObserver(2, 30.0, kc), std::invalid_argument);
}

TEST(LowPassFilter, StepResponseIsExactFirstOrder) {  // eq 70
  LowPassFilter f(2, 20.0);
  f.update(VecX::Zero(2), 0.004);
  const VecX one = VecX::Ones(2);
  for (int i = 1; i <= 100; ++i) {
    f.update(one, 0.004);
    EXPECT_NEAR(f.value()(0), 1.0 - std::exp(-20.0 * 0.004 * i), 1e-12);
  }
  EXPECT_THROW(LowPassFilter(2, 0.0), std::invalid_argument);
  EXPECT_THROW(f.update(VecX::Ones(3), 0.004), std::invalid_argument);
}

TEST(FilteredDifferentiator, RecoversTheSlopeOfARamp) {
  FilteredDifferentiator d(1, 30.0);
  VecX v(1);
  for (int i = 0; i < 500; ++i) {
    v(0) = 3.0 + 7.5 * i * 0.004;
    d.update(v, 0.004);
  }
  EXPECT_NEAR(d.rate()(0), 7.5, 1e-9);
}

// A missing sample (NaN: a marker never seen, or not reported) never enters the filter: the
// entry's rate stays finite, the other entry is what it would be alone, the return after a gap
// is no jump of the gap's motion in one tick, and the ramp's slope comes back.
TEST(FilteredDifferentiator, NaNSamplesAreGapsNotPoison) {
  FilteredDifferentiator d(2, 30.0), alone(1, 30.0);
  VecX v(2), w(1);
  for (int i = 0; i < 1000; ++i) {
    const double t = i * 0.004;
    w(0) = v(1) = 1.0 - 2.0 * t;
    const bool gap = i < 5 || (i >= 300 && i < 320);  // never seen yet, then lost for 80 ms
    v(0) = gap ? std::nan("") : 3.0 + 7.5 * t;
    d.update(v, 0.004);
    alone.update(w, 0.004);
    ASSERT_TRUE(d.rate().allFinite()) << "tick " << i;
    ASSERT_EQ(d.rate()(1), alone.rate()(0)) << "tick " << i;
    if (i == 5) {
      EXPECT_EQ(d.rate()(0), 0.0) << "the first sample has rate 0";
    }
    if (i == 299 || i == 999) {
      EXPECT_NEAR(d.rate()(0), 7.5, 1e-6) << "tick " << i;
    }
    if (i >= 300 && i < 400) {
      EXPECT_LE(d.rate()(0), 7.5 + 1e-9) << "tick " << i << ": no spike after the gap";
    }
  }
  d.reset();
  v << 1.0, std::nan("");
  d.update(v, 0.004);
  EXPECT_TRUE(d.rate().allFinite()) << "after reset the first sample starts again";
}

}  // namespace
}  // namespace deformservo

namespace deformservo {
namespace {

// The registry is the list of estimators: every entry builds one with the paper's gains and
// with its own gamma, the names are unique, and what it refuses names the accepted values.
TEST(EstimatorRegistry, EveryEntryBuildsAndBadNamesOrGainsAreRefused) {
  const auto& r = estimatorRegistry();
  ASSERT_EQ(r.size(), 4u);
  EXPECT_EQ(estimatorNames(), "perspective, perspective_ls, broyden or affine");
  for (std::size_t i = 0; i < r.size(); ++i) {
    SCOPED_TRACE(r[i].name);
    for (std::size_t j = 0; j < i; ++j) EXPECT_NE(r[i].name, r[j].name);
    auto e = makeEstimator(r[i].name, 3);
    ASSERT_NE(e, nullptr);
    EXPECT_EQ(e->markerCount(), 3);
    EXPECT_TRUE(e->pointJacobian().allFinite());
    ASSERT_FALSE(r[i].gamma_sizes.empty());
    const std::vector<double> ones(r[i].gamma_sizes.front(), 0.5);
    EXPECT_TRUE(r[i].check_gamma(ones).empty());
    EXPECT_NE(makeEstimator(r[i].name, 3, ones), nullptr);
    EXPECT_THROW(makeEstimator(r[i].name, 3, std::vector<double>(7, 0.5)), std::invalid_argument)
        << "a gamma of a size it does not take";
    EXPECT_FALSE(r[i].check_gamma(std::vector<double>(ones.size(), -1.0)).empty());
  }
  EXPECT_FALSE(findEstimator("broyden").check_gamma({2.5}).empty()) << "Gamma_B in (0, 2)";
  try {
    findEstimator("kalman");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("perspective, perspective_ls, broyden or affine"),
              std::string::npos);
  }
  // The gains reach the estimator: affine with Gamma_A = 2e4 differs from the paper's 1e4
  // after the same update.
  auto a = makeEstimator("affine", 1), b = makeEstimator("affine", 1, {2e4});
  const VecX s = VecX::Constant(2, 100.0), sdot = VecX::Constant(2, 5.0);
  const MarkerMask valid(1, 1);
  a->update({0.004, Vec3::Zero(), Vec3(0.01, 0.0, 0.0), s, sdot, &valid});
  b->update({0.004, Vec3::Zero(), Vec3(0.01, 0.0, 0.0), s, sdot, &valid});
  EXPECT_GT((a->pointJacobian() - b->pointJacobian()).norm(), 0.0);
}

}  // namespace
}  // namespace deformservo
