// Control laws (eqs 34-36, 53-58, 69, 73) and eq 2: the energy identities the paper proves
// (eqs 39, 45, 56, 62), pseudo-inverse properties, saturation, and bad input.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include <deformservo/control/adaptive.hpp>
#include <deformservo/control/controllers.hpp>
#include <deformservo/model/analytic_scenes.hpp>
#include <deformservo/model/parameters.hpp>
#include <deformservo/servo/paper_setups.hpp>

#include "support/alloc_counter.hpp"
#include "support/numerical_gradient.hpp"
#include "support/seeded.hpp"

namespace deformservo {
namespace {

DeformationJacobian randomJ(std::mt19937_64& rng, int h) {
  std::normal_distribution<double> n(0.0, 10.0);
  DeformationJacobian J(h, 3);
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < 3; ++c) J(r, c) = n(rng);
  return J;
}

TEST(PseudoInverse, EqualsEq35ForFullRowRank) {
  DS_SEEDED_RNG(rng);
  DampedPseudoInverse pinv;
  for (int h = 1; h <= 3; ++h) {
    for (int i = 0; i < 50; ++i) {
      const DeformationJacobian J = randomJ(rng, h);
      const auto sv = Eigen::JacobiSVD<MatX>(J).singularValues();
      if (sv(h - 1) < 0.05 * sv(0)) continue;  // ill-conditioned draws are damped by design
      Eigen::Matrix<double, 3, Eigen::Dynamic> Jp(3, h);
      const auto rep = pinv.compute(J, Jp);
      const MatX eq35 = J.transpose() * (J * J.transpose()).inverse();
      EXPECT_LT((Jp - eq35).norm() / eq35.norm(), 1e-10) << "h = " << h;
      EXPECT_FALSE(rep.rank_deficient);
      EXPECT_EQ(rep.rank_expected, h);
      EXPECT_NEAR(rep.sigma_max, sv(0), 1e-9 * sv(0));
      EXPECT_NEAR(rep.sigma_min, sv(h - 1), 1e-9 * sv(0));
    }
  }
}

TEST(PseudoInverse, SatisfiesPenroseConditionsForTallJacobians) {
  DS_SEEDED_RNG(rng);
  DampedPseudoInverse pinv;
  const DeformationJacobian J = randomJ(rng, 5);  // h > n: least squares
  Eigen::Matrix<double, 3, Eigen::Dynamic> Jp(3, 5);
  pinv.compute(J, Jp);
  const MatX JJp = J * Jp, JpJ = Jp * J;
  EXPECT_LT((J * Jp * J - J).norm(), 1e-10 * J.norm());
  EXPECT_LT((Jp * J * Jp - Jp).norm(), 1e-10 * Jp.norm());
  EXPECT_LT((JJp - JJp.transpose()).norm(), 1e-10);
  EXPECT_LT((JpJ - JpJ.transpose()).norm(), 1e-10);
}

TEST(PseudoInverse, DampsAndReportsRankLoss) {
  DeformationJacobian J(3, 3);
  J << 1, 2, 3, 2, 4, 6, 0, 1, 1;  // rank 2
  DampedPseudoInverse pinv;
  Eigen::Matrix<double, 3, Eigen::Dynamic> Jp(3, 3);
  const auto rep = pinv.compute(J, Jp);
  EXPECT_TRUE(rep.rank_deficient);
  EXPECT_GT(rep.damping, 0.0);
  EXPECT_NEAR(rep.sigma_min, 0.0, 1e-7);
  EXPECT_TRUE(Jp.allFinite());
  EXPECT_LT(Jp.norm(), 1e3);
  EXPECT_THROW(DampedPseudoInverse(PseudoInverseConfig{0.0, 1e-2}), std::invalid_argument);
  EXPECT_THROW(DampedPseudoInverse(PseudoInverseConfig{1.5, 1e-2}), std::invalid_argument);
}

TEST(PseudoInverse, SingularReportIsTheSvdsAndItsWeakDirection) {
  DS_SEEDED_RNG(rng);
  for (int h = 1; h <= 5; ++h) {
    for (int i = 0; i < 20; ++i) {
      const DeformationJacobian J = randomJ(rng, h);
      const Eigen::JacobiSVD<MatX> svd(J, Eigen::ComputeFullV);
      const int r = std::min(h, 3);
      const auto rep = singularReport(J, 0.02);
      EXPECT_EQ(rep.rank_expected, r);
      EXPECT_NEAR(rep.sigma_max, svd.singularValues()(0), 1e-9 * rep.sigma_max);
      EXPECT_NEAR(rep.sigma_min, svd.singularValues()(r - 1), 1e-9 * rep.sigma_max);
      // The weak direction is V's column of sigma_min (up to sign), so |J d| = sigma_min.
      EXPECT_NEAR(rep.weak_direction.norm(), 1.0, 1e-12);
      EXPECT_NEAR(std::abs(rep.weak_direction.dot(svd.matrixV().col(r - 1))), 1.0, 1e-6)
          << "h = " << h;
      EXPECT_NEAR((J * rep.weak_direction).norm(), rep.sigma_min, 1e-9 * rep.sigma_max);
      EXPECT_EQ(rep.rank_deficient, rep.sigma_min < 0.02 * rep.sigma_max);
    }
  }
  DeformationJacobian J(2, 3);
  J << 1, 0, 0, 0, 0.01, 0;  // sigma 1 and 0.01: below 0.02, above 0.005
  EXPECT_TRUE(singularReport(J, 0.02).rank_deficient);
  EXPECT_FALSE(singularReport(J, 0.005).rank_deficient);
  EXPECT_NEAR(std::abs(singularReport(J, 0.02).weak_direction.y()), 1.0, 1e-12)
      << "not z, J's structural null direction for h = 2";
}

TEST(SaturatedPotential, GradientIsTheDerivativeOfTheValue) {  // eq 69
  SaturatedPotential U{3.0, (VecX(3) << 0.25, 0.15, 20.0).finished()};
  DS_SEEDED_RNG(rng);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int i = 0; i < 100; ++i) {
    VecX dy(3);
    dy << 0.5 * n(rng), 0.3 * n(rng), 40 * n(rng);
    VecX g(3);
    U.gradient(dy, g);
    auto f = [&](const Eigen::VectorXd& q) { return Eigen::VectorXd::Constant(1, U.value(q)); };
    EXPECT_LT(testing::relativeError(g.transpose(), testing::centralDifference(f, dy, 1e-7)), 1e-6);
    EXPECT_LE(g.cwiseAbs().maxCoeff(), 3.0 * 20.0 + 1e-12);
    EXPECT_GT(U.value(dy), 0.0);
  }
  EXPECT_EQ(U.value(VecX::Zero(3)), 0.0);
  EXPECT_THROW(U.validate(2), std::invalid_argument);
}

