// Closed loop: vpServo + the deformation features + the flow estimator (Algorithm 1 with eq 73)
// on the analytic plants converges from the paper's initial errors, commands eq 73 itself on
// every well-posed tick, and follows the core's own Algorithm 1 driver (FlowServoLoop with the
// static law) tick for tick while J-hat stays well conditioned; near rank loss the two part.

#include <cmath>
#include <cstdio>
#include <ostream>
#include <string>

#include <Eigen/SVD>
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
  double max_raw_speed = 0.0;  ///< m/s, vpServo's command before eq 2
  long saturated = 0;          ///< ticks on which eq 2 changed the command
  double worst_law = 0.0;      ///< max |L v + lambda e| / |lambda e| where L has full row rank
  long law_checked = 0;        ///< ticks on which that identity was checked
};

MatX toMatX(const vpMatrix& m) {
  MatX out(m.getRows(), m.getCols());
  for (unsigned int r = 0; r < m.getRows(); ++r)
    for (unsigned int c = 0; c < m.getCols(); ++c) out(r, c) = m[r][c];
  return out;
}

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
  auto act = [&]() -> bool {
    const bool saturated = limiter.apply(v).saturated;
    plant.command(v, dt);
    v_prev = v;
    return saturated;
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
    r.max_raw_speed = std::max(r.max_raw_speed, v.norm());
    // Eq 73 itself, independently of vpServo's pseudo-inverse: where L (h x 3, h <= 3) has
    // full row rank, L L^+ = I, so the command makes the features move at -lambda e.
    const MatX L = toMatX(servo.task().getInteractionMatrix()).leftCols(kDof);
    const VecX e = toEigen(servo.task().getError());
    const Eigen::JacobiSVD<MatX> svd(L);
    const auto& sv = svd.singularValues();
    if (L.rows() <= kDof && sv(sv.size() - 1) > 1e-3 * sv(0)) {
      const double rel = (L * v + config.stat.lambda * e).norm() / (config.stat.lambda * err);
      r.worst_law = std::max(r.worst_law, rel);
      ++r.law_checked;
    }
    r.saturated += act() ? 1 : 0;
    ++r.ticks;
  }
  return r;
}

struct SceneCase {
  const char* name;
  double paper_initial_norm;   // |Delta y(0)| of the paper's experiment
  bool well_conditioned;       // the core's pseudo-inverse never damps on this run
  double explore_scale = 1.0;  // scales v_slow of Algorithm 1 step 1
};

void PrintTo(const SceneCase& c, std::ostream* os) { *os << c.name; }

class VispClosedLoop : public ::testing::TestWithParam<SceneCase> {};

TEST_P(VispClosedLoop, ConvergesFromThePaperInitialErrorLikeTheCoreDriver) {
  const SceneCase c = GetParam();
  const std::string name = c.name;
  const AnalyticScene scene = makeAnalyticScene(name.substr(0, name.find('_')));
  FlowServoConfig config = paperFlowConfig(scene.features, LawKind::kStatic);
  config.v_slow *= c.explore_scale;
  const LoopResult r = runWithVpServo(scene, config);
  std::printf(
      "%s: %s after %ld ticks, |dy| %.4f -> %.6f, max |v| before eq 2 %.4f m/s, "
      "%ld saturated, eq 73 to %.2g on %ld ticks\n",
      c.name, r.converged ? "converged" : "NOT converged", r.ticks, r.initial_norm, r.final_norm,
      r.max_raw_speed, r.saturated, r.worst_law, r.law_checked);
  EXPECT_NEAR(r.initial_norm, c.paper_initial_norm, 0.05 * c.paper_initial_norm);
  EXPECT_TRUE(r.converged);
  EXPECT_LT(r.final_norm, config.small_val);
  EXPECT_GT(r.law_checked, r.ticks / 2) << "eq 73 checked on most ticks";
  EXPECT_LT(r.worst_law, 1e-9) << "vpServo's command is -lambda L^+ e";

  AnalyticServoPlant plant(scene.plant, scene.x0);
  FlowEstimator estimator(scene.plant.markerCount());
  FlowServoLoop loop(scene.features, scene.y_star, estimator, config);
  long damped = 0, saturated = 0;
  const ServoResult core = loop.run(plant, [&](const TickRecord& t) {
    if (t.phase != ServoPhase::kServo) return;
    damped += t.rank_deficient ? 1 : 0;
    saturated += t.saturated ? 1 : 0;
  });
  std::printf("core driver: %ld ticks, %ld damped, %ld saturated, max |v| %.4f m/s\n", core.ticks,
              damped, saturated, core.max_speed);
  EXPECT_TRUE(core.converged);
  EXPECT_LE(core.max_speed, config.velocity_limits.norm() * (1 + 1e-12));
  if (c.well_conditioned) {
    // The core's Algorithm 1 with the same law, estimator and gains gives the same run as long
    // as its pseudo-inverse is never damped.
    EXPECT_EQ(damped, 0);
    EXPECT_EQ(core.ticks, r.ticks);
    EXPECT_EQ(saturated, r.saturated);
    EXPECT_NEAR(core.final_error_norm, r.final_norm, 1e-9 * std::max(1.0, r.initial_norm));
  } else {
    // Near rank loss the core damps eq 35 where vpServo inverts the small singular value: the
    // runs part, and vpServo's command spikes until eq 2 bounds it.
    EXPECT_GT(damped, 0) << "the run crosses a singular estimate";
    EXPECT_NE(core.ticks, r.ticks);
    EXPECT_GT(r.max_raw_speed, core.max_speed);
  }
}

INSTANTIATE_TEST_SUITE_P(
    PaperScenes, VispClosedLoop,
    ::testing::Values(SceneCase{"beam", std::hypot(0.7, 0.4), true},
                      SceneCase{"foam", std::sqrt(1.0 + 0.64 + 0.25), true},
                      SceneCase{"point", std::hypot(70.0, 70.0), true},
                      // A tenth of the exploration leaves J-hat near singular in the servo.
                      SceneCase{"point_weak_exploration", std::hypot(70.0, 70.0), false, 0.1}),
    [](const auto& scene_case) { return std::string(scene_case.param.name); });

}  // namespace
}  // namespace deformservo::visp
