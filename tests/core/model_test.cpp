// The analytic plant (eqs 3-16): projection, point Jacobian, L_i and theta.

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <deformservo/model/analytic_plant.hpp>
#include <deformservo/model/analytic_scenes.hpp>
#include <deformservo/model/parameters.hpp>

#include "support/numerical_gradient.hpp"
#include "support/seeded.hpp"

namespace deformservo {
namespace {

using testing::centralDifference;
using testing::relativeError;

AnalyticPlant randomPlant(std::mt19937_64& rng, int k) {
  std::normal_distribution<double> n(0.0, 1.0);
  AffineDeformation model;
  for (int i = 0; i < k; ++i) {
    Mat3 C = 0.5 * Mat3::Identity();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) C(r, c) += 0.2 * n(rng);
    model.C.push_back(C);
    model.o.push_back(Vec3(0.05 * n(rng), 0.05 * n(rng), 0.05 * n(rng)));
  }
  const Vec3 eye(0.1 * n(rng), 0.1 * n(rng), 1.0);
  return AnalyticPlant(model, PerspectiveCamera::lookAt(600, 610, 320, 240, eye, Vec3::Zero(),
                                                        Vec3(0.1 * n(rng), 1, 0)));
}

TEST(Camera, LookAtPutsTheTargetAtThePrincipalPoint) {
  const auto cam =
      PerspectiveCamera::lookAt(600, 600, 320, 240, Vec3(1, 2, 3), Vec3(0, 0, 0), Vec3(0, 0, 1));
  EXPECT_TRUE(cam.project(Vec3::Zero()).isApprox(Vec2(320, 240), 1e-12));
  EXPECT_NEAR(cam.depth(Vec3::Zero()), Vec3(1, 2, 3).norm(), 1e-12);
  // A point above the target (world +z = up) appears higher, i.e. at smaller v.
  EXPECT_LT(cam.project(Vec3(0, 0, 0.1)).y(), 240.0);
}

TEST(Camera, RejectsRankDeficientMatrices) {
  Mat34 M = Mat34::Zero();
  M(0, 0) = 1;
  M(1, 1) = 1;
  EXPECT_THROW(PerspectiveCamera{M}, std::invalid_argument);
}

TEST(AnalyticPlant, PointJacobianMatchesCentralDifferences) {
  DS_SEEDED_RNG(rng);
  std::normal_distribution<double> n(0.0, 0.05);
  for (int trial = 0; trial < testing::testCases(50); ++trial) {
    const AnalyticPlant plant = randomPlant(rng, 4);
    const Vec3 x(n(rng), n(rng), n(rng));
    auto f = [&](const Eigen::VectorXd& q) { return plant.pixels(Vec3(q)); };
    EXPECT_LT(relativeError(plant.pointJacobian(x), centralDifference(f, x, 1e-7)), 1e-6);
    // eq 10 / 21 / 22: Z ds/dx = T.
    EXPECT_LT(relativeError(plant.depthMatrix(x) * plant.pointJacobian(x),
                            plant.depthIndependentJacobian(x)),
              1e-12);
  }
}

TEST(AnalyticPlant, DeformationProjectionReproducesThePixelsExactly) {
  DS_SEEDED_RNG(rng);
  const AnalyticPlant plant = randomPlant(rng, 5);
  std::normal_distribution<double> n(0.0, 0.05);
  for (int trial = 0; trial < 20; ++trial) {
    const Vec3 x(n(rng), n(rng), n(rng));
    const VecX s = plant.pixels(x);
    for (int i = 0; i < plant.markerCount(); ++i) {
      const Eigen::Vector3d h = plant.deformationProjection(i) * x.homogeneous();  // eq 13
      EXPECT_NEAR(h(2), plant.depth(i, x), 1e-12);
      EXPECT_TRUE((h.head<2>() / h(2)).isApprox(s.segment<2>(2 * i), 1e-13));
    }
  }
}

TEST(AnalyticPlant, ThetaIsScaledSoTheFixedOffsetHolds) {
  DS_SEEDED_RNG(rng);
  const AnalyticPlant plant = randomPlant(rng, 3);
  const double a = 1.0;
  const VecX theta = plant.trueTheta(a);
  ASSERT_EQ(theta.size(), 33);
  const Vec3 x(0.02, -0.01, 0.03);
  const VecX s = plant.pixels(x);
  for (int i = 0; i < 3; ++i) {
    const Vec11 th = theta.segment<11>(11 * i);
    const double kappa = plant.thetaScale(i, a);
    EXPECT_TRUE(params::project(th, x, a).isApprox(s.segment<2>(2 * i), 1e-12));  // eq 14
    EXPECT_NEAR(params::depth(th, x, a), kappa * plant.depth(i, x), 1e-12);
    // T_i from theta equals kappa times the true T_i (eq 21).
    EXPECT_TRUE(
        params::depthIndependentJacobian(th, s.segment<2>(2 * i))
            .isApprox(kappa * plant.depthIndependentJacobian(x).block<2, 3>(2 * i, 0), 1e-12));
  }
  // Another fixed a_i scales all of theta_i (the kappa of eq 11).
  EXPECT_TRUE(plant.trueTheta(2.5).isApprox(2.5 * theta, 1e-12));
}

TEST(AnalyticScenes, ReproduceThePapersInitialErrorsWithReachableTargets) {
  struct Case {
    const char* name;
    VecX dy0;
  };
  for (const auto& c : {Case{"beam", (VecX(2) << 0.7, 0.4).finished()},
                        Case{"foam", (VecX(3) << 1.0, 0.8, 0.5).finished()}}) {
    const AnalyticScene scene = makeAnalyticScene(c.name);
    VecX dy(scene.features.dimension());
    scene.features.error(scene.features.value(scene.plant.pixels(scene.x0)), scene.y_star, dy);
    EXPECT_LT((dy - c.dy0).norm(), 1e-9) << c.name;
    // The target is y(s(x_target)): reachable (section 7).
    EXPECT_LT((scene.features.value(scene.plant.pixels(scene.x_target)) - scene.y_star).norm(),
              1e-12);
    EXPECT_LT((scene.x_target - scene.x0).norm(), 0.25) << c.name;
  }
  const AnalyticScene point = makeAnalyticScene("point");
  const double px = (point.plant.pixels(point.x0) - point.y_star).norm();
  EXPECT_NEAR(px, 99.0, 1.0);
  EXPECT_THROW(makeAnalyticScene("cloth"), std::invalid_argument);
}

TEST(AffineDeformation, RejectsMismatchedParameters) {
  AffineDeformation m;
  m.C = {Mat3::Identity()};
  EXPECT_THROW(m.validate(), std::invalid_argument);
  m.o = {Vec3(std::nan(""), 0, 0)};
  EXPECT_THROW(m.validate(), std::invalid_argument);
}

}  // namespace
}  // namespace deformservo