// Eq 69 by hand: K_y dy^2 / 2 inside alpha, K_y (alpha |dy| - alpha^2 / 2) outside, continuous
// at +-alpha (a step there would hide in any test of its gradient alone).
TEST(SaturatedPotential, ValueIsQuadraticThenLinearAndContinuous) {  // eq 69
  const SaturatedPotential U{2.0, (VecX(1) << 0.1).finished()};
  auto at = [&](double d) { return U.value((VecX(1) << d).finished()); };
  EXPECT_NEAR(at(0.05), 2.0 * 0.5 * 0.05 * 0.05, 1e-15);
  EXPECT_NEAR(at(0.3), 2.0 * (0.1 * 0.3 - 0.005), 1e-15);
  EXPECT_NEAR(at(-0.3), at(0.3), 1e-15);
  for (double a : {0.1, -0.1}) {
    EXPECT_NEAR(at(a * (1 + 1e-9)), at(a * (1 - 1e-9)), 1e-9) << "continuous at " << a;
  }
  VecX g(1);
  U.gradient((VecX(1) << -0.3).finished(), g);
  EXPECT_EQ(g(0), -2.0 * 0.1);
}

// Closed loop of eqs 33-36 with the exact Jacobian (Proposition 4.2), integrated finely.
TEST(DynamicStateController, HamiltonianNeverIncreases) {  // eqs 38-39
  const AnalyticScene scene = makeBeamScene();
  auto cfg = paperFlowConfig(scene.features, LawKind::kDynamic).dynamic;
  DynamicStateController ctrl(2, cfg);
  const double dt = 1e-3;
  Vec3 x = scene.x0;
  VecX y(2), dy(2);
  DeformationJacobian J(2, 3);
  auto sense = [&]() {
    scene.features.evaluate(scene.plant.pixels(x), scene.plant.pointJacobian(x), y, J);
    scene.features.error(y, scene.y_star, dy);
  };
  sense();
  double H = ctrl.hamiltonian(dy);
  const double H0 = H;
  int checked = 0;
  for (int i = 0; i < 40000; ++i) {
    const ControlOutput out = ctrl.step(dy, J, dt);
    x += out.v * dt;
    sense();
    const double H_next = ctrl.hamiltonian(dy);
    ASSERT_LE(H_next, H + 1e-9 * H0) << "tick " << i;
    const VecX& p = ctrl.momentum();
    const double pDp = p.dot(cfg.D * p);
    if (i % 500 == 0 && pDp > 1e-4 * H0) {
      EXPECT_NEAR((H_next - H) / dt, -pDp, 0.05 * pDp) << "tick " << i;  // eq 39 itself
      ++checked;
    }
    H = H_next;
  }
  EXPECT_GT(checked, 10);
  EXPECT_LT(dy.norm(), 1e-3);  // eq 40: the only equilibrium is dy = 0
}

