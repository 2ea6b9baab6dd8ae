// Algorithms 1 and 2 closed on the analytic plant, for every controller x estimator pair the
// paper uses, from the paper's initial errors.

#include <cmath>
#include <limits>
#include <utility>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include <deformservo/estimation/registry.hpp>
#include <deformservo/model/analytic_scenes.hpp>
#include <deformservo/servo/analytic_servo_plant.hpp>
#include <deformservo/servo/paper_setups.hpp>

#include "support/oracle.hpp"

namespace deformservo {
namespace {

struct Trace {
  std::vector<Vec3> v;
  std::vector<Vec3> x;
  double max_component_ratio = 0;  // max |v_i| / c_i over the run
  bool finite = true;
};

TickObserver record(Trace& tr, const Vec3& limits) {
  return [&tr, limits](const TickRecord& r) {
    tr.finite = tr.finite && r.v.allFinite();
    tr.max_component_ratio =
        std::max(tr.max_component_ratio, (r.v.cwiseAbs().array() / limits.array()).maxCoeff());
    if (r.phase == ServoPhase::kServo) {
      tr.v.push_back(r.v);
      tr.x.push_back(r.x);
    }
  };
}

struct FlowCase {
  const char* scene;
  const char* estimator;
  LawKind law;
};

std::string caseName(const ::testing::TestParamInfo<FlowCase>& info) {
  return std::string(info.param.scene) + "_" + info.param.estimator + "_" +
         (info.param.law == LawKind::kDynamic ? "dynamic" : "static");
}

class FlowClosedLoop : public ::testing::TestWithParam<FlowCase> {};

TEST_P(FlowClosedLoop, ConvergesFromThePapersInitialError) {
  const FlowCase c = GetParam();
  const AnalyticScene scene = makeAnalyticScene(c.scene);
  AnalyticServoPlant plant(scene.plant, scene.x0);
  auto estimator = makeEstimator(c.estimator, scene.plant.markerCount());
  FlowServoConfig cfg = paperFlowConfig(scene.features, c.law);
  FlowServoLoop loop(scene.features, scene.y_star, *estimator, cfg);
  Trace tr;
  const ServoResult res = loop.run(plant, record(tr, cfg.velocity_limits));
  EXPECT_TRUE(res.converged) << "final |dy| = " << res.final_error_norm;
  EXPECT_LT(res.final_error_norm, cfg.small_val);
  EXPECT_TRUE(tr.finite);
  EXPECT_LE(tr.max_component_ratio, 1.0 + 1e-12) << "eq 2";
  ASSERT_GT(tr.v.size(), 100u);
  double vmax = 0, jump = 0;
  for (std::size_t i = 0; i < tr.v.size(); ++i) {
    vmax = std::max(vmax, tr.v[i].norm());
    if (i > 0) jump = std::max(jump, (tr.v[i] - tr.v[i - 1]).norm());
  }
  if (c.law == LawKind::kDynamic) {
    // p rises with time constant 1/D (~25 ticks): the first command and every step are small.
    EXPECT_LT(tr.v.front().norm(), 0.1 * vmax) << "starts at v = 0 (section 4.4)";
    EXPECT_LT(jump, 0.1 * vmax) << "smooth";
  } else {
    EXPECT_GT(tr.v.front().norm(), 0.9 * vmax) << "static law starts at its largest velocity";
  }
}

INSTANTIATE_TEST_SUITE_P(
    Paper, FlowClosedLoop,
    ::testing::Values(FlowCase{"beam", "perspective", LawKind::kDynamic},   // Figs 8a, 9
                      FlowCase{"foam", "perspective", LawKind::kDynamic},   // Figs 8b, 10
                      FlowCase{"point", "perspective", LawKind::kDynamic},  // Fig 20 D
                      FlowCase{"point", "perspective", LawKind::kStatic},   // Fig 20 S
                      FlowCase{"point", "broyden", LawKind::kDynamic},      // section 6.6
                      FlowCase{"point", "affine", LawKind::kDynamic},       // section 6.6
                      FlowCase{"beam", "perspective", LawKind::kStatic},
                      FlowCase{"foam", "affine", LawKind::kDynamic}),
    caseName);

TEST(AdaptiveClosedLoop, ConvergesOnThePointTask) {  // Figs 17-19, Fig 20 A
  const AnalyticScene scene = makePointScene();
  AnalyticServoPlant plant(scene.plant, scene.x0);
  AdaptiveServoConfig cfg = paperAdaptiveConfig();
  AdaptiveServoLoop loop(0, scene.y_star, cfg);
  Trace tr;
  const ServoResult res = loop.run(plant, record(tr, cfg.velocity_limits));
  EXPECT_TRUE(res.converged) << "final |ds| = " << res.final_error_norm << " px";
  EXPECT_NEAR(res.initial_error.norm(), 99.0, 1.0);
  EXPECT_EQ(loop.samples().size(), 6u);
  EXPECT_LE(tr.max_component_ratio, 1.0 + 1e-12);
  double vmax = 0;
  for (const Vec3& v : tr.v) vmax = std::max(vmax, v.norm());
  EXPECT_LT(tr.v.front().norm(), 0.1 * vmax) << "a small theta-hat(0) starts near v = 0 (Fig 22)";
}

// The paper's partitioned trajectory: with 3 waypoints the law servoes to s(0) + (s* - s(0)) / 3,
// takes the P samples again there, then to 2/3, samples, then to s*. The last samples are those
// around the second waypoint (Fig 16's offsets have zero mean), and the model is their fit.
TEST(AdaptiveClosedLoop, APartitionedTrajectoryResamplesAtEachWaypoint) {
  const AnalyticScene scene = makePointScene();
  AnalyticServoPlant plant(scene.plant, scene.x0);
  AdaptiveServoConfig cfg = paperAdaptiveConfig();
  cfg.waypoints = 3;
  cfg.controller.theta0_fit = true;
  AdaptiveServoLoop loop(0, scene.y_star, cfg);
  bool servo = false, init_after_servo = false;
  double worst_servo_error = 0.0;
  const ServoResult res = loop.run(plant, [&](const TickRecord& r) {
    if (r.phase == ServoPhase::kInitialisation && servo) init_after_servo = true;
    if (r.phase == ServoPhase::kServo) {
      servo = true;
      worst_servo_error = std::max(worst_servo_error, r.dy.norm());
    }
  });
  EXPECT_TRUE(res.converged) << res.final_error_norm;
  EXPECT_FALSE(init_after_servo) << "the waypoints' sampling is in the servo phase";
  AdaptiveServoConfig straight = cfg;
  straight.waypoints = 1;
  AnalyticServoPlant plant1(scene.plant, scene.x0);
  AdaptiveServoLoop one(0, scene.y_star, straight);
  const ServoResult res1 = one.run(plant1);
  EXPECT_EQ(res.init_ticks, res1.init_ticks) << "the same step 1";
  EXPECT_GT(res.ticks, res1.ticks + 2 * 6 * 50) << "two re-samplings of 6 samples in the servo";
  Vec3 mean = Vec3::Zero();
  for (const AdaptiveSample& q : loop.samples()) mean += q.x / 6.0;
  const Vec2 s0 = scene.plant.pixels(scene.x0);
  const Vec2 second = s0 + (2.0 / 3.0) * (scene.y_star - s0);
  EXPECT_LT((scene.plant.pixels(mean) - second).norm(), cfg.small_val + 0.1)
      << "the last samples are around the second waypoint";
  EXPECT_GT((mean - scene.x0).norm(), 0.01) << "m";
  const AdaptiveController& model = *loop.controller();
  EXPECT_LT(model.sampleResidual(model.theta()), 0.1) << "px: the model fits its samples";
  EXPECT_LT(worst_servo_error, res.initial_error.norm() + 30.0)
      << "px: the samples around a waypoint stay near the path";
}

TEST(FlowServoLoop, InitialisationReturnsToTheStart) {
  const AnalyticScene scene = makeBeamScene();
  AnalyticServoPlant plant(scene.plant, scene.x0);
  auto estimator = makeEstimator("perspective", 3);
  FlowServoConfig cfg = paperFlowConfig(scene.features, LawKind::kDynamic);
  cfg.duration = 0.004;
  FlowServoLoop loop(scene.features, scene.y_star, *estimator, cfg);
  Vec3 first_servo_x = Vec3::Constant(std::nan(""));
  double max_excursion = 0;
  loop.run(plant, [&](const TickRecord& r) {
    if (r.phase == ServoPhase::kInitialisation) {
      max_excursion = std::max(max_excursion, (r.x - scene.x0).norm());
    } else if (!first_servo_x.allFinite()) {
      first_servo_x = r.x;
    }
  });
  EXPECT_LT((first_servo_x - scene.x0).norm(), 1e-12);
  EXPECT_GT(max_excursion, 1e-3) << "the slow motion must actually deform the object";
}

// A plant whose pixels go bad for a while: the command must stay finite and limited.
class FlakyPlant final : public ServoPlant {
 public:
  FlakyPlant(const AnalyticScene& s) : inner_(s.plant, s.x0) {}
  int markerCount() const override { return inner_.markerCount(); }
  void measure(Vec3& x, VecX& s, MarkerMask& valid) override {
    inner_.measure(x, s, valid);
    if (++tick_ > 900 && tick_ < 950) {  // marker 0 lost, as a tracker reports it
      s.segment<2>(0).setConstant(std::numeric_limits<double>::quiet_NaN());
      valid[0] = 0;
    }
  }
  void command(const Vec3& v, double dt) override {
    finite_ = finite_ && v.allFinite();
    inner_.command(v, dt);
  }
  bool finite_ = true;

