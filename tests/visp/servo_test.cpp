// vpServo driven by the deformation features against the core: the task error is the stacked
// feature errors and computeControlLaw() is eq 73 (StaticStateController), for every feature
// and select mask, for stacked and mixed tasks (with ViSP's own features) and for 6 DOF.

#include <cmath>
#include <memory>
#include <random>
#include <string>
#include <support/seeded.hpp>

#include <Eigen/Dense>
#include <gtest/gtest.h>
#include <visp3/core/vpThetaUVector.h>
#include <visp3/core/vpVelocityTwistMatrix.h>
#include <visp3/visual_features/vpFeatureException.h>
#include <visp3/visual_features/vpFeaturePoint.h>
#include <visp3/visual_features/vpFeatureThetaU.h>
#include <visp3/vs/vpServo.h>

#include <deformservo/control/controllers.hpp>
#include <deformservo/model/analytic_scenes.hpp>
#include <deformservo/visp/deformation_servo.hpp>
#include <deformservo/visp/features.hpp>

namespace deformservo::visp {
namespace {

constexpr double kLambda = 0.4;
constexpr double kTol = 1e-12;

MatX fromVp(const vpMatrix& m) {
  MatX out(m.getRows(), m.getCols());
  for (unsigned int r = 0; r < m.getRows(); ++r) {
    for (unsigned int c = 0; c < m.getCols(); ++c) out(r, c) = m[r][c];
  }
  return out;
}

// Every select mask of a feature with h rows: all, each row alone, and for h = 2 both by bits.
std::vector<unsigned int> masksOf(const DeformationFeature& f) {
  std::vector<unsigned int> masks = {vpBasicFeature::FEATURE_ALL};
  for (unsigned int r = 0; r < f.getDimension(); ++r)
    masks.push_back(vpBasicFeature::FEATURE_LINE[r]);
  if (f.getDimension() == 2)
    masks.push_back(vpBasicFeature::FEATURE_LINE[0] | vpBasicFeature::FEATURE_LINE[1]);
  return masks;
}

// Rows of y selected by `mask` within feature j of the stack.
std::vector<int> selectedRows(const FeatureStack& stack, int j, unsigned int mask) {
  std::vector<int> rows;
  for (int r = 0; r < stack.feature(j).dimension(); ++r) {
    if ((vpBasicFeature::FEATURE_LINE[r] & mask) != 0) rows.push_back(stack.row(j) + r);
  }
  return rows;
}

// eq 73 by the core on the selected rows: dy from FeatureStack::error, J from
// FeatureStack::evaluate, v from StaticStateController.
struct CoreLaw {
  VecX dy;
  DeformationJacobian J;
  Vec3 v;
};
CoreLaw coreLaw(const FeatureStack& stack, const std::vector<int>& rows, const VecX& s,
                const MatX& Js, const VecX& y_star) {
  const int h = stack.dimension();
  VecX y(h), dy_all(h);
  DeformationJacobian J_all(h, kDof);
  stack.evaluate(s, Js, y, J_all);
  stack.error(y, y_star, dy_all);
  CoreLaw out{VecX(rows.size()), DeformationJacobian(rows.size(), kDof), Vec3::Zero()};
  for (std::size_t i = 0; i < rows.size(); ++i) {
    out.dy(static_cast<Eigen::Index>(i)) = dy_all(rows[i]);
    out.J.row(static_cast<Eigen::Index>(i)) = J_all.row(rows[i]);
  }
  StaticControllerConfig config;
  config.lambda = kLambda;
  StaticStateController law(static_cast<int>(rows.size()), config);
  out.v = law.step(out.dy, out.J).v;
  return out;
}

// Positions around a scene's start where the checks run (start, target, seeded others).
std::vector<Vec3> positions(const AnalyticScene& scene, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-0.03, 0.03);
  std::vector<Vec3> xs = {scene.x0, 0.5 * (scene.x0 + scene.x_target)};
  for (int i = 0; i < 3; ++i) xs.push_back(scene.x0 + Vec3(u(rng), u(rng), u(rng)));
  return xs;
}

TEST(VispServo, EachFeatureAndSelectMaskGivesTheStackedErrorsAndEq73) {
  DS_SEEDED_RNG(rng);
  int checked = 0;
  for (const char* name : {"beam", "foam", "point"}) {
    const AnalyticScene scene = makeAnalyticScene(name);
    const VecX s_star = scene.plant.pixels(scene.x_target);
    for (const Vec3& x : positions(scene, rng)) {
      const VecX s = scene.plant.pixels(x);
      const MatX Js = scene.plant.pointJacobian(x);
      auto current = makeVispFeatures(scene.features);
      auto desired = makeVispFeatures(scene.features);
      for (int j = 0; j < scene.features.featureCount(); ++j) {
        DeformationFeature& f = *current[static_cast<std::size_t>(j)];
        DeformationFeature& f_star = *desired[static_cast<std::size_t>(j)];
        f_star.buildFrom(s_star);
        for (unsigned int mask : masksOf(f)) {
          SCOPED_TRACE(::testing::Message()
                       << name << " " << f.name() << " mask " << mask << " x " << x.transpose());
          DeformationServo servo(kLambda);
          servo.addFeature(f, f_star, mask);
          f.buildFrom(s, Js);
          const vpColVector v = servo.computeControlLaw();

          const std::vector<int> rows = selectedRows(scene.features, j, mask);
          const CoreLaw core = coreLaw(scene.features, rows, s, Js, scene.y_star);
          const VecX e = toEigen(servo.task().getError());
          EXPECT_EQ(e, toEigen(f.error(f_star, mask))) << "task error = feature error";
          ASSERT_EQ(e.size(), core.dy.size());
          EXPECT_LT((e - core.dy).cwiseAbs().maxCoeff(), kTol);
          ASSERT_EQ(v.size(), 3u);
          EXPECT_LT((toEigen(v) - core.v).norm(), kTol * std::max(1.0, core.v.norm()))
              << "vpServo " << toEigen(v).transpose() << " core " << core.v.transpose();
          EXPECT_GT(core.v.norm(), 1e-6) << "a non-trivial command";
          ++checked;
        }
      }
    }
  }
  EXPECT_EQ(checked, 5 * (2 * 2 + 3 * 2 + 1 * 4));
}

TEST(VispServo, StackedSceneTasksAndMixedMasksGiveEq73) {
  DS_SEEDED_RNG(rng);
  for (const char* name : {"beam", "foam"}) {
    const AnalyticScene scene = makeAnalyticScene(name);
    auto current = makeVispFeatures(scene.features);
    auto desired = makeVispFeatures(scene.features);
    const VecX s_star = scene.plant.pixels(scene.x_target);
    DeformationServo servo(kLambda);
    std::vector<int> rows;
    for (int j = 0; j < scene.features.featureCount(); ++j) {
      desired[static_cast<std::size_t>(j)]->buildFrom(s_star);
      // Leave out the last feature's row in the foam task: a partial selection in a stack.
      const bool skip = std::string(name) == "foam" && j == 2;
      const unsigned int mask = skip ? 0u : static_cast<unsigned int>(vpBasicFeature::FEATURE_ALL);
      servo.addFeature(*current[static_cast<std::size_t>(j)], *desired[static_cast<std::size_t>(j)],
                       mask);
      for (int r : selectedRows(scene.features, j, mask)) rows.push_back(r);
    }
    // Several ticks with a changing Jacobian: CURRENT must use each tick's L (DESIRED would not).
    for (const Vec3& x : positions(scene, rng)) {
      SCOPED_TRACE(::testing::Message() << name << " x " << x.transpose());
      const VecX s = scene.plant.pixels(x);
      const MatX Js = scene.plant.pointJacobian(x);
      for (auto& f : current) f->buildFrom(s, Js);
      const vpColVector v = servo.computeControlLaw();
      const CoreLaw core = coreLaw(scene.features, rows, s, Js, scene.y_star);
      EXPECT_LT((toEigen(servo.task().getError()) - core.dy).cwiseAbs().maxCoeff(), kTol);
      EXPECT_LT((toEigen(v) - core.v).norm(), kTol * std::max(1.0, core.v.norm()));
      const MatX task_J = fromVp(servo.task().getTaskJacobian());
      ASSERT_EQ(task_J.cols(), 3) << "task Jacobian L cVe eJe is the h x 3 deformation Jacobian";
      EXPECT_LT((task_J - MatX(core.J)).cwiseAbs().maxCoeff(), kTol * MatX(core.J).norm());
      EXPECT_EQ(servo.task().getI_WpW().getRows(), 3u) << "3-DOF null space";
    }
  }
}

TEST(VispServo, MixedWithViSPFeaturePointInOneTask) {
  // foam's three angles and a vpFeaturePoint whose translational columns are read in the same
  // end-effector coordinates: h = 5 > 3, eq 73 is the least-squares command.
  const AnalyticScene scene = makeFoamScene();
  auto current = makeVispFeatures(scene.features);
  auto desired = makeVispFeatures(scene.features);
  DeformationServo servo(kLambda);
  const VecX s_star = scene.plant.pixels(scene.x_target);
  for (std::size_t j = 0; j < current.size(); ++j) {
    desired[j]->buildFrom(s_star);
    servo.addFeature(*current[j], *desired[j]);
  }
  vpFeaturePoint p, p_star;
  p.buildFrom(0.1, -0.05, 1.2);
  p_star.buildFrom(0.0, 0.0, 1.0);
  servo.addFeature(p, p_star);

  const Vec3 x = scene.x0 + Vec3(0.01, 0.0, -0.01);
  const VecX s = scene.plant.pixels(x);
  const MatX Js = scene.plant.pointJacobian(x);
  for (auto& f : current) f->buildFrom(s, Js);
  const vpColVector v = servo.computeControlLaw();

  const CoreLaw deform = coreLaw(scene.features, {0, 1, 2}, s, Js, scene.y_star);
  VecX e(5);
  e << deform.dy, 0.1, -0.05;
  DeformationJacobian J(5, kDof);
  J << deform.J, fromVp(p.interaction()).leftCols(3);
  EXPECT_LT((toEigen(servo.task().getError()) - e).cwiseAbs().maxCoeff(), kTol);
  StaticControllerConfig config;
  config.lambda = kLambda;
  const Vec3 v_core = StaticStateController(5, config).step(e, J).v;
  EXPECT_LT((toEigen(v) - v_core).norm(), kTol * std::max(1.0, v_core.norm()));
}

TEST(VispServo, SixDofTaskWithViSPFeatureThetaU) {
  // 6-DOF end-effector twist: the features get 6-column point Jacobians (px/m, px/rad) and a
  // vpFeatureThetaU (desired 0, made by vpServo) constrains the rotation: h = 6, v = -l J^-1 e.
  DS_SEEDED_RNG(rng);
  std::normal_distribution<double> n(0.0, 200.0);
  const AnalyticScene scene = makeFoamScene();
  auto current = makeVispFeatures(scene.features);
  auto desired = makeVispFeatures(scene.features);
  DeformationServo servo(kLambda, ServoDof::kTwist);
  const VecX s_star = scene.plant.pixels(scene.x_target);
  for (std::size_t j = 0; j < current.size(); ++j) {
    desired[j]->buildFrom(s_star);
    servo.addFeature(*current[j], *desired[j]);
  }
  vpFeatureThetaU tu(vpFeatureThetaU::cdRc);
  vpThetaUVector tu_value(0.1, -0.2, 0.05);
  tu.buildFrom(tu_value);
  servo.addFeature(tu);

  const VecX s = scene.plant.pixels(scene.x0);
  MatX Js6(s.size(), 6);
  Js6.leftCols(3) = scene.plant.pointJacobian(scene.x0);
  for (Eigen::Index r = 0; r < Js6.rows(); ++r) {
    for (Eigen::Index c = 3; c < 6; ++c) Js6(r, c) = n(rng);
  }
  for (auto& f : current) f->buildFrom(s, Js6);
  const vpColVector v = servo.computeControlLaw();
  ASSERT_EQ(v.size(), 6u);

  MatX L(6, 6);
  VecX e(6);
  for (std::size_t j = 0; j < current.size(); ++j) {
    L.row(static_cast<Eigen::Index>(j)) = fromVp(current[j]->interaction());
    e(static_cast<Eigen::Index>(j)) = current[j]->error(*desired[j])[0];
  }
  L.bottomRows(3) = fromVp(tu.interaction());
  e.tail(3) = toEigen(tu.get_s());
  EXPECT_GT(L.block(0, 3, 3, 3).norm(), 0.0) << "rotational columns of our features are filled";
  EXPECT_LT((toEigen(servo.task().getError()) - e).cwiseAbs().maxCoeff(), kTol);
  const VecX v_ref = -kLambda * L.fullPivLu().solve(e);
  EXPECT_LT((toEigen(v) - v_ref).norm(), 1e-11 * std::max(1.0, v_ref.norm()));
}

TEST(VispServo, ConfigureSetsCurrentInteractionAndEyeInHandLaw) {
  vpServo task;
  DeformationServo::configure(task, 0.7);
  EXPECT_EQ(task.getServoType(), vpServo::EYEINHAND_L_cVe_eJe);
  EXPECT_EQ(task.interactionMatrixType, vpServo::CURRENT);
  EXPECT_EQ(fromVp(task.get_eJe()), MatX::Identity(6, 3));
  EXPECT_EQ(fromVp(task.get_cVe()), MatX::Identity(6, 6));
  EXPECT_EQ(fromVp(DeformationServo::endEffectorJacobian(ServoDof::kTwist)), MatX::Identity(6, 6));
  EXPECT_THROW(DeformationServo(0.0), std::invalid_argument);
  EXPECT_THROW(DeformationServo(std::nan("")), std::invalid_argument);
}

TEST(VispServo, DesiredInteractionTypeIsAClearErrorNotAZeroCommand) {
  // ViSP's default DESIRED type computes L from s*, which vpServo made by duplicate()+init():
  // no Jacobian there. The feature refuses instead of returning zero velocities.
  FeatureMarkerPoint p(0);
  p.buildFrom(330.0, 250.0);
  p.setPointJacobian(MatX::Identity(2, 3) * 600.0);
  vpServo task;
  task.setServo(vpServo::EYEINHAND_L_cVe_eJe);
  task.set_cVe(vpVelocityTwistMatrix());
  task.set_eJe(DeformationServo::endEffectorJacobian(ServoDof::kTranslation));
  task.setLambda(kLambda);
  task.addFeature(p);
  EXPECT_THROW(task.computeControlLaw(), vpFeatureException);
  task.setInteractionMatrixType(vpServo::CURRENT);
  task.set_cVe(vpVelocityTwistMatrix());  // vpServo marks both stale on every call
  task.set_eJe(DeformationServo::endEffectorJacobian(ServoDof::kTranslation));
  const vpColVector v = task.computeControlLaw();
  EXPECT_NEAR(v[0], -kLambda * 330.0 / 600.0, 1e-12);
  EXPECT_NEAR(v[1], -kLambda * 250.0 / 600.0, 1e-12);
  EXPECT_NEAR(v[2], 0.0, 1e-12);
}

}  // namespace
}  // namespace deformservo::visp