TEST(DynamicStateController, StartsFromZeroAndIsSmoothStaticStartsAtItsLargest) {
  const AnalyticScene scene = makeBeamScene();
  const auto cfg = paperFlowConfig(scene.features, LawKind::kDynamic);
  DynamicStateController dyn(2, cfg.dynamic);
  StaticStateController stat(2, cfg.stat);
  for (bool dynamic : {true, false}) {
    Vec3 x = scene.x0;
    VecX y(2), dy(2);
    DeformationJacobian J(2, 3);
    std::vector<double> speed;
    double max_jump = 0;
    Vec3 prev = Vec3::Zero();
    for (int i = 0; i < 5000; ++i) {
      scene.features.evaluate(scene.plant.pixels(x), scene.plant.pointJacobian(x), y, J);
      scene.features.error(y, scene.y_star, dy);
      const Vec3 v = dynamic ? dyn.step(dy, J, 0.004).v : stat.step(dy, J).v;
      speed.push_back(v.norm());
      if (i > 0) max_jump = std::max(max_jump, (v - prev).norm());
      prev = v;
      x += v * 0.004;
    }
    const double vmax = *std::max_element(speed.begin(), speed.end());
    if (dynamic) {
      EXPECT_LT(speed.front(), 0.05 * vmax) << "eq 34 starts near v = 0 (section 4.4)";
      // p rises with time constant 1/D = 0.1 s, i.e. over ~25 ticks: no step in v.
      EXPECT_LT(max_jump, 0.06 * vmax) << "and is smooth";
    } else {
      EXPECT_GT(speed.front(), 0.95 * vmax) << "eq 73 starts at its largest velocity";
    }
  }
}

// Eq 73: v = -lambda J^+ dy. Where J (h x 3, h <= 3) has full row rank, J J^+ = I, so the
// command moves the features at exactly -lambda dy, and v is the least-norm such velocity.
TEST(StaticStateController, MovesTheFeaturesAtMinusLambdaTheError) {  // eq 73
  DS_SEEDED_RNG(rng);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int h = 1; h <= 3; ++h) {
    StaticStateController ctrl(h, StaticControllerConfig{0.4, {}});
    for (int i = 0; i < 20; ++i) {
      const DeformationJacobian J = randomJ(rng, h);
      VecX dy(h);
      for (int r = 0; r < h; ++r) dy(r) = n(rng);
      const ControlOutput out = ctrl.step(dy, J);
      if (out.pinv.rank_deficient) continue;  // damped: eq 35's other branch
      EXPECT_LT((J * out.v + 0.4 * dy).norm(), 1e-10 * 0.4 * dy.norm()) << "h = " << h;
      // Least norm: v lies in the row space of J.
      const Eigen::CompleteOrthogonalDecomposition<MatX> cod(J);
      EXPECT_LT((out.v - cod.pseudoInverse() * (-0.4 * dy)).norm(), 1e-10 * out.v.norm());
    }
  }
}

TEST(DynamicStateController, RejectsBadGainsAndSizes) {
  DynamicControllerConfig c;
  c.potential.alpha = VecX::Constant(2, 0.1);
  c.D = MatX::Identity(2, 2);
  EXPECT_NO_THROW(DynamicStateController(2, c));
  c.D(0, 0) = -1;
  EXPECT_THROW(DynamicStateController(2, c), std::invalid_argument);
  c.D = MatX::Identity(3, 3);
  EXPECT_THROW(DynamicStateController(2, c), std::invalid_argument);
  c.D = MatX::Identity(2, 2);
  c.potential.Ky = 0;
  EXPECT_THROW(DynamicStateController(2, c), std::invalid_argument);
  c.potential.Ky = 3;
  DynamicStateController ok(2, c);
  EXPECT_THROW(ok.step(VecX::Zero(3), DeformationJacobian::Zero(2, 3), 0.004),
               std::invalid_argument);
  EXPECT_THROW(StaticStateController(2, StaticControllerConfig{-0.4, {}}), std::invalid_argument);
}

TEST(DynamicStateController, NonFiniteInputsGiveZeroCommands) {
  DynamicControllerConfig c;
  c.potential.alpha = VecX::Constant(2, 0.1);
  c.D = MatX::Identity(2, 2);
  DynamicStateController ctrl(2, c);
  DeformationJacobian J = DeformationJacobian::Ones(2, 3);
  VecX dy(2);
  dy << std::nan(""), 0.1;
  EXPECT_TRUE(ctrl.step(dy, J, 0.004).v.isZero());
  EXPECT_TRUE(ctrl.momentum().allFinite());
  dy << 0.1, 0.1;
  J(0, 0) = std::numeric_limits<double>::infinity();
  EXPECT_TRUE(ctrl.step(dy, J, 0.004).v.isZero());
}

