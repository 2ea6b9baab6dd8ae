// The ViSP features against the core (value, dy/ds, error wrapping) and against central
// differences on the analytic plant (interaction matrix = d y(s(x)) / dx), plus ViSP's contract:
// select helpers, duplicate/init, print, errors on misuse.

#include <cmath>
#include <iostream>
#include <memory>
#include <random>
#include <support/numerical_gradient.hpp>
#include <support/seeded.hpp>

#include <gtest/gtest.h>
#include <visp3/visual_features/vpFeatureException.h>
#include <visp3/vs/vpServo.h>

#include <deformservo/features/registry.hpp>
#include <deformservo/model/analytic_scenes.hpp>
#include <deformservo/visp/deformation_servo.hpp>
#include <deformservo/visp/features.hpp>

namespace deformservo::visp {
namespace {

constexpr double kPi = 3.14159265358979323846;

MatX fromVp(const vpMatrix& m) {
  MatX out(m.getRows(), m.getCols());
  for (unsigned int r = 0; r < m.getRows(); ++r) {
    for (unsigned int c = 0; c < m.getCols(); ++c) out(r, c) = m[r][c];
  }
  return out;
}

// Stacked values of ViSP features built from s and Js.
VecX stackedState(std::vector<std::unique_ptr<DeformationFeature>>& fs, const VecX& s,
                  const MatX& Js) {
  VecX y(0);
  for (auto& f : fs) {
    f->buildFrom(s, Js);
    const VecX yj = toEigen(f->get_s());
    VecX next(y.size() + yj.size());
    next << y, yj;
    y = next;
  }
  return y;
}

TEST(VispFeatures, ValueAndFeatureJacobianComeFromTheCoreOnEveryScene) {
  for (const char* name : {"beam", "foam", "point"}) {
    SCOPED_TRACE(name);
    const AnalyticScene scene = makeAnalyticScene(name);
    const VecX s = scene.plant.pixels(scene.x0);
    const MatX Js = scene.plant.pointJacobian(scene.x0);
    auto fs = makeVispFeatures(scene.features);
    ASSERT_EQ(static_cast<int>(fs.size()), scene.features.featureCount());
    EXPECT_EQ(stackedState(fs, s, Js), scene.features.value(s));  // bit-identical: same code

    const MatX dyds = scene.features.dyds(s);
    VecX y(scene.features.dimension());
    DeformationJacobian J(scene.features.dimension(), kDof);
    scene.features.evaluate(s, Js, y, J);
    for (int j = 0; j < scene.features.featureCount(); ++j) {
      const DeformationFeature& f = *fs[static_cast<std::size_t>(j)];
      const int r = scene.features.row(j);
      const int h = scene.features.feature(j).dimension();
      for (std::size_t m = 0; m < f.markers().size(); ++m) {
        EXPECT_EQ(MatX(f.featureJacobian().middleCols(2 * static_cast<Eigen::Index>(m), 2)),
                  MatX(dyds.block(r, 2 * f.markers()[m], h, 2)));
      }
      const MatX L = fromVp(fs[static_cast<std::size_t>(j)]->interaction());
      ASSERT_EQ(L.rows(), h);
      ASSERT_EQ(L.cols(), 6);
      EXPECT_LT(testing::relativeError(L.leftCols(3), J.middleRows(r, h)), 1e-14);
      EXPECT_EQ(L.rightCols(3), MatX::Zero(h, 3)) << "3-DOF Jacobian: columns 4-6 are zero";
    }
  }
}

// Every registered core type is a ViSP feature through the registry alone: its state and
// dy/ds are the core's, its name carries the type, the ids and the options, a duplicate is of
// the same kind, and error() refuses a feature with other options.
TEST(VispFeatures, EveryRegisteredTypeBecomesAVispFeature) {
  DS_SEEDED_RNG(rng);
  std::uniform_real_distribution<double> px(50.0, 600.0);
  std::normal_distribution<double> jac(0.0, 300.0);
  for (const FeatureEntry& e : featureRegistry()) {
    SCOPED_TRACE(e.name);
    const std::vector<std::vector<std::string>> choices = e.optionChoices();
    std::vector<int> ids;
    std::string expected = e.name + "(";
    for (int m = 0; m < e.markers; ++m) {
      ids.push_back(4 - m);
      expected += (m ? "," : "") + std::to_string(4 - m);
    }
    std::vector<std::unique_ptr<DeformationFeature>> made;
    for (const auto& c : choices) {
      std::string name = expected;
      for (const std::string& v : c) name += "," + v;
      name += ")";
      FeatureStack stack(5);
      stack.add(e.make(ids, c));
      auto fs = makeVispFeatures(stack);
      ASSERT_EQ(fs.size(), 1u);
      DeformationFeature& f = *fs[0];
      EXPECT_EQ(f.name(), name);
      VecX s(10);
      for (Eigen::Index i = 0; i < s.size(); ++i) s(i) = px(rng);
      MatX Js(10, 3);
      for (Eigen::Index i = 0; i < Js.size(); ++i) Js(i) = jac(rng);
      f.buildFrom(s, Js);
      EXPECT_EQ(toEigen(f.get_s()), stack.value(s));
      const MatX dyds = stack.dyds(s);
      for (int m = 0; m < e.markers; ++m) {
        EXPECT_EQ(MatX(f.featureJacobian().middleCols(2 * m, 2)),
                  MatX(dyds.middleCols(2 * ids[static_cast<std::size_t>(m)], 2)));
      }
      std::unique_ptr<DeformationFeature> d(f.duplicate());
      EXPECT_EQ(d->name(), name);
      EXPECT_NO_THROW(f.error(*d));
      ::testing::internal::CaptureStdout();
      f.print();
      const std::string out = ::testing::internal::GetCapturedStdout();
      EXPECT_EQ(out.rfind(name + ": ", 0), 0u) << out;
      EXPECT_EQ(out.find('(', name.size()), std::string::npos) << "row names without ids: " << out;
      made.push_back(std::move(fs[0]));
    }
    for (std::size_t i = 1; i < made.size(); ++i) {
      EXPECT_THROW(made[0]->error(*made[i]), vpFeatureException) << made[i]->name();
    }
  }
}

TEST(VispFeatures, InteractionMatrixIsTheDerivativeOfTheFeatureAlongTheEndEffectorMotion) {
  // Independent truth: central differences of x -> y(s(x)) on the exact plant, y being the
  // ViSP features' own state (get_s of features built from s(x)), with the exact point
  // Jacobian given to the features.
  for (const char* name : {"beam", "foam", "point"}) {
    SCOPED_TRACE(name);
    const AnalyticScene scene = makeAnalyticScene(name);
    auto fs = makeVispFeatures(scene.features);
    const Vec3 x = scene.x0 + Vec3(0.01, -0.02, 0.015);
    MatX L(0, 6);
    for (auto& f : fs) {
      f->buildFrom(scene.plant.pixels(x), scene.plant.pointJacobian(x));
      const MatX Lj = fromVp(f->interaction());
      MatX next(L.rows() + Lj.rows(), 6);
      next << L, Lj;
      L = next;
    }
    auto probes = makeVispFeatures(scene.features);
    const auto y_of_x = [&](const VecX& xx) {
      return stackedState(probes, scene.plant.pixels(Vec3(xx)), scene.plant.pointJacobian(x));
    };
    const MatX numeric = testing::centralDifference(y_of_x, VecX(x), 1e-7);
    EXPECT_LT(testing::relativeError(L.leftCols(3), numeric), 1e-6);
  }
}

TEST(VispFeatures, SixDofJacobianFillsAllSixColumns) {
  DS_SEEDED_RNG(rng);
  std::normal_distribution<double> n(0.0, 300.0);
  FeatureCurvature c(0, 1, 2);
  c.buildFrom(300, 100, 330, 200, 300, 300);
  MarkerJacobian Js(6, 6);
  for (Eigen::Index i = 0; i < Js.size(); ++i) Js(i) = n(rng);
  c.setPointJacobian(Js);
  const MatX L = fromVp(c.interaction());
  const MatX expected = MatX(c.featureJacobian()) * MatX(Js);
  EXPECT_LT(testing::relativeError(L, expected), 1e-15);
  EXPECT_GT(L.rightCols(3).norm(), 0.0);
}

TEST(VispFeatures, PointSelectsUAndVSeparately) {
  FeatureMarkerPoint p(0), p_star(0);
  p.buildFrom(330.0, 250.0);
  p_star.buildFrom(320.0, 240.5);
  Eigen::Matrix<double, 2, 3> Js;
  Js << 600, 10, 20, -5, 550, 30;
  p.setPointJacobian(Js);
  EXPECT_EQ(p.getDimension(FeatureMarkerPoint::selectU()), 1u);
  EXPECT_EQ(p.getDimension(FeatureMarkerPoint::selectV()), 1u);
  EXPECT_EQ(p.getDimension(), 2u);
  EXPECT_DOUBLE_EQ(p.error(p_star, FeatureMarkerPoint::selectU())[0], 10.0);
  EXPECT_DOUBLE_EQ(p.error(p_star, FeatureMarkerPoint::selectV())[0], 9.5);
  const MatX Lu = fromVp(p.interaction(FeatureMarkerPoint::selectU()));
  const MatX Lv = fromVp(p.interaction(FeatureMarkerPoint::selectV()));
  ASSERT_EQ(Lu.rows(), 1);
  EXPECT_EQ(Lu.leftCols(3), MatX(Js.row(0)));
  EXPECT_EQ(Lv.leftCols(3), MatX(Js.row(1)));
  EXPECT_EQ(FeatureLineAngle::selectAngle(), vpBasicFeature::FEATURE_LINE[0]);
  EXPECT_EQ(FeatureCurvature::selectCurvature(), vpBasicFeature::FEATURE_LINE[0]);
}

TEST(VispFeatures, ImagePointBuildIsRowColumnOfThePixel) {
  FeatureMarkerPoint a, b;
  a.buildFrom(vpImagePoint(250.0, 300.0));  // (i = v, j = u)
  b.buildFrom(300.0, 250.0);
  EXPECT_EQ(a.get_u(), 300.0);
  EXPECT_EQ(a.get_v(), 250.0);
  FeatureLineAngle l1, l2;
  l1.buildFrom(vpImagePoint(10, 20), vpImagePoint(110, 30));
  l2.buildFrom(20, 10, 30, 110);
  EXPECT_EQ(l1.get_angle(), l2.get_angle());
  EXPECT_NEAR(l1.get_angle(), std::atan2(10.0, 100.0), 1e-15);  // from the vertical axis
  FeatureCurvature c1, c2;
  c1.buildFrom(vpImagePoint(0, 0), vpImagePoint(50, 10), vpImagePoint(100, 0));
  c2.buildFrom(0, 0, 10, 50, 0, 100);
  EXPECT_EQ(c1.get_curvature(), c2.get_curvature());
}

TEST(VispFeatures, AngleErrorIsWrappedAcrossPlusMinusPi) {
  // Lines pointing almost straight up (angle near +-pi from the vertical axis), on either side.
  FeatureLineAngle a(0, 1), a_star(0, 1);
  const double eps = 0.1;
  a.buildFrom(0, 0, 100 * std::sin(kPi - eps), 100 * std::cos(kPi - eps));
  a_star.buildFrom(0, 0, 100 * std::sin(-kPi + eps), 100 * std::cos(-kPi + eps));
  EXPECT_NEAR(a.get_angle(), kPi - eps, 1e-12);
  EXPECT_NEAR(a_star.get_angle(), -kPi + eps, 1e-12);
  EXPECT_NEAR(a.error(a_star)[0], -2 * eps, 1e-12) << "the short way, not 2 pi - 0.2";
  EXPECT_NEAR(a_star.error(a)[0], 2 * eps, 1e-12);
  // Through vpServo: the task error is the wrapped one, so the command turns the short way.
  a.setPointJacobian(MatX::Identity(4, 3) * 600.0);
  DeformationServo servo(0.4);
  servo.addFeature(a, a_star);
  const vpColVector v = servo.computeControlLaw();
  EXPECT_NEAR(servo.task().getError()[0], -2 * eps, 1e-12);
  const VecX L = fromVp(a.interaction()).leftCols(3).transpose();
  EXPECT_NEAR(L.dot(toEigen(v)), 0.4 * 2 * eps, 1e-12) << "d theta/dt = -lambda e";
  // Curvature is not an angle: no wrapping even for a large difference.
  FeatureCurvature c, c_star;
  c.buildFrom(0, 0, 100, 100, 200, 0);
  c_star.buildFrom(0, 0, 100, -100, 200, 0);
  EXPECT_NEAR(c.error(c_star)[0], c.get_curvature() - c_star.get_curvature(), 1e-15);
  EXPECT_GT(std::abs(c.error(c_star)[0]), 1.5);
}

TEST(VispFeatures, ErrorRejectsADesiredFeatureOfAnotherKind) {
  FeatureLineAngle vertical(0, 1, AngleReference::kVertical);
  FeatureLineAngle horizontal(0, 1, AngleReference::kHorizontal);
  FeatureCurvature signed_c(0, 1, 2, CurvatureSign::kSigned);
  FeatureCurvature unsigned_c(0, 1, 2, CurvatureSign::kUnsigned);
  FeatureMarkerPoint p;
  EXPECT_THROW(vertical.error(horizontal), vpFeatureException);
  EXPECT_THROW(vertical.error(signed_c), vpFeatureException);
  EXPECT_THROW(signed_c.error(unsigned_c), vpFeatureException);
  EXPECT_THROW(p.error(vertical), vpFeatureException);
  EXPECT_NO_THROW(vertical.error(FeatureLineAngle(3, 4)));  // other markers, same kind
}

TEST(VispFeatures, MisuseGivesClearErrors) {
  FeatureLineAngle a(0, 2);
  try {
    a.interaction();
    FAIL() << "no pixels, no Jacobian";
  } catch (const vpFeatureException& e) {
    EXPECT_NE(std::string(e.what()).find("line_angle(0,2,vertical)"), std::string::npos)
        << e.what();
  }
  a.buildFrom(0, 0, 10, 100);
  try {
    a.interaction();
    FAIL() << "no Jacobian";
  } catch (const vpFeatureException& e) {
    EXPECT_NE(std::string(e.what()).find("CURRENT"), std::string::npos) << e.what();
  }
  EXPECT_THROW(a.setPointJacobian(MatX::Zero(4, 4)), vpFeatureException);
  EXPECT_THROW(a.setPointJacobian(MatX::Zero(6, 3)), vpFeatureException);
  MatX bad = MatX::Zero(4, 3);
  bad(1, 1) = std::nan("");
  EXPECT_THROW(a.setPointJacobian(bad), vpFeatureException);
  EXPECT_THROW(a.buildFrom(VecX::Zero(4)), vpFeatureException) << "marker 2 is outside 2 markers";
  EXPECT_THROW(a.buildFrom(VecX::Zero(6), MatX::Zero(4, 3)), vpFeatureException);
  EXPECT_THROW(a.buildFrom(std::nan(""), 0, 1, 1), vpFeatureException);
  EXPECT_THROW(FeatureLineAngle(1, 1), vpFeatureException);
  EXPECT_THROW(FeatureCurvature(0, -1, 2), vpFeatureException);
}

TEST(VispFeatures, DuplicateKeepsTheKindAndInitZeroesTheState) {
  FeatureLineAngle a(1, 3, AngleReference::kHorizontal);
  a.buildFrom(10, 20, 110, 70);
  a.setPointJacobian(MatX::Constant(4, 3, 2.0));
  std::unique_ptr<DeformationFeature> d(a.duplicate());
  ASSERT_NE(dynamic_cast<FeatureLineAngle*>(d.get()), nullptr);
  EXPECT_EQ(d->name(), "line_angle(1,3,horizontal)");
  EXPECT_EQ(d->get_s()[0], a.get_angle());
  EXPECT_EQ(fromVp(d->interaction()), fromVp(a.interaction()));
  a.buildFrom(0, 0, 0, 100);  // the copy is independent
  EXPECT_NE(d->get_s()[0], a.get_angle());

  d->init();
  EXPECT_EQ(d->getDimension(), 1u);
  EXPECT_EQ(d->get_s()[0], 0.0);
  EXPECT_EQ(d->name(), "line_angle(1,3,horizontal)");
  EXPECT_THROW(d->interaction(), vpFeatureException) << "init() forgets the Jacobian";
  EXPECT_NO_THROW(a.error(*d));
}

TEST(VispFeatures, VpServoMakesAZeroDesiredFeatureByDuplicateAndInit) {
  // vpServo::addFeature(s) duplicates s, calls init() on the copy and owns it (kill() deletes
  // it; the sanitizer build checks that nothing leaks).
  FeatureMarkerPoint p(0);
  FeatureLineAngle a(0, 1, AngleReference::kVertical);
  FeatureCurvature c(0, 1, 2);
  p.buildFrom(330.0, 250.0);
  a.buildFrom(300, 100, 200, 300);
  c.buildFrom(300, 100, 330, 200, 300, 300);
  p.setPointJacobian(MatX::Identity(2, 3) * 600.0);
  a.setPointJacobian(MatX::Identity(4, 3) * 600.0);
  c.setPointJacobian(MatX::Identity(6, 3) * 600.0);
  DeformationServo servo(0.4);
  servo.addFeature(p);
  servo.addFeature(a);
  servo.addFeature(c);
  servo.computeControlLaw();
  const vpColVector e = servo.task().getError();
  ASSERT_EQ(e.size(), 4u);
  EXPECT_EQ(e[0], 330.0);
  EXPECT_EQ(e[1], 250.0);
  EXPECT_EQ(e[2], a.get_angle());
  EXPECT_EQ(e[3], c.get_curvature());
  for (vpBasicFeature* d : servo.task().desiredFeatureList) {
    EXPECT_EQ(d->getDeallocate(), vpBasicFeature::vpServo);
    // A duplicate of a feature vpServo owns is the caller's (kill() must not delete it).
    std::unique_ptr<vpBasicFeature> copy(d->duplicate());
    EXPECT_EQ(copy->getDeallocate(), vpBasicFeature::user);
  }
  servo.task().kill();
}

TEST(VispFeatures, PrintNamesTheFeatureAndItsValue) {
  FeatureMarkerPoint p(4);
  p.buildFrom(321.5, 200.25);
  ::testing::internal::CaptureStdout();
  p.print();
  p.print(FeatureMarkerPoint::selectV());
  std::string out = ::testing::internal::GetCapturedStdout();
  EXPECT_EQ(out, "marker_point(4): u=321.5 v=200.25\nmarker_point(4): v=200.25\n");

  FeatureLineAngle a(0, 2, AngleReference::kHorizontal);
  a.buildFrom(0, 0, 100, 100);
  FeatureCurvature c(3, 4, 5, CurvatureSign::kUnsigned);
  c.buildFrom(0, 0, 100, 100, 200, 0);
  ::testing::internal::CaptureStdout();
  a.print();
  c.print(FeatureCurvature::selectCurvature());
  out = ::testing::internal::GetCapturedStdout();
  EXPECT_EQ(out,
            "line_angle(0,2,horizontal): theta=0.785398\n"
            "curvature(3,4,5,unsigned): c=1\n");

  // vpServo's own print lists the features through print(select).
  DeformationServo servo(0.4);
  servo.addFeature(p, FeatureMarkerPoint::selectU());
  servo.addFeature(a);
  ::testing::internal::CaptureStdout();
  servo.task().print(vpServo::FEATURE_CURRENT, std::cout);
  out = ::testing::internal::GetCapturedStdout();
  EXPECT_NE(out.find("marker_point(4): u=321.5\n"), std::string::npos) << out;
  EXPECT_NE(out.find("line_angle(0,2,horizontal): theta=0.785398\n"), std::string::npos) << out;
}

}  // namespace
}  // namespace deformservo::visp
