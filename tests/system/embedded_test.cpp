// The embedded runner against core's FlowServoLoop on the analytic plant (independent truth:
// the same Algorithm 1 in one loop), through the TX-60 arm, and its components' safety rules.

#include <cmath>
#include <cstdio>
#include <support/alloc_counter.hpp>
#include <vector>

#include <gtest/gtest.h>

#include <deformservo/estimation/registry.hpp>
#include <deformservo/model/analytic_scenes.hpp>
#include <deformservo/servo/analytic_servo_plant.hpp>
#include <deformservo/servo/paper_setups.hpp>
#include <deformservo/system/embedded.hpp>
#include <deformservo/system/replay.hpp>

namespace deformservo {
namespace {

SystemConfig kinematicConfig(const std::string& scene) {
  SystemConfig c;
  c.scene = scene;
  c.arm = ArmKind::kIdeal;
  c.tracker = "ideal";
  c.duration = 60.0;
  return c;
}

class EmbeddedVsCore : public ::testing::TestWithParam<const char*> {};

// Kinematic arm + noise-free ideal tracker = the analytic plant: the split components must
// reproduce FlowServoLoop's run exactly (same order of operations, same arithmetic).
TEST_P(EmbeddedVsCore, KinematicRunIsFlowServoLoop) {
  const SystemConfig cfg = kinematicConfig(GetParam());
  const EmbeddedResult e = runEmbedded(cfg);

  const AnalyticScene scene = makeAnalyticScene(cfg.scene);
  AnalyticServoPlant plant(scene.plant, scene.x0);
  auto estimator = makeEstimator(cfg.estimator, scene.plant.markerCount());
  FlowServoLoop loop(scene.features, scene.y_star, *estimator, flowConfigFor(cfg));
  const ServoResult r = loop.run(plant);

  std::printf(
      "[  STATS   ] %s: embedded converged %d in %ld servo ticks, |dy| %.6g; "
      "core %d in %ld, |dy| %.6g\n",
      cfg.scene.c_str(), e.converged, e.servo_ticks, e.final_error_norm, r.converged, r.ticks,
      r.final_error_norm);
  ASSERT_TRUE(r.converged);
  EXPECT_TRUE(e.converged);
  EXPECT_EQ(e.init_ticks, r.init_ticks);
  EXPECT_EQ(e.servo_ticks, r.ticks);
  EXPECT_EQ(e.final_error_norm, r.final_error_norm);
  EXPECT_EQ((e.final_x - plant.x()).norm(), 0.0);
  EXPECT_FALSE(e.non_finite_command);
}

INSTANTIATE_TEST_SUITE_P(Scenes, EmbeddedVsCore, ::testing::Values("beam", "foam", "point"));

// ComponentLoop::run, the tick loop of every embedded run: one callback per tick, in order, the
// sim unmoved by compute; the stop tick's command is not applied, the last of max_ticks' is.
TEST(ComponentLoopRun, StopsAtItsTickWithoutApplyingItsCommand) {
  ComponentLoop loop = makeLoop(kinematicConfig("point"));
  std::vector<long> seen;
  const long n = loop.run(
      100, [&] { return loop.sim->tick() == 7; },
      [&](long i) {
        EXPECT_EQ(loop.sim->tick(), i);
        seen.push_back(i);
      });
  EXPECT_EQ(n, 8);
  ASSERT_EQ(seen.size(), 8u);
  for (long i = 0; i < 8; ++i) EXPECT_EQ(seen[static_cast<std::size_t>(i)], i);
  EXPECT_EQ(loop.sim->tick(), 7);

  ComponentLoop all = makeLoop(kinematicConfig("point"));
  long calls = 0;
  EXPECT_EQ(all.run(
                5, [] { return false; }, [&](long) { ++calls; }),
            5);
  EXPECT_EQ(calls, 5);
  EXPECT_EQ(all.sim->tick(), 5);
}

// Through the TX-60 (resolver, eq 2 on the joints): x no longer integrates v exactly, so the
// run differs from core's, but it must converge to the same target within 10 % of the ticks.
TEST(Embedded, Tx60RunConvergesLikeCore) {
  SystemConfig cfg = kinematicConfig("foam");
  const EmbeddedResult kin = runEmbedded(cfg);
  cfg.arm = ArmKind::kTx60;
  double worst_ratio = 0.0;
  bool nan = false;
  const EmbeddedResult arm = runEmbedded(cfg, [&](const EmbeddedTick& t) {
    nan = nan || !t.command.omega.allFinite() || !t.command.v.allFinite();
    worst_ratio = std::max(worst_ratio, t.command.omega.cwiseAbs().maxCoeff() / 1.0);
  });
  std::printf(
      "[  STATS   ] foam through the TX-60: converged %d in %ld servo ticks (kinematic "
      "%ld), |dy| %.6g, max |omega_i|/c_i %.3f\n",
      arm.converged, arm.servo_ticks, kin.servo_ticks, arm.final_error_norm, worst_ratio);
  EXPECT_TRUE(arm.converged);
  EXPECT_FALSE(nan);
  EXPECT_LE(worst_ratio, 1.0 + 1e-12);  // ResolverConfig's default c_i = 1 rad/s
  EXPECT_NEAR(static_cast<double>(arm.servo_ticks), static_cast<double>(kin.servo_ticks),
              0.1 * static_cast<double>(kin.servo_ticks));
}

// Safety: commands older than hold_ticks are not applied, the arm stops.
TEST(Sim, HoldsStillWhenCommandsStop) {
  SystemConfig cfg = kinematicConfig("point");
  cfg.hold_ticks = 3;
  std::unique_ptr<Sim> sim = makeSim(cfg);
  Command c;
  c.v = Vec3(0.01, 0.0, 0.0);
  c.tick = 0;
  EXPECT_EQ(sim->step(&c), SimCommandUse::kFresh);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(sim->step(&c), SimCommandUse::kHeld);
  const Vec3 x = sim->state().x;
  EXPECT_EQ(sim->step(&c), SimCommandUse::kStopped);
  EXPECT_EQ(sim->step(nullptr), SimCommandUse::kStopped);
  EXPECT_EQ((sim->state().x - x).norm(), 0.0);
  c.tick = sim->tick();
  EXPECT_EQ(sim->step(&c), SimCommandUse::kFresh);
  EXPECT_GT((sim->state().x - x).norm(), 0.0);
}

// Safety: eq 2 holds where the arm is moved. A forged command of 100 m/s (ideal arm) or
// 100 rad/s (TX-60) moves the arm at most c per axis / joint over the tick, in the commanded
// direction; a command on its bound passes unchanged.
TEST(Sim, EnforcesEq2OnWhateverItReceives) {
  SystemConfig cfg = kinematicConfig("point");
  std::unique_ptr<Sim> sim = makeSim(cfg);
  const Vec3 c = sim->config().velocity_limits;
  const double dt = cfg.period;
  Command cmd;
  cmd.tick = 0;
  cmd.v = Vec3(100.0, -50.0, 0.0);
  Vec3 x = sim->state().x;
  EXPECT_EQ(sim->step(&cmd), SimCommandUse::kFresh);
  Vec3 dx = sim->state().x - x;
  EXPECT_NEAR(std::abs(dx(0)), c(0) * dt, 1e-12) << "the binding axis sits on its bound";
  EXPECT_NEAR(dx(1) / dx(0), -0.5, 1e-12) << "scaled, not clipped: the direction is kept";
  EXPECT_EQ(sim->limitedCommands(), 1);
  cmd.tick = 1;
  cmd.v = Vec3(c(0), 0.0, -c(2));  // on the bound: applied as it is
  x = sim->state().x;
  sim->step(&cmd);
  dx = sim->state().x - x;
  EXPECT_NEAR(dx(0), c(0) * dt, 1e-15);
  EXPECT_EQ(sim->limitedCommands(), 1);

  cfg.arm = ArmKind::kTx60;
  std::unique_ptr<Sim> arm = makeSim(cfg);
  const JointVector cq = arm->config().joint_velocity_limits;
  Command w;
  w.tick = 0;
  w.v.setZero();
  w.omega = JointVector::Zero();
  w.omega(1) = 100.0;
  w.omega(4) = -20.0;
  const JointVector q0 = arm->state().q;
  EXPECT_EQ(arm->step(&w), SimCommandUse::kFresh);
  const JointVector dq = arm->state().q - q0;
  EXPECT_NEAR(std::abs(dq(1)), cq(1) * dt, 1e-12);
  EXPECT_NEAR(dq(4) / dq(1), -0.2, 1e-9);
  EXPECT_LE((dq.cwiseAbs().array() / (cq.array() * dt)).maxCoeff(), 1.0 + 1e-12);
  EXPECT_EQ(arm->limitedCommands(), 1);
}

// Safety: inputs older than stale_ticks give zero velocity, flagged stale.
TEST(CommandLaw, ZeroVelocityOnStaleInputs) {
  SystemConfig cfg = kinematicConfig("point");
  cfg.stale_ticks = 2;
  ComponentLoop loop = makeLoop(cfg);
  Sim* sim = loop.sim.get();
  CommandLaw* law = loop.law.get();
  FeaturePoints& p = loop.points;
  JacobianEstimate& J = loop.jacobian;
  Command& c = loop.command;
  DeformationState& d = loop.deformation;
  ASSERT_TRUE(loop.track->step(0, &sim->truth(), nullptr, p));
  loop.estimate->step(p, sim->state(), J);
  EXPECT_EQ(law->step(1, &sim->state(), &p, &J, c, d), CommandStatus::kOk);  // exploration
  EXPECT_GT(c.v.norm(), 0.0);
  EXPECT_EQ(law->step(2, &sim->state(), &p, &J, c, d), CommandStatus::kOk);
  EXPECT_EQ(law->step(3, &sim->state(), &p, &J, c, d), CommandStatus::kStaleInput);
  EXPECT_EQ(c.v.norm(), 0.0);
  EXPECT_EQ(law->step(3, nullptr, &p, &J, c, d), CommandStatus::kStaleInput);
  p.s(0) = std::nan("");
  EXPECT_EQ(law->step(1, &sim->state(), &p, &J, c, d), CommandStatus::kInvalidInput);
  EXPECT_TRUE(c.v.allFinite());
  EXPECT_EQ(c.v.norm(), 0.0);
}

// Received inputs that do not fit the run are refused before any step sees them (a
// MARKERS_TRUTH or FEATURE_POINTS of another marker count made track exit and estimate abort, a 16
// x 16 image aborted the KLT tracker, a 6-joint state on an ideal-arm run stalled the command).
TEST(Components, RefuseInputsThatDoNotFitTheRun) {
  SystemConfig cfg = kinematicConfig("point");
  ComponentLoop loop = makeLoop(cfg);
  std::string why;
  const int k = loop.track->markerCount();
  MarkersTruth truth = loop.sim->truth();
  EXPECT_TRUE(loop.track->accepts(truth, &why)) << why;
  truth.s = VecX::Zero(2 * (k + 1));  // another marker count than the run's
  truth.visible.assign(static_cast<std::size_t>(k + 1), 1);
  EXPECT_FALSE(loop.track->accepts(truth, &why));
  EXPECT_NE(why.find("this run has " + std::to_string(k)), std::string::npos) << why;

  CameraImage image;
  image.width = 640;
  image.height = 480;
  image.data.assign(640 * 480, 0);
  EXPECT_TRUE(loop.track->accepts(image, &why)) << why;
  image.width = image.height = 16;
  image.data.assign(256, 0);
  EXPECT_FALSE(loop.track->accepts(image, &why));
  EXPECT_NE(why.find("this camera's are 640 x 480"), std::string::npos) << why;

  ASSERT_TRUE(loop.track->step(0, &loop.sim->truth(), nullptr, loop.points));
  FeaturePoints one = loop.points;
  EXPECT_TRUE(loop.estimate->accepts(one, &why)) << why;
  EXPECT_TRUE(loop.law->accepts(one, &why)) << why;
  one.s = VecX::Zero(2 * (k + 1));
  one.valid.assign(static_cast<std::size_t>(k + 1), 1);
  EXPECT_FALSE(loop.estimate->accepts(one, &why));
  EXPECT_FALSE(loop.law->accepts(one, &why));

  RobotState state = loop.sim->state();
  EXPECT_TRUE(loop.law->accepts(state, &why)) << why;
  state.q = VecX::Zero(6);
  EXPECT_FALSE(loop.law->accepts(state, &why)) << "the ideal arm has no joints";
  loop.estimate->step(loop.points, loop.sim->state(), loop.jacobian);
  JacobianEstimate J = loop.jacobian;
  EXPECT_TRUE(loop.law->accepts(J, &why)) << why;
  J.point = Eigen::MatrixXd::Zero(2 * (k + 1), 3);
  EXPECT_FALSE(loop.law->accepts(J, &why));

  Command c;
  EXPECT_TRUE(loop.sim->accepts(c, &why)) << why;
  c.omega = VecX::Zero(6);
  EXPECT_FALSE(loop.sim->accepts(c, &why)) << "6 joint velocities for the ideal arm";
}

TEST(SystemConfig, BadFlagsNameTheFlag) {
  SystemConfig c;
  try {
    parseSystemFlags({"--scene", "cube"}, &c);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("--scene"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parseSystemFlags({"--bogus", "1"}, &c), std::invalid_argument);
  EXPECT_THROW(parseSystemFlags({"--period"}, &c), std::invalid_argument);
  EXPECT_THROW(parseSystemFlags({"--period", "4ms"}, &c), std::invalid_argument);
  SystemConfig d;
  d.scene = "beam";
  d.arm = ArmKind::kIdeal;
  d.period = 0.002;
  d.lcm_url = "memq://";
  SystemConfig back;
  parseSystemFlags(toFlags(d), &back);
  EXPECT_EQ(back.scene, "beam");
  EXPECT_EQ(back.arm, ArmKind::kIdeal);
  EXPECT_EQ(back.period, 0.002);
  EXPECT_EQ(back.lcm_url, "memq://");
}

}  // namespace
}  // namespace deformservo

namespace deformservo {
namespace {

// Replay: the estimator run offline over a run's log gives the online estimates exactly.
TEST(Replay, OfflineEstimatesEqualOnline) {
  SystemConfig cfg;
  cfg.scene = "foam";
  cfg.duration = 4.0;
  cfg.stop_on_convergence = false;
  cfg.log_path = ::testing::TempDir() + "replay_test.lcmlog";
  std::vector<PointJacobian> online;
  std::vector<std::int64_t> ticks;
  runEmbedded(cfg, [&](const EmbeddedTick& t) {
    online.push_back(t.jacobian.point);
    ticks.push_back(t.jacobian.tick);
  });
  std::size_t n = 0;
  bool same = true;
  const ReplayResult r = replayEstimates(cfg.log_path, cfg, [&](const JacobianEstimate& J) {
    same = same && n < online.size() && J.tick == ticks[n] && J.point == online[n];
    ++n;
  });
  EXPECT_EQ(static_cast<std::size_t>(r.updates), online.size());
  EXPECT_EQ(r.unpaired, 0);
  EXPECT_EQ(r.dropped, 0);
  EXPECT_TRUE(same);
  // Another estimator on the same data gives other estimates: the replay is not a copy.
  cfg.estimator = "broyden";
  double diff = 0.0;
  n = 0;
  replayEstimates(cfg.log_path, cfg, [&](const JacobianEstimate& J) {
    diff = std::max(diff, (J.point - online[n++]).norm());
  });
  EXPECT_GT(diff, 1.0);
  std::remove(cfg.log_path.c_str());
}

}  // namespace
}  // namespace deformservo

namespace deformservo {
namespace {

// No allocation inside a control tick: the four components' steps, after the first ticks.
TEST(Components, TickAllocatesNothing) {
  if (!testing::allocationCountingAvailable()) GTEST_SKIP() << "allocations not countable here";
  for (const ArmKind arm : {ArmKind::kIdeal, ArmKind::kTx60}) {
    SystemConfig cfg;
    cfg.scene = "foam";
    cfg.arm = arm;
    ComponentLoop loop = makeLoop(cfg);
    auto tick = [&]() {
      loop.compute();
      loop.advance();
    };
    for (int i = 0; i < 3; ++i) tick();
    long n = 0;
    {
      testing::AllocationCounter count;
      for (int i = 0; i < 50; ++i) tick();
      n = count.count();
    }
    EXPECT_EQ(n, 0) << toString(arm);
    // Each component on its own, to name the one that allocates.
    Sim& sim = *loop.sim;
    long parts[4] = {0, 0, 0, 0};
    for (int i = 0; i < 10; ++i) {
      const std::int64_t t = sim.tick();
      {
        testing::AllocationCounter a;
        loop.track->step(t, &sim.truth(), sim.image(), loop.points);
        parts[0] += a.count();
      }
      {
        testing::AllocationCounter a;
        loop.estimate->step(loop.points, sim.state(), loop.jacobian);
        parts[1] += a.count();
      }
      {
        testing::AllocationCounter a;
        loop.law->step(t, &sim.state(), &loop.points, &loop.jacobian, loop.command,
                       loop.deformation);
        parts[2] += a.count();
      }
      {
        testing::AllocationCounter a;
        loop.advance();
        parts[3] += a.count();
      }
    }
    EXPECT_EQ(parts[0], 0) << "track";
    EXPECT_EQ(parts[1], 0) << "estimate";
    EXPECT_EQ(parts[2], 0) << "command";
    EXPECT_EQ(parts[3], 0) << "sim";
  }
  // ... and in the servo phase (the law runs instead of the exploration).
  SystemConfig cfg;
  cfg.scene = "point";
  cfg.arm = ArmKind::kIdeal;
  ComponentLoop loop = makeLoop(cfg);
  const long init = loop.law->explorationTicks();
  long n = 0;
  for (long i = 0; i < init + 60; ++i) {
    testing::AllocationCounter count;
    loop.compute();
    loop.advance();
    if (i > init + 3) n += count.count();
  }
  EXPECT_NE(loop.law->phase(), RunPhase::kInit);  // the servo phase was counted
  EXPECT_EQ(n, 0);
}

}  // namespace
}  // namespace deformservo