// Eq 36 discretised: p+ = (I + dt D)^-1 (p - dt K_y sat(dy)), backward Euler on the damping,
// checked against that formula solved by hand for a diagonal D, and stable for any dt D
// (forward Euler, p+ = p - dt (K_y sat(dy) + D p), oscillates and grows once dt D > 2).
TEST(DynamicStateController, MomentumIsIntegratedByBackwardEulerOnItsDamping) {
  DynamicControllerConfig c;
  c.potential.Ky = 3.0;
  c.potential.alpha = Vec2(0.2, 0.5);
  c.D = Vec2(10.0, 4.0).asDiagonal();
  DynamicStateController ctrl(2, c);
  const DeformationJacobian J = (DeformationJacobian(2, 3) << 1, 0, 0, 0, 1, 0).finished();
  VecX p = VecX::Zero(2);
  const double dt = 0.004;
  for (const Vec2& dy : {Vec2(0.5, -0.1), Vec2(0.1, 0.9), Vec2(-0.3, 0.05), Vec2(0.0, 0.0)}) {
    ctrl.step(dy, J, dt);
    for (int i = 0; i < 2; ++i) {
      const double sat = std::clamp(dy(i), -c.potential.alpha(i), c.potential.alpha(i));
      p(i) = (p(i) - dt * c.potential.Ky * sat) / (1.0 + dt * c.D(i, i));
      EXPECT_NEAR(ctrl.momentum()(i), p(i), 1e-15) << "dy " << dy.transpose() << ", row " << i;
    }
  }
  // dt D = 50: with dy = 0 the momentum decays monotonically, without a sign change.
  ctrl.step(Vec2(0.5, 0.5), J, dt);
  VecX prev = ctrl.momentum();
  ASSERT_GT(prev.norm(), 0.0);
  for (int i = 0; i < 20; ++i) {
    ctrl.step(Vec2::Zero(), J, 5.0);
    const VecX& now = ctrl.momentum();
    for (int j = 0; j < 2; ++j) {
      EXPECT_LE(std::abs(now(j)), std::abs(prev(j)) / (1.0 + 5.0 * c.D(j, j)) * (1 + 1e-12));
      EXPECT_TRUE(now(j) == 0.0 || std::signbit(now(j)) == std::signbit(prev(j)));
    }
    prev = now;
  }
}

TEST(VelocityLimiter, EnforcesEq2AndNeverPassesNaN) {
  const Vec3 c(0.05, 0.02, 0.1);
  VelocityLimiter scale(c), clamp(c, SaturationMode::kClamp);
  DS_SEEDED_RNG(rng);
  std::normal_distribution<double> n(0.0, 0.2);
  int saturated = 0;
  for (int i = 0; i < 1000; ++i) {
    const Vec3 v(n(rng), n(rng), n(rng));
    Vec3 a = v, b = v;
    const auto ra = scale.apply(a);
    const auto rb = clamp.apply(b);
    // The expected command of each mode, written out component by component.
    double ratio = 0.0;
    for (int j = 0; j < 3; ++j) ratio = std::max(ratio, std::abs(v(j)) / c(j));
    const bool over = ratio > 1.0;
    saturated += over ? 1 : 0;
    EXPECT_EQ(ra.saturated, over);
    EXPECT_EQ(rb.saturated, over);
    for (int j = 0; j < 3; ++j) {
      EXPECT_LE(std::abs(a(j)), c(j));
      EXPECT_LE(std::abs(b(j)), c(j));
      // Scale: v / max_i(|v_i| / c_i), so the binding component sits on its limit.
      EXPECT_NEAR(a(j), over ? v(j) / ratio : v(j), 1e-15) << "scale, component " << j;
      // Clamp: each component kept, or its limit with the component's own sign.
      const double clamped = std::abs(v(j)) > c(j) ? (v(j) > 0 ? c(j) : -c(j)) : v(j);
      EXPECT_EQ(b(j), clamped) << "clamp, component " << j;
      EXPECT_TRUE(b(j) == 0.0 || std::signbit(b(j)) == std::signbit(v(j)));
    }
    if (over) {
      EXPECT_NEAR((a.cwiseAbs().array() / c.array()).maxCoeff(), 1.0, 1e-12)
          << "scaling stops at the limit, not inside it";
    }
    EXPECT_NEAR(a.normalized().dot(v.normalized()), 1.0, 1e-12) << "scaling keeps direction";
  }
  EXPECT_GT(saturated, 100) << "the cases exercise saturation";
  EXPECT_LT(saturated, 1000) << "and commands within the limits";
  for (VelocityLimiter* lim : {&scale, &clamp}) {
    Vec3 bad(0.01, std::nan(""), 0.0);
    const auto r = lim->apply(bad);
    EXPECT_TRUE(r.non_finite);
    EXPECT_TRUE(bad.isZero());
    Vec3 inf(0.01, 0.0, -std::numeric_limits<double>::infinity());
    EXPECT_TRUE(lim->apply(inf).non_finite);
    EXPECT_TRUE(inf.isZero());
    Vec3 small(0.01, -0.01, 0.01);
    const Vec3 before = small;
    EXPECT_FALSE(lim->apply(small).saturated);
    EXPECT_EQ(small, before) << "a command within eq 2 passes unchanged";
  }
  // One case by hand: v = (0.1, -0.01, 0.05) against c = (0.05, 0.02, 0.1).
  Vec3 a(0.1, -0.01, 0.05), b = a;
  scale.apply(a);
  clamp.apply(b);
  EXPECT_NEAR(a(0), 0.05, 1e-15);
  EXPECT_NEAR(a(1), -0.005, 1e-15);
  EXPECT_NEAR(a(2), 0.025, 1e-15);
  EXPECT_EQ(b, Vec3(0.05, -0.01, 0.05));
  Vec3 neg(-0.2, 0.0, -0.3);
  clamp.apply(neg);
  EXPECT_EQ(neg, Vec3(-0.05, 0.0, -0.1));
  EXPECT_THROW(VelocityLimiter(Vec3(0.1, 0.0, 0.1)), std::invalid_argument);
}

