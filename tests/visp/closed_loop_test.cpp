// Closed loop: vpServo + the deformation features + the flow estimator (Algorithm 1 with eq 73)
// on the analytic plants converges from the paper's initial errors, and tick for tick follows
// the core's own Algorithm 1 driver (FlowServoLoop with the static law).

#include <cmath>
#include <cstdio>
#include <ostream>

#include <gtest/gtest.h>

#include <deformservo/control/controllers.hpp>
#include <deformservo/estimation/filter.hpp>
#include <deformservo/estimation/flow_estimator.hpp>
#include <deformservo/model/analytic_scenes.hpp>
#include <deformservo/servo/analytic_servo_plant.hpp>
#include <deformservo/servo/paper_setups.hpp>
#include <deformservo/visp/deformation_servo.hpp>
#include <deformservo/visp/features.hpp>

namespace deformservo::visp {
namespace {

struct LoopResult {
  bool converged = false;
  long ticks = 0;
  double initial_norm = 0.0;
  double final_norm = 0.0;
  double max_speed = 0.0;
};

// Algorithm 1 with vpServo computing eq 73; the gains and filters of `config` (the paper's).
LoopResult runWithVpServo(const AnalyticScene& scene, const FlowServoConfig& config) {
  const int k = scene.plant.markerCount();
  const double dt = config.dt;
  AnalyticServoPlant plant(scene.plant, scene.x0);
  FlowEstimator estimator(k);
  auto current = makeVispFeatures(scene.features);
  auto desired = makeVispFeatures(scene.features);
  DeformationServo servo(config.stat.lambda);
  for (std::size_t j = 0; j < current.size(); ++j) {
    desired[j]->buildFrom(scene.plant.pixels(scene.x_target));
    servo.addFeature(*current[j], *desired[j]);
  }
  FilteredDifferentiator sdiff(2 * k, config.flow_gamma);
  LowPassFilter xdot_filter(kDof, config.flow_gamma);
  VelocityLimiter limiter(config.velocity_limits, config.saturation);
  Vec3 x = Vec3::Zero(), v = Vec3::Zero(), v_prev = Vec3::Zero();
  VecX s(2 * k);
  MarkerMask valid;
  auto sense = [&]() {
    plant.measure(x, s, valid);
    const VecX& sdot = sdiff.update(s, dt);
    const Vec3 xdot = xdot_filter.update(v_prev, dt);
    estimator.update({dt, x, xdot, s, sdot, &valid});
    for (auto& f : current) f->buildFrom(s, estimator.pointJacobian());
  };
  auto act = [&]() {
    limiter.apply(v);
    plant.command(v, dt);
    v_prev = v;
  };

  // Algorithm 1 step 1: the core's exploratory motion, back to x(0).
  const ExplorationMotion explore(config.v_slow, config.init_period, dt);
  for (long i = 0; i < explore.ticks(); ++i) {
    sense();
    v = explore.velocity(i);
    act();
  }

  LoopResult r;
  const long max_ticks = std::lround(config.duration / dt);
  for (long i = 0; i <= max_ticks; ++i) {
    sense();
    const vpColVector command = servo.computeControlLaw();
    const double err = servo.task().getError().frobeniusNorm();
    if (i == 0) r.initial_norm = err;
    r.final_norm = err;
    if (i % 1000 == 0)
      std::printf("  t = %5.1f s  |dy| = %.5f\n", static_cast<double>(i) * dt, err);
    if (err < config.small_val) {
      r.converged = true;
      break;
    }
    if (i == max_ticks) break;
    v = toEigen(command);
    act();
    r.max_speed = std::max(r.max_speed, v.norm());
    ++r.ticks;
  }
  return r;
}

struct SceneCase {
  const char* name;
  double paper_initial_norm;  // |Delta y(0)| of the paper's experiment
  bool well_conditioned;      // the core's pseudo-inverse never damps on this run
};

void PrintTo(const SceneCase& c, std::ostream* os) { *os << c.name; }

class VispClosedLoop : public ::testing::TestWithParam<SceneCase> {};

TEST_P(VispClosedLoop, ConvergesFromThePaperInitialErrorLikeTheCoreDriver) {
  const SceneCase c = GetParam();
  const AnalyticScene scene = makeAnalyticScene(c.name);
  const FlowServoConfig config = paperFlowConfig(scene.features, FlowLaw::kStatic);
  const LoopResult r = runWithVpServo(scene, config);
  std::printf("%s: %s after %ld ticks, |dy| %.4f -> %.6f, max |v| %.4f m/s\n", c.name,
              r.converged ? "converged" : "NOT converged", r.ticks, r.initial_norm, r.final_norm,
              r.max_speed);
  EXPECT_NEAR(r.initial_norm, c.paper_initial_norm, 0.05 * c.paper_initial_norm);
  EXPECT_TRUE(r.converged);
  EXPECT_LT(r.final_norm, config.small_val);
  EXPECT_LE(r.max_speed, std::sqrt(3.0) * config.velocity_limits.maxCoeff() + 1e-12);

  // The core's Algorithm 1 with the same law, estimator and gains gives the same run as long as
  // its pseudo-inverse is never damped (eq 35 near rank loss; vpServo does not damp, eq 2 then
  // bounds its spike). With the core's exploratory motion all three paper scenes stay well
  // conditioned; an estimate crossing rank loss would make the two differ.
  AnalyticServoPlant plant(scene.plant, scene.x0);
  FlowEstimator estimator(scene.plant.markerCount());
  FlowServoLoop loop(scene.features, scene.y_star, estimator, config);
  long damped = 0;
  const ServoResult core = loop.run(plant, [&](const TickRecord& t) {
    damped += t.phase == ServoPhase::kServo && t.rank_deficient ? 1 : 0;
  });
  std::printf("core driver: %ld ticks, %ld damped\n", core.ticks, damped);
  EXPECT_TRUE(core.converged);
  if (c.well_conditioned) {
    EXPECT_EQ(damped, 0);
    EXPECT_EQ(core.ticks, r.ticks);
    EXPECT_NEAR(core.final_error_norm, r.final_norm, 1e-9 * std::max(1.0, r.initial_norm));
  } else {
    EXPECT_GT(damped, 0) << "the foam run crosses a singular estimate";
  }
}

INSTANTIATE_TEST_SUITE_P(PaperScenes, VispClosedLoop,
                         ::testing::Values(SceneCase{"beam", std::hypot(0.7, 0.4), true},
                                           SceneCase{"foam", std::sqrt(1.0 + 0.64 + 0.25), true},
                                           SceneCase{"point", std::hypot(70.0, 70.0), true}),
                         [](const auto& scene_case) { return std::string(scene_case.param.name); });

}  // namespace
}  // namespace deformservo::visp
