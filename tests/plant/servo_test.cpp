// The Bullet plant behind core's ServoPlant: exact projection, command hygiene, and a closed loop
// (Algorithm 1 with the paper's gains) that servoes the beam to a reachable target.

#include <cmath>

#include <gtest/gtest.h>

#include <deformservo/estimation/flow_estimator.hpp>
#include <deformservo/plant/soft_body_servo_plant.hpp>
#include <deformservo/servo/paper_setups.hpp>

#include "plant_support.hpp"

namespace deformservo::plant {
namespace {

TEST(SoftBodyServoPlant, MeasuresTheExactProjection) {
  const config::SceneSpec s = testing::paperScene("foam");
  SoftBodyPlant p(s);
  SoftBodyServoPlant sp(p);
  Vec3 x;
  VecX px;
  MarkerMask valid;
  sp.measure(x, px, valid);
  EXPECT_EQ(x, s.x0());
  ASSERT_EQ(px.size(), 12);
  const PerspectiveCamera cam = s.camera.camera();
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(valid[static_cast<std::size_t>(i)], 1);
    EXPECT_LT((px.segment<2>(2 * i) - cam.project(p.marker(i))).norm(), 1e-12);
  }
}

TEST(SoftBodyServoPlant, NonFiniteCommandsAreReplacedByZero) {
  SoftBodyPlant p(testing::paperScene("point"));
  SoftBodyServoPlant sp(p);
  const Vec3 x0 = p.endEffector();
  sp.command(Vec3(NAN, 0.0, 0.0), 0.004);
  EXPECT_EQ(sp.rejectedCommands(), 1);
  EXPECT_EQ(p.endEffector(), x0);
  sp.command(Vec3(0.01, 0.0, 0.0), 0.004);
  EXPECT_NEAR(p.endEffector().x() - x0.x(), 4e-5, 1e-15);
  EXPECT_TRUE(p.healthy());
}

// Closed loop: the target y* is read from a copy of the plant displaced by dx, so it is
// reachable by construction; Algorithm 1 (paper gains, flow estimator) must reduce ||dy||.
struct LoopOutcome {
  double initial = 0.0;
  ServoResult result;
  bool healthy = false;
};

LoopOutcome servoToDisplacedTarget(const char* name, const FeatureStack& f, const Vec3& dx,
                                   double duration) {
  const config::SceneSpec s = testing::paperScene(name);
  const PerspectiveCamera cam = s.camera.camera();
  const int k = f.markerCount();
  auto features = [&](const SoftBodyPlant& p) {
    VecX px(2 * k);
    for (int i = 0; i < k; ++i) px.segment<2>(2 * i) = cam.project(p.marker(i));
    return f.value(px);
  };
  VecX y_star;
  {
    SoftBodyPlant target(s);
    testing::hold(target, 100);
    testing::displace(target, dx, 500, 250);
    y_star = features(target);
  }
  SoftBodyPlant p(s);
  testing::hold(p, 100);
  VecX dy0(f.dimension());
  f.error(features(p), y_star, dy0);
  SoftBodyServoPlant sp(p);
  FlowServoConfig cfg = paperFlowConfig(f, LawKind::kDynamic);
  cfg.duration = duration;
  FlowEstimator est(k);
  FlowServoLoop loop(f, y_star, est, cfg);
  LoopOutcome out;
  out.initial = dy0.norm();
  out.result = loop.run(sp);
  out.healthy = p.healthy();
  std::printf("[ SERVO    ] %s: |dy| %.4f -> %.4f in %.2f s, converged %d\n", name, out.initial,
              out.result.final_error_norm, out.result.settle_time, out.result.converged);
  return out;
}

TEST(SoftBodyServoPlant, FlowLoopServoesTheBeamToAReachableTarget) {
  FeatureStack f(3);
  f.emplace<CurvatureFeature>(0, 1, 2, CurvatureSign::kSigned);
  f.emplace<LineAngleFeature>(0, 2, AngleReference::kVertical);
  const LoopOutcome o = servoToDisplacedTarget("beam", f, Vec3(0.0, 0.03, 0.01), 20.0);
  EXPECT_TRUE(o.healthy);
  EXPECT_FALSE(o.result.non_finite_command);
  EXPECT_GT(o.initial, 0.05);
  EXPECT_TRUE(o.result.converged) << "|dy| = " << o.result.final_error_norm;
}

// The three-angle task of Fig 6b; its third direction is the weakest (the rod moving in depth).
TEST(SoftBodyServoPlant, FlowLoopServoesTheFoamSheetsThreeAngles) {
  FeatureStack f(6);
  f.emplace<LineAngleFeature>(0, 1, AngleReference::kVertical);
  f.emplace<LineAngleFeature>(2, 3, AngleReference::kVertical);
  f.emplace<LineAngleFeature>(4, 5, AngleReference::kHorizontal);
  const LoopOutcome o = servoToDisplacedTarget("foam", f, Vec3(0.02, 0.03, 0.02), 30.0);
  EXPECT_TRUE(o.healthy);
  EXPECT_FALSE(o.result.non_finite_command);
  EXPECT_GT(o.initial, 0.1);
  EXPECT_TRUE(o.result.converged) << "|dy| = " << o.result.final_error_norm;
}

}  // namespace
}  // namespace deformservo::plant