// ---- Adaptive controller (section 5) on the analytic point plant ----

struct PointTask {
  AnalyticScene scene = makePointScene();
  Vec11 theta_true = Vec11(scene.plant.trueTheta(1.0));
  std::vector<AdaptiveSample> samples() const {
    std::vector<AdaptiveSample> out;
    for (const Vec3& off : paperAdaptiveConfig().sample_offsets) {
      const Vec3 x = scene.x0 + off;
      out.push_back({x, scene.plant.pixels(x)});
    }
    return out;
  }
  Vec2 s(const Vec3& x) const { return scene.plant.pixels(x); }
  Vec2 target() const { return scene.y_star; }
  double z(const Vec3& x) const { return params::depth(theta_true, x, 1.0); }  // scaled depth
};

TEST(AdaptiveController, ProjectionErrorIsLinearInTheParameterError) {  // eq 45
  PointTask task;
  AdaptiveController ctrl(task.samples());
  DS_SEEDED_RNG(rng);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int i = 0; i < 50; ++i) {
    Vec11 th = task.theta_true;
    for (int j = 0; j < 11; ++j) th(j) += 0.2 * std::abs(th(j)) * n(rng) + 0.01 * n(rng);
    ctrl.setTheta(th);
    const Vec3 x = task.scene.x0 + 0.05 * Vec3(n(rng), n(rng), n(rng));
    const Vec2 eps = ctrl.projectionError(x, task.s(x));
    const Vec2 expected = AdaptiveController::regressionW(x, task.s(x)) * (th - task.theta_true);
    EXPECT_LT((eps - expected).norm(), 1e-9 * std::max(1.0, expected.norm()));
  }
}

TEST(AdaptiveController, YParameterisesTheInputMatrixError) {  // eqs 52, 56, 57
  PointTask task;
  AdaptiveController est(task.samples()), truth(task.samples());
  truth.setTheta(task.theta_true);
  DS_SEEDED_RNG(rng);
  std::normal_distribution<double> n(0.0, 1.0);
  const double ks = AdaptiveControllerConfig{}.ks;
  for (int i = 0; i < 50; ++i) {
    Vec11 th = task.theta_true;
    for (int j = 0; j < 11; ++j) th(j) *= 1.0 + 0.3 * n(rng);
    est.setTheta(th);
    const Vec3 x = task.scene.x0 + 0.05 * Vec3(n(rng), n(rng), n(rng));
    const Vec2 s = task.s(x), ss = task.target(), ds = s - ss;
    const Mat23 Ahat = est.inputMatrix(s, ss), A = truth.inputMatrix(s, ss);
    const Vec3 v = -Ahat.transpose() * ks * ds;  // eq 53
    const Vec2 lhs = (Ahat - A) * Ahat.transpose() * ks * ds;
    const Vec2 rhs = AdaptiveController::regressionY(v, s, ss) * (th - task.theta_true);
    EXPECT_LT((lhs - rhs).norm(), 1e-9 * std::max(1.0, lhs.norm()));
  }
}

// Eq 58 at the true parameters: every projection error (the samples' and the current one's,
// eq 43) vanishes, so backward Euler gives (Gamma_2^-1 + dt M) (theta+ - theta) = -dt g with
// g = Y^T k_s ds and M = W-bar^T K_2 W-bar positive semi-definite. Hence the step goes against
// g, (theta+ - theta) . g < 0, and is no longer than the explicit one in the Gamma_2^-1 norm.
TEST(AdaptiveController, AtTheTrueParametersTheUpdateIsTheYTermOfEq58) {  // eqs 57-58
  PointTask task;
  const AdaptiveControllerConfig cfg;
  AdaptiveController ctrl(task.samples(), cfg);
  DS_SEEDED_RNG(rng);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int i = 0; i < 20; ++i) {
    ctrl.setTheta(task.theta_true);
    const Vec3 x = task.scene.x0 + 0.02 * Vec3(n(rng), n(rng), n(rng));
    const Vec2 s = task.s(x), ss = task.target();
    ASSERT_LT(ctrl.projectionError(x, s).norm(), 1e-9 * s.norm());
    const double dt = 1e-3;
    const Vec3 v = ctrl.step(x, s, ss, dt);
    const Vec11 g = AdaptiveController::regressionY(v, s, ss).transpose() * (cfg.ks * (s - ss));
    const Vec11 step = ctrl.theta() - task.theta_true;
    ASSERT_GT(g.norm(), 0.0);
    EXPECT_LT(step.dot(g), 0.0) << "tick " << i << ": the Y term pushes theta along +g";
    const double explicit2 = dt * dt * g.dot(cfg.Gamma2.cwiseProduct(g));
    EXPECT_LE(step.dot(step.cwiseQuotient(cfg.Gamma2)), explicit2 * (1 + 1e-9)) << "tick " << i;
    EXPECT_GT(step.dot(step.cwiseQuotient(cfg.Gamma2)), 1e-3 * explicit2) << "tick " << i;
  }
}