 private:
  AnalyticServoPlant inner_;
  int tick_ = 0;
};

TEST(FlowServoLoop, NaNNeverReachesTheRobotAndALostMarkerIsRidden) {
  const AnalyticScene scene = makeBeamScene();
  FlakyPlant plant(scene);
  auto estimator = makeEstimator("perspective", 3);
  FlowServoConfig cfg = paperFlowConfig(scene.features, LawKind::kDynamic);
  FlowServoLoop loop(scene.features, scene.y_star, *estimator, cfg);
  const ServoResult res = loop.run(plant);
  EXPECT_TRUE(plant.finite_);
  EXPECT_FALSE(res.non_finite_command) << "the last seen pixel is held while the marker is lost";
  EXPECT_TRUE(res.converged) << res.final_error_norm;
}

TEST(FlowServoLoop, ConvergesWithPixelNoise) {
  const AnalyticScene scene = makeFoamScene();
  AnalyticServoPlant plant(scene.plant, scene.x0, 0.3, 7);  // 0.3 px, the tracker's budget
  auto estimator = makeEstimator("perspective", 6);
  FlowServoConfig cfg = paperFlowConfig(scene.features, LawKind::kDynamic);
  cfg.small_val = 0.02;
  cfg.flow_gamma = 5.0;  // differentiated pixel noise needs a lower cut-off (eq 70)
  FlowServoLoop loop(scene.features, scene.y_star, *estimator, cfg);
  const ServoResult res = loop.run(plant);
  EXPECT_TRUE(res.converged) << res.final_error_norm;
}

// The same noisy task with the paper's eq 70 factor (30 1/s) kept: the Kalman velocity observer
// gives the estimator a flow it can use; its J-hat is compared with the plant's at the end.
TEST(FlowServoLoop, ConvergesWithPixelNoiseThroughTheKalmanObserver) {
  const AnalyticScene scene = makeFoamScene();
  double jhat_error[2] = {0, 0};
  for (const bool kalman : {true, false}) {
    AnalyticServoPlant plant(scene.plant, scene.x0, 0.3, 7);
    auto estimator = makeEstimator("perspective", 6);
    FlowServoConfig cfg = paperFlowConfig(scene.features, LawKind::kDynamic);
    cfg.small_val = 0.02;
    if (kalman) {
      cfg.sdot_observer.kind = RateObserverKind::kKalman;
      cfg.sdot_observer.noise_sd = 0.3;
    }
    FlowServoLoop loop(scene.features, scene.y_star, *estimator, cfg);
    double jerr = 0;
    long n = 0;
    const ServoResult res = loop.run(plant, [&](const TickRecord& t) {
      if (t.phase != ServoPhase::kServo) return;
      const DeformationJacobian J = scene.features.dyds(t.s) * scene.plant.pointJacobian(t.x);
      jerr += (t.J - J).norm() / J.norm();
      ++n;
    });
    std::printf("[  STATS   ] %s: %s after %ld ticks, |dy| %.4f, mean J-hat error %.3f\n",
                kalman ? "kalman" : "difference (gamma 30)",
                res.converged ? "converged" : "NOT converged", res.ticks, res.final_error_norm,
                n ? jerr / static_cast<double>(n) : 0.0);
    jhat_error[kalman ? 0 : 1] = n ? jerr / static_cast<double>(n) : 0.0;
    if (kalman) {
      EXPECT_TRUE(res.converged) << res.final_error_norm;
    }
  }
  EXPECT_LT(jhat_error[0], 0.1 * jhat_error[1]) << "the observer's flow gives a usable J-hat";
}

TEST(FlowServoLoop, OracleJacobianConvergesOnEveryScene) {
  for (const char* name : {"beam", "foam", "point"}) {
    const AnalyticScene scene = makeAnalyticScene(name);
    AnalyticServoPlant plant(scene.plant, scene.x0);
    testing::OracleEstimator oracle(scene.plant);
    FlowServoConfig cfg = paperFlowConfig(scene.features, LawKind::kDynamic);
    cfg.init_period = 0;
    FlowServoLoop loop(scene.features, scene.y_star, oracle, cfg);
    EXPECT_TRUE(loop.run(plant).converged) << name;
  }
}

TEST(FlowServoLoop, RejectsMismatchedSizes) {
  const AnalyticScene scene = makeBeamScene();
  auto estimator = makeEstimator("perspective", 3);
  auto wrong = makeEstimator("perspective", 4);
  const FlowServoConfig cfg = paperFlowConfig(scene.features, LawKind::kDynamic);
  EXPECT_THROW(FlowServoLoop(scene.features, VecX::Zero(3), *estimator, cfg),
               std::invalid_argument);
  EXPECT_THROW(FlowServoLoop(scene.features, scene.y_star, *wrong, cfg), std::invalid_argument);
  EXPECT_THROW(makeEstimator("kalman", 3), std::invalid_argument);
  AdaptiveServoConfig a = paperAdaptiveConfig();
  a.sample_offsets.resize(5);
  EXPECT_THROW(AdaptiveServoLoop(0, Vec2::Zero(), a), std::invalid_argument);
}

// Section 6.6: with no feedback the end-effector follows the path exactly (x is measured before
// each command, so x(t_i) = x0 + a sin(w t_i)), and on the exact analytic plant every estimator
// reconstructs the measured flow: m = J-hat xdot tracks ydot far below the flow's own size.
TEST(FeedForwardLoop, FollowsThePathAndTheEstimatorsReconstructTheFlow) {
  const AnalyticScene scene = makePointScene();
  for (const char* name : {"perspective", "broyden", "affine"}) {
    SCOPED_TRACE(name);
    AnalyticServoPlant plant(scene.plant, scene.x0);
    auto estimator = makeEstimator(name, scene.plant.markerCount());
    FeedForwardConfig cfg;
    cfg.duration = 20.0;
    FeedForwardLoop loop(scene.features, scene.y_star, *estimator, cfg);
    const Vec3 w = 2.0 * std::acos(-1.0) * cfg.period.cwiseInverse();
    double path_error = 0, flow_sq = 0, err_sq = 0;
    long n = 0, servo = 0;
    Vec3 x_servo0 = Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
    const ServoResult res = loop.run(plant, [&](const TickRecord& r) {
      if (r.phase != ServoPhase::kServo) return;
      if (servo++ == 0) x_servo0 = r.x;
      const Vec3 expected = x_servo0 + cfg.amplitude.cwiseProduct((w * r.t).array().sin().matrix());
      path_error = std::max(path_error, (r.x - expected).norm());
      if (r.t > 5.0) {  // after the estimator's transient
        flow_sq += r.ydot.squaredNorm();
        err_sq += (r.m - r.ydot).squaredNorm();
        ++n;
      }
    });
    EXPECT_FALSE(res.converged);
    EXPECT_EQ(res.ticks, 5000);
    EXPECT_GT(res.init_ticks, 0);
    EXPECT_LT((x_servo0 - scene.x0).norm(), 1e-12) << "the exploration returns to x(0)";
    EXPECT_LT(path_error, 1e-12);
    ASSERT_GT(n, 1000);
    const double rel = std::sqrt(err_sq / flow_sq);
    std::printf("[ FLOW     ] %s: RMS(m - ydot) / RMS(ydot) = %.4f\n", name, rel);
    EXPECT_LT(rel, 0.1);
  }
}

// The stepper driven by hand: step 1's velocities are ExplorationMotion's, the first servo
// tick is index 0, its result is FlowServoLoop's, and a driver that goes on after the final
// tick keeps the result of the first convergence.
TEST(FlowServoStepper, DrivenByHandIsFlowServoLoopAndKeepsItsFirstConvergence) {
  const AnalyticScene scene = makeFoamScene();
  FlowServoConfig cfg = paperFlowConfig(scene.features, LawKind::kDynamic);
  cfg.init_period = 0.2;
  auto loop_estimator = makeEstimator("affine", scene.plant.markerCount());
  AnalyticServoPlant loop_plant(scene.plant, scene.x0);
  const ServoResult want =
      FlowServoLoop(scene.features, scene.y_star, *loop_estimator, cfg).run(loop_plant);
  ASSERT_TRUE(want.converged);

  auto estimator = makeEstimator("affine", scene.plant.markerCount());
  AnalyticServoPlant plant(scene.plant, scene.x0);
  FlowServoStepper stepper(scene.features, scene.y_star, cfg);
  const ExplorationMotion explore(cfg.v_slow, cfg.init_period, cfg.dt);
  ASSERT_EQ(stepper.explorationTicks(), explore.ticks());
  const int k = scene.plant.markerCount();
  Vec3 x, v_prev = Vec3::Zero();
  VecX s(2 * k);
  MarkerMask valid;
  long final_tick = -1, finals_after = 0;
  for (long tick = 0; tick < explore.ticks() + want.ticks + 400; ++tick) {
    plant.measure(x, s, valid);
    stepper.measure(s, v_prev);
    estimator->update({cfg.dt, x, stepper.rates().xdot(), s, stepper.rates().sdot(), &valid});
    const FlowStep& st = stepper.step(tick, s, estimator->pointJacobian());
    ASSERT_TRUE(stepper.velocity().allFinite()) << "tick " << tick;
    EXPECT_LE((stepper.velocity().cwiseAbs().array() / cfg.velocity_limits.array()).maxCoeff(),
              1.0 + 1e-12)
        << "eq 2 at tick " << tick;
    if (tick < explore.ticks()) {
      ASSERT_EQ(st.phase, ServoPhase::kInitialisation);
      Vec3 e = explore.velocity(tick);
      VelocityLimiter(cfg.velocity_limits, cfg.saturation).apply(e);
      EXPECT_EQ(stepper.velocity(), e) << "tick " << tick;
    } else {
      ASSERT_EQ(st.phase, ServoPhase::kServo);
      EXPECT_EQ(st.index, tick - explore.ticks());
      EXPECT_DOUBLE_EQ(st.t, static_cast<double>(st.index) * cfg.dt);
      EXPECT_EQ(st.converged, stepper.error().norm() < cfg.small_val);
    }
    if (st.final && final_tick < 0) {
      final_tick = tick;
      EXPECT_TRUE(st.converged);
      EXPECT_EQ(stepper.result().ticks, want.ticks);
      EXPECT_EQ(stepper.result().init_ticks, want.init_ticks);
      EXPECT_EQ(stepper.result().final_error_norm, want.final_error_norm);
      EXPECT_EQ(stepper.result().settle_time, want.settle_time);
      EXPECT_EQ(stepper.result().max_speed, want.max_speed);
    } else if (final_tick >= 0) {
      // Going on: the result stays the first convergence's.
      EXPECT_TRUE(stepper.result().converged);
      EXPECT_EQ(stepper.result().ticks, want.ticks);
      EXPECT_EQ(stepper.result().settle_time, want.settle_time);
      finals_after += st.final ? 1 : 0;
      if (tick - final_tick > 200) break;
    }
    plant.command(stepper.velocity(), cfg.dt);
    v_prev = stepper.velocity();
  }
  ASSERT_GE(final_tick, 0) << "never converged";
  EXPECT_GT(finals_after, 0) << "at the target, later ticks are final too";
}

// Two steppers on the same measurements and the same rank-deficient J-hat (the foam scene's true
// point Jacobian with one end-effector direction crushed), one with re-excitation: their
// commands differ by exactly the burst, speed sin(2 pi (i + 1/2) / n) d along J-hat's weak
// direction d, which starts after `after` s of damped ticks and repeats after as long again.
/// The paper's dynamic law on `scene` without step 1 or eq 2 (off), and the same with weak-shaped
/// re-excitation after 0.1 s (25 ticks) of 50-tick bursts at 0.004 m/s (on).
std::pair<FlowServoConfig, FlowServoConfig> reexcitationPair(const AnalyticScene& scene) {
  FlowServoConfig off = paperFlowConfig(scene.features, LawKind::kDynamic);
  off.init_period = 0.0;
  off.velocity_limits = Vec3::Constant(100.0);  // eq 2 stays out of the comparison
  FlowServoConfig on = off;
  on.reexcite.after = 0.1;    // 25 ticks
  on.reexcite.speed = 0.004;  // m/s
  on.reexcite.period = 0.2;   // 50 ticks
  on.reexcite.shape = ReexcitationConfig::Shape::kWeakDirection;
  return {off, on};
}

TEST(FlowServoStepper, ReexcitesAlongTheWeakDirectionAfterDampedTicks) {
  const AnalyticScene scene = makeFoamScene();
  const auto [off, on] = reexcitationPair(scene);
  const Vec3 crushed = Vec3(1, -2, 0.5).normalized();
  const Mat3 P = Mat3::Identity() - 0.999 * crushed * crushed.transpose();
  const PointJacobian Js = scene.plant.pointJacobian(scene.x0) * P;
  const VecX s = scene.plant.pixels(scene.x0);
  FlowServoStepper a(scene.features, scene.y_star, off), b(scene.features, scene.y_star, on);
  const long after = 25, n = 50;
  long bursts_seen = 0;
  for (long tick = 0; tick < 2 * (after + n) + 10; ++tick) {
    a.measure(s, Vec3::Zero());
    b.measure(s, Vec3::Zero());
    const FlowStep& sa = a.step(tick, s, Js);
    const FlowStep& sb = b.step(tick, s, Js);
    ASSERT_TRUE(sa.rank_deficient && sb.rank_deficient) << "tick " << tick;
    ASSERT_FALSE(sa.converged);
    const PseudoInverseReport rep =
        singularReport(b.jacobian(), on.dynamic.pinv.singular_threshold);
    EXPECT_GT(std::abs(rep.weak_direction.dot(crushed)), 0.99) << "the crushed direction";
    const long cycle = tick % (after + n);  // damped from tick 0: bursts at 25..74, 100..149
    Vec3 want = Vec3::Zero();
    if (cycle >= after) {
      const double i = static_cast<double>(cycle - after);
      want = on.reexcite.speed * std::sin(2 * std::acos(-1.0) * (i + 0.5) / n) * rep.weak_direction;
      bursts_seen += cycle == after ? 1 : 0;
    }
    EXPECT_LT((b.velocity() - a.velocity() - want).norm(), 1e-12) << "tick " << tick;
    EXPECT_EQ(sb.reexciting, cycle >= after) << "tick " << tick;
    EXPECT_FALSE(sa.reexciting);
  }
  EXPECT_EQ(bursts_seen, 2);
  EXPECT_EQ(b.result().reexcitations, 2);
  EXPECT_EQ(a.result().reexcitations, 0);

  // At the target (converged) no burst starts, however long J-hat stays deficient.
  FlowServoStepper c(scene.features, scene.features.value(s), on);
  for (long tick = 0; tick < 3 * (after + n); ++tick) {
    c.measure(s, Vec3::Zero());
    const FlowStep& st = c.step(tick, s, Js);
    EXPECT_TRUE(st.converged && st.rank_deficient);
    EXPECT_FALSE(st.reexciting);
  }
  EXPECT_EQ(c.result().reexcitations, 0);

  // The explore shape is step 1's motion at the burst's speed and period, 3 periods long.
  FlowServoConfig ex = on;
  ex.reexcite.shape = ReexcitationConfig::Shape::kExploration;
  ex.reexcite.period = 0.1;
  const ExplorationMotion burst(Vec3::Constant(ex.reexcite.speed), ex.reexcite.period, ex.dt);
  ASSERT_EQ(burst.ticks(), 75);
  FlowServoStepper a2(scene.features, scene.y_star, off), e(scene.features, scene.y_star, ex);
  for (long tick = 0; tick < after + 1 + burst.ticks() + 5; ++tick) {
    a2.measure(s, Vec3::Zero());
    e.measure(s, Vec3::Zero());
    a2.step(tick, s, Js);
    e.step(tick, s, Js);
    const Vec3 want = tick >= after ? burst.velocity(tick - after) : Vec3::Zero();
    EXPECT_LT((e.velocity() - a2.velocity() - want).norm(), 1e-12) << "tick " << tick;
  }
  EXPECT_EQ(e.result().reexcitations, 1);

  FlowServoConfig bad = on;
  bad.reexcite.speed = 0.0;
  EXPECT_THROW(FlowServoStepper(scene.features, scene.y_star, bad), std::invalid_argument);
  bad = on;
  bad.reexcite.after = -1.0;
  EXPECT_THROW(FlowServoStepper(scene.features, scene.y_star, bad), std::invalid_argument);
}

// The persistent-excitation trigger: on a full-rank J-hat (nothing damped) the law moves along
// one direction, so E, the recent average of v v^T, has a null direction; after `after` s a
// weak-shaped burst goes along it, orthogonal to the law's motion, and the next burst along the
// direction neither the law nor the first burst excited. The damped trigger never fires here.
// After step 1's motion, which excites every axis, the first burst waits for E to fade.
TEST(FlowServoStepper, ExcitationMonitorReexcitesTheDirectionsTheMotionLeftOut) {
  const AnalyticScene scene = makeFoamScene();
  auto [off, on] = reexcitationPair(scene);
  on.reexcite.trigger = ReexcitationConfig::Trigger::kExcitation;
  on.reexcite.window = 0.2;
  FlowServoConfig damped = on;
  damped.reexcite.trigger = ReexcitationConfig::Trigger::kDamped;
  const PointJacobian Js = scene.plant.pointJacobian(scene.x0);
  const VecX s = scene.plant.pixels(scene.x0);
  FlowServoStepper a(scene.features, scene.y_star, off), b(scene.features, scene.y_star, on),
      c(scene.features, scene.y_star, damped);
  const long after = 25, n = 50;
  Vec3 law = Vec3::Zero(), first = Vec3::Zero(), second = Vec3::Zero();
  for (long tick = 0; tick < 2 * (after + n) + 10; ++tick) {
    a.measure(s, Vec3::Zero());
    b.measure(s, Vec3::Zero());
    c.measure(s, Vec3::Zero());
    ASSERT_FALSE(a.step(tick, s, Js).rank_deficient);
    const FlowStep& sb = b.step(tick, s, Js);
    EXPECT_FALSE(c.step(tick, s, Js).reexciting);
    const Vec3 burst = b.velocity() - a.velocity();  // the law's v is the same in both
    if (a.velocity().norm() > 0) law = a.velocity().normalized();
    const long cycle = tick % (after + n);
    EXPECT_EQ(sb.reexciting, cycle >= after) << "tick " << tick;
    if (cycle < after) {
      EXPECT_LT(burst.norm(), 1e-15) << "tick " << tick;
    }
    if (cycle == after + n / 4) (tick < after + n ? first : second) = burst.normalized();
  }
  EXPECT_EQ(b.result().reexcitations, 2);
  EXPECT_EQ(c.result().reexcitations, 0);
  EXPECT_LT(std::abs(first.dot(law)), 1e-6) << "the first burst leaves the law's direction alone";
  EXPECT_LT(std::abs(second.dot(law)), 1e-6);
  EXPECT_LT(std::abs(second.dot(first)), 1e-6) << "the second goes where neither went";

  // Step 1 excites every axis: the monitor is content until E, computed here from the commands
  // applied, has had its smallest eigenvalue below min_excitation speed^2 / 2 for `after` s.
  FlowServoConfig explored = on;
  explored.init_period = 0.2;  // 150 ticks
  FlowServoStepper d(scene.features, scene.y_star, explored);
  const double w = explored.dt / explored.reexcite.window;
  const double floor =
      explored.reexcite.min_excitation * 0.5 * std::pow(explored.reexcite.speed, 2);
  Mat3 E = Mat3::Zero();
  long first_burst = -1, first_poor = -1;
  for (long tick = 0; tick < 600 && first_burst < 0; ++tick) {
    d.measure(s, Vec3::Zero());
    const FlowStep& st = d.step(tick, s, Js);
    if (st.phase == ServoPhase::kServo && first_poor < 0 &&
        Eigen::SelfAdjointEigenSolver<Mat3>(E).eigenvalues()(0) < floor) {
      first_poor = st.index;
    }
    if (st.reexciting) first_burst = st.index;
    E = (1 - w) * E + w * d.velocity() * d.velocity().transpose();
  }
  ASSERT_GE(first_poor, 0);
  EXPECT_GT(first_poor, 10) << "step 1 kept E up for a while";
  EXPECT_EQ(first_burst, first_poor + after);

  FlowServoConfig bad = on;
  bad.reexcite.window = 0.0;
  EXPECT_THROW(FlowServoStepper(scene.features, scene.y_star, bad), std::invalid_argument);
  bad = on;
  bad.reexcite.min_excitation = 0.0;
  EXPECT_THROW(FlowServoStepper(scene.features, scene.y_star, bad), std::invalid_argument);
}

TEST(FeedForwardLoop, RejectsABadPath) {
  const AnalyticScene scene = makePointScene();
  auto estimator = makeEstimator("affine", 1);
  FeedForwardConfig cfg;
  cfg.period = Vec3(1.0, 0.0, 1.0);
  EXPECT_THROW(FeedForwardLoop(scene.features, scene.y_star, *estimator, cfg),
               std::invalid_argument);
  cfg.period = Vec3::Ones();
  EXPECT_THROW(FeedForwardLoop(scene.features, VecX::Zero(3), *estimator, cfg),
               std::invalid_argument);
}

}  // namespace
}  // namespace deformservo
