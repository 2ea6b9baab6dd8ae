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
TEST(SoftBodyServoPlant, FlowLoopServoesTheBeamToAReachableTarget) {
  const config::SceneSpec s = testing::paperScene("beam");
  FeatureStack f(3);
  f.emplace<CurvatureFeature>(0, 1, 2, CurvatureSign::kSigned);
  f.emplace<LineAngleFeature>(0, 2, AngleReference::kVertical);
  const PerspectiveCamera cam = s.camera.camera();
  auto features = [&](const SoftBodyPlant& p) {
    VecX px(6);
    for (int i = 0; i < 3; ++i) px.segment<2>(2 * i) = cam.project(p.marker(i));
    return f.value(px);
  };
  VecX y_star;
  {
    SoftBodyPlant target(s);
    testing::hold(target, 100);
    testing::displace(target, Vec3(0.0, 0.03, 0.01), 250, 250);
    y_star = features(target);
  }
  SoftBodyPlant p(s);
  testing::hold(p, 100);
  const VecX y0 = features(p);
  VecX dy0(2);
  f.error(y0, y_star, dy0);
  std::printf("[ SERVO    ] y0 = (%.4f, %.4f), y* = (%.4f, %.4f)\n", y0(0), y0(1), y_star(0),
              y_star(1));
  SoftBodyServoPlant sp(p);
  FlowServoConfig cfg = paperFlowConfig(f, FlowLaw::kDynamic);
  cfg.duration = 20.0;
  FlowEstimator est(3);
  FlowServoLoop loop(f, y_star, est, cfg);
  const ServoResult res = loop.run(sp);
  std::printf("[ SERVO    ] |dy| %.4f -> %.4f in %.2f s (%ld ticks), converged %d\n", dy0.norm(),
              res.final_error_norm, res.settle_time, res.ticks, res.converged);
  EXPECT_TRUE(p.healthy());
  EXPECT_FALSE(res.non_finite_command);
  EXPECT_LT(res.final_error_norm, 0.2 * dy0.norm());
}

}  // namespace
}  // namespace deformservo::plant