class AdaptiveGains : public ::testing::TestWithParam<bool> {};  // preconditioned?

TEST_P(AdaptiveGains, EnergyNeverIncreasesAndThePointConverges) {  // eqs 61-62
  PointTask task;
  AdaptiveControllerConfig cfg;
  cfg.preconditioned = GetParam();
  AdaptiveController ctrl(task.samples(), cfg);
  Vec3 x = task.scene.x0;
  const double dt = 1e-3;
  Vec2 s = task.s(x);
  double R = ctrl.lyapunov(task.z(x), s - task.target(), task.theta_true);
  const double R0 = R;
  for (int i = 0; i < 60000; ++i) {
    const Vec3 v = ctrl.step(x, s, task.target(), dt);
    x += v * dt;
    s = task.s(x);
    const double R_next = ctrl.lyapunov(task.z(x), s - task.target(), task.theta_true);
    ASSERT_LE(R_next, R + 1e-9 * R0) << "tick " << i;
    R = R_next;
  }
  EXPECT_LT((s - task.target()).norm(), 1.0) << "px";
}

INSTANTIATE_TEST_SUITE_P(DiagonalAndPreconditioned, AdaptiveGains, ::testing::Bool());

// Prop 5.2 with the paper's samples (Fig 16's spread around x0 = 0.5 m), k_s and K_2, from
// section 5.4's small theta-hat(0): the diagonal Gamma_2 of section 6.4 leaves theta-hat far from
// theta long after the point has converged; the preconditioned Gamma_2 = rate M_P^-1 (any
// constant positive-definite Gamma_2 keeps eq 62) identifies it, at about exp(-rate t).
TEST(AdaptiveController, PreconditionedGainIdentifiesThetaFromThePapersSamples) {
  PointTask task;
  auto run = [&](bool preconditioned, double seconds) {
    AdaptiveControllerConfig cfg = paperAdaptiveConfig().controller;
    cfg.preconditioned = preconditioned;
    cfg.rate = 2.0;
    AdaptiveController ctrl(task.samples(), cfg);
    Vec3 x = task.scene.x0;
    const double dt = 0.004;
    for (int i = 0; i < static_cast<int>(seconds / dt); ++i) {
      x += ctrl.step(x, task.s(x), task.target(), dt) * dt;
    }
    EXPECT_LT((task.s(x) - task.target()).norm(), 1.0) << "px, preconditioned " << preconditioned;
    return std::pair((ctrl.theta() - task.theta_true).norm() / task.theta_true.norm(),
                     ctrl.sampleResidual(ctrl.theta()));
  };
  const auto [diag_err, diag_res] = run(false, 10.0);
  EXPECT_GT(diag_err, 0.5) << "the paper's Gamma_2: theta-hat still far off after 10 s";
  EXPECT_GT(diag_res, 1.0) << "px";
  const auto [pre5, res5] = run(true, 5.0);
  const auto [pre10, res10] = run(true, 10.0);
  EXPECT_LT(pre10, 1e-5) << "theta-hat -> theta (Prop 5.2)";
  EXPECT_LT(res10, 1e-4) << "px: every sample fitted";
  // Past the servo transient the error decays at the rate: 5 s more, ~exp(-10) smaller.
  EXPECT_LT(pre10, pre5 * std::exp(-2.0 * 5.0) * 10.0) << pre5 << " -> " << pre10;
  EXPECT_GT(pre10, pre5 * std::exp(-2.0 * 5.0) * 0.01) << pre5 << " -> " << pre10;
}

// Fig 18: "the profiles of the deformation errors present an exponential decay". With the model
// from the samples' fit and k_s small enough that the rate stays within eq 2 (here no limiter),
// log ||ds|| falls at one rate over two decades; from section 5.4's small theta-hat(0) the rate
// changes as the model adapts.
TEST(AdaptiveController, FromTheSamplesFitTheErrorDecaysExponentially) {
  PointTask task;
  auto rates = [&](bool fit) {
    AdaptiveControllerConfig cfg = paperAdaptiveConfig().controller;
    cfg.theta0_fit = fit;
    cfg.ks = 1e-6;
    AdaptiveController ctrl(task.samples(), cfg);
    Vec3 x = task.scene.x0;
    const double dt = 0.004, e0 = (task.s(x) - task.target()).norm();
    std::vector<double> out;  // decay rate (1/s) over each decade-tenth of the error
    double t = 0.0, t_last = 0.0, e_last = e0;
    while ((task.s(x) - task.target()).norm() > 0.01 * e0 && t < 200.0) {
      x += ctrl.step(x, task.s(x), task.target(), dt) * dt;
      t += dt;
      const double e = (task.s(x) - task.target()).norm();
      if (e < 0.8 * e_last) {
        out.push_back(std::log(e_last / e) / (t - t_last));
        t_last = t;
        e_last = e;
      }
    }
    EXPECT_LT((task.s(x) - task.target()).norm(), 0.01 * e0) << "fit " << fit;
    return out;
  };
  const std::vector<double> fit = rates(true), small = rates(false);
  ASSERT_GE(fit.size(), 15u);
  const auto [lo, hi] = std::minmax_element(fit.begin(), fit.end());
  EXPECT_LT(*hi / *lo, 1.3) << "one rate: " << *lo << " to " << *hi << " 1/s";
  ASSERT_GE(small.size(), 15u);
  const auto [slo, shi] = std::minmax_element(small.begin(), small.end());
  std::printf("[  STATS   ] decay rate: fit %.3g-%.3g 1/s, small theta-hat(0) %.3g-%.3g 1/s\n", *lo,
              *hi, *slo, *shi);
  EXPECT_GT(*shi / *slo, 2.0) << "the adapting model: " << *slo << " to " << *shi << " 1/s";
}

// Remark 8: the weighted least-squares fit of the samples is the true theta on an analytic
// plant, and `theta0_fit` starts Algorithm 2 from it.
TEST(AdaptiveController, TheSamplesFitIsTheTrueThetaAndCanStartTheLaw) {
  PointTask task;
  AdaptiveControllerConfig cfg = paperAdaptiveConfig().controller;
  const AdaptiveController small(task.samples(), cfg);
  EXPECT_LT((small.fittedTheta() - task.theta_true).norm(), 1e-7 * task.theta_true.norm());
  EXPECT_LT(small.sampleResidual(small.fittedTheta()), 1e-6) << "px";
  EXPECT_GT(small.sampleResidual(small.theta()), 10.0) << "px: section 5.4's small theta-hat(0)";
  cfg.theta0_fit = true;
  AdaptiveController fit(task.samples(), cfg);
  EXPECT_EQ(fit.theta(), small.fittedTheta());
  fit.setTheta(Vec11::Zero());
  fit.reset();
  EXPECT_EQ(fit.theta(), small.fittedTheta()) << "reset() starts from the fit again";
  cfg.rate = 0.0;
  EXPECT_THROW(AdaptiveController(task.samples(), cfg), std::invalid_argument);
}

// Proposition 5.2: Delta theta -> 0 at the rate of the smallest eigenvalue of
// Gamma_2 W-bar^T K_2 W-bar. With the paper's set-up (x ~ 0.5 m, pixels ~ 300, samples a few
// cm apart) that eigenvalue is ~1e-7 1/s: theta is identifiable in principle only. Here the
// samples are spread around x = 0, pixels are centred and Gamma_2 is normalised by W-bar's
// column norms, so the identification itself can be observed.
TEST(AdaptiveController, IdentifiesThetaFromWellSpreadSamples) {
  AffineDeformation m;
  Mat3 C;
  C << 0.8, 0.05, -0.03, 0.04, 0.85, 0.02, -0.05, 0.03, 0.75;
  m.C = {C};
  m.o = {Vec3(0, 0, 0.02)};
  const AnalyticPlant plant(m, PerspectiveCamera::lookAt(600, 600, 0, 0, Vec3(0.45, -0.15, 0.15),
                                                         Vec3::Zero(), Vec3(0.05, 0, 1)));
  std::vector<AdaptiveSample> samples;
  Mat11 WtW = Mat11::Zero();
  for (const Vec3& x : {Vec3(0.06, 0.03, -0.04), Vec3(0.01, -0.08, -0.01), Vec3(-0.05, -0.07, 0.04),
                        Vec3(-0.03, 0.01, 0.0), Vec3(0.02, 0.08, 0.01), Vec3(-0.03, 0.02, 0.01),
                        Vec3(0.0, 0.0, 0.06), Vec3(0.05, -0.02, 0.05)}) {
    samples.push_back({x, plant.pixels(x)});
    const Mat2x11 W = AdaptiveController::regressionW(x, plant.pixels(x));
    WtW += W.transpose() * W;
  }
  AdaptiveControllerConfig cfg;
  cfg.ks = 1e-6;
  cfg.Gamma2 = 0.1 * WtW.diagonal().cwiseInverse();
  AdaptiveController ctrl(samples, cfg);
  const Vec11 theta_true = plant.trueTheta(1.0);
  const Vec2 target = plant.pixels(Vec3(0.03, -0.02, 0.02));
  Vec3 x = Vec3::Zero();
  const double e0 = (ctrl.theta() - theta_true).norm();
  for (int i = 0; i < 15000; ++i) x += ctrl.step(x, plant.pixels(x), target, 0.004) * 0.004;
  EXPECT_LT((ctrl.theta() - theta_true).norm(), 1e-3 * e0) << "theta-hat -> theta";
  EXPECT_LT((plant.pixels(x) - target).norm(), 1e-3) << "Delta s -> 0 (px)";
}

TEST(AdaptiveController, RejectsTooFewOrCollinearSamples) {
  PointTask task;
  auto samples = task.samples();
  samples.pop_back();
  try {
    AdaptiveController c(samples);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("P >= 6"), std::string::npos) << e.what();
  }
  std::vector<AdaptiveSample> line;
  for (int j = 0; j < 8; ++j) {
    const Vec3 x = task.scene.x0 + 0.01 * j * Vec3(1, 2, -1);
    line.push_back({x, task.s(x)});
  }
  try {
    AdaptiveController c(line);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("collinear"), std::string::npos) << e.what();
  }
  AdaptiveControllerConfig bad;
  bad.ks = -1;
  EXPECT_THROW(AdaptiveController(task.samples(), bad), std::invalid_argument);
  bad = {};
  bad.K2 = VecX::Ones(5);
  EXPECT_THROW(AdaptiveController(task.samples(), bad), std::invalid_argument);
}

TEST(ControlSteps, DoNotAllocate) {
  if (!testing::allocationCountingAvailable()) GTEST_SKIP() << "allocation counting off";
  PointTask task;
  AdaptiveController adaptive(task.samples());
  DynamicControllerConfig c;
  c.potential.alpha = VecX::Constant(3, 0.15);
  c.D = 10 * MatX::Identity(3, 3);
  DynamicStateController dyn(3, c);
  StaticStateController stat(3, StaticControllerConfig{});
  VelocityLimiter lim(Vec3::Constant(0.05));
  DeformationJacobian J = DeformationJacobian::Random(3, 3);
  const VecX dy = VecX::Constant(3, 0.3);
  const Vec3 x = task.scene.x0;
  const Vec2 s = task.s(x), ss = task.target();
  dyn.step(dy, J, 0.004);  // first call factorises I + dt D
  testing::AllocationCounter counter;
  for (int i = 0; i < 10; ++i) {
    Vec3 v = dyn.step(dy, J, 0.004).v + stat.step(dy, J).v + adaptive.step(x, s, ss, 0.004);
    lim.apply(v);
  }
  EXPECT_EQ(counter.count(), 0);
  // A waypoint's new samples (AdaptiveServoConfig::waypoints), same P: no allocation either.
  const std::vector<AdaptiveSample> moved = task.samples();
  testing::AllocationCounter resample;
  EXPECT_TRUE(adaptive.setSamples(moved));
  EXPECT_EQ(resample.count(), 0);
}

// setSamples re-fits the model to a waypoint's samples, and refuses degenerate ones whole.
TEST(AdaptiveController, NewSamplesRefitTheModelAndDegenerateOnesAreRefused) {
  PointTask task;
  AdaptiveControllerConfig cfg = paperAdaptiveConfig().controller;
  cfg.theta0_fit = true;
  cfg.preconditioned = true;
  AdaptiveController ctrl(task.samples(), cfg);
  std::vector<AdaptiveSample> there;
  for (const Vec3& off : paperAdaptiveConfig().sample_offsets) {
    const Vec3 x = task.scene.x0 + Vec3(0.05, -0.04, 0.03) + off;
    there.push_back({x, task.s(x)});
  }
  ctrl.setTheta(Vec11::Zero());
  ASSERT_TRUE(ctrl.setSamples(there));
  EXPECT_EQ(ctrl.samples()[0].x, there[0].x);
  EXPECT_LT((ctrl.theta() - task.theta_true).norm(), 1e-7 * task.theta_true.norm())
      << "theta0_fit: theta-hat restarts from the new samples' fit (the true theta here)";
  const Mat11 gamma_there = ctrl.gammaInverse();
  std::vector<AdaptiveSample> line;
  for (int j = 0; j < 6; ++j) {
    const Vec3 x = task.scene.x0 + 0.01 * j * Vec3(1, 2, -1);
    line.push_back({x, task.s(x)});
  }
  const Vec11 before = ctrl.theta();
  EXPECT_FALSE(ctrl.setSamples(line));
  EXPECT_EQ(ctrl.samples()[0].x, there[0].x) << "the model keeps the samples it had";
  EXPECT_EQ(ctrl.theta(), before);
  EXPECT_EQ(ctrl.gammaInverse(), gamma_there);
}

}  // namespace
}  // namespace deformservo
