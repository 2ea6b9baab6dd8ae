// Features of section 6 (eqs 42, 63-66): values, analytic gradients against central
// differences, the degenerate configurations, and the stack.

#include <cmath>

#include <gtest/gtest.h>

#include <deformservo/features/feature.hpp>
#include <deformservo/features/registry.hpp>
#include <deformservo/servo/paper_setups.hpp>

#include "support/alloc_counter.hpp"
#include "support/numerical_gradient.hpp"
#include "support/seeded.hpp"

namespace deformservo {
namespace {

using testing::centralDifference;
using testing::relativeError;
constexpr double kPi = 3.14159265358979323846;

Vec2 randomPixel(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 640.0), v(0.0, 480.0);
  return Vec2(u(rng), v(rng));
}

TEST(WrapAngle, RangeIsHalfOpenAtMinusPi) {
  EXPECT_DOUBLE_EQ(wrapAngle(kPi), kPi);
  EXPECT_DOUBLE_EQ(wrapAngle(-kPi), kPi);
  EXPECT_NEAR(wrapAngle(3 * kPi), kPi, 1e-12);
  EXPECT_NEAR(wrapAngle(2 * kPi + 0.25), 0.25, 1e-12);
  EXPECT_NEAR(wrapAngle(-2 * kPi - 0.25), -0.25, 1e-12);
  DS_SEEDED_RNG(rng);
  std::uniform_real_distribution<double> a(-50.0, 50.0);
  for (int i = 0; i < 1000; ++i) {
    const double x = a(rng);
    const double w = wrapAngle(x);
    EXPECT_GT(w, -kPi);
    EXPECT_LE(w, kPi);
    EXPECT_NEAR(std::remainder(x - w, 2 * kPi), 0.0, 1e-9);
  }
}

TEST(LineAngle, MeasuresFromTheRightAxis) {
  const Vec2 a(100, 100);
  EXPECT_NEAR(lineAngle(a, Vec2(100, 200), AngleReference::kVertical), 0.0, 1e-15);
  EXPECT_NEAR(lineAngle(a, Vec2(200, 200), AngleReference::kVertical), kPi / 4, 1e-15);
  EXPECT_NEAR(lineAngle(a, Vec2(200, 100), AngleReference::kHorizontal), 0.0, 1e-15);
  EXPECT_NEAR(lineAngle(a, Vec2(200, 200), AngleReference::kHorizontal), kPi / 4, 1e-15);
  // The paper's atan(du/dv) equals it on the lower half plane (dv > 0).
  const Vec2 b(130, 170);
  EXPECT_NEAR(lineAngle(a, b, AngleReference::kVertical), std::atan(30.0 / 70.0), 1e-15);
  EXPECT_NEAR(lineAngle(a, b, AngleReference::kHorizontal), std::atan(70.0 / 30.0), 1e-15);
}

// Gradient of an angle function, comparing wrapped differences so that +-pi is no obstacle.
Eigen::MatrixXd angleCentralDifference(AngleReference ref, const Eigen::VectorXd& p) {
  auto f = [&](const Eigen::VectorXd& q) {
    return Eigen::VectorXd::Constant(1, lineAngle(q.head<2>(), q.tail<2>(), ref));
  };
  const double h = 1e-6;
  Eigen::MatrixXd J(1, 4);
  for (int j = 0; j < 4; ++j) {
    Eigen::VectorXd qp = p, qm = p;
    qp(j) += h;
    qm(j) -= h;
    J(0, j) = wrapAngle(f(qp)(0) - f(qm)(0)) / (2 * h);
  }
  return J;
}

TEST(LineAngle, GradientMatchesCentralDifferences) {
  DS_SEEDED_RNG(rng);
  std::normal_distribution<double> tiny(0.0, 1e-3);
  for (auto ref : {AngleReference::kVertical, AngleReference::kHorizontal}) {
    for (int i = 0; i < testing::testCases(300); ++i) {
      Vec2 a = randomPixel(rng), b = randomPixel(rng);
      if (i % 3 == 1) b = a + Vec2(tiny(rng), 80.0);   // near-vertical line
      if (i % 3 == 2) b = a + Vec2(-80.0, tiny(rng));  // near-horizontal, angle near +-pi
      Eigen::Matrix<double, 1, 4> g;
      lineAngle(a, b, ref, &g);
      Eigen::VectorXd p(4);
      p << a, b;
      EXPECT_LT(relativeError(g, angleCentralDifference(ref, p)), 1e-6)
          << "a = " << a.transpose() << " b = " << b.transpose();
    }
  }
}

TEST(LineAngle, CoincidentPointsGiveZeroNotNaN) {
  Eigen::Matrix<double, 1, 4> g;
  const Vec2 a(5, 5);
  EXPECT_EQ(lineAngle(a, a, AngleReference::kVertical, &g), 0.0);
  EXPECT_TRUE(g.isZero());
}

TEST(Curvature, EqualsEq63ThroughTheCircumcenter) {
  DS_SEEDED_RNG(rng);
  int checked = 0;
  for (int i = 0; i < testing::testCases(500); ++i) {
    const Vec2 s1 = randomPixel(rng), s2 = randomPixel(rng), s3 = randomPixel(rng);
    const auto pi = circumcenter(s1, s2, s3);
    if (!pi) continue;
    // The circumcenter is equidistant from the three points (eqs 64-65).
    const double R = (s1 - *pi).norm();
    ASSERT_NEAR((s2 - *pi).norm(), R, 1e-7 * R);
    ASSERT_NEAR((s3 - *pi).norm(), R, 1e-7 * R);
    const double eq63 = 0.5 * (s1 - s3).norm() / R;
    EXPECT_NEAR(curvature(s1, s2, s3, CurvatureSign::kUnsigned), eq63, 1e-9);
    ++checked;
  }
  EXPECT_GT(checked, 400);
}

TEST(Curvature, FlatIsZeroSemicircleIsOne) {
  EXPECT_NEAR(curvature(Vec2(0, 0), Vec2(50, 0), Vec2(100, 0), CurvatureSign::kUnsigned), 0.0,
              1e-15);
  // s2 on the circle with s1 s3 a diameter: right angle at s2.
  EXPECT_NEAR(curvature(Vec2(-50, 0), Vec2(0, 50), Vec2(50, 0), CurvatureSign::kUnsigned), 1.0,
              1e-12);
  const double signed_up =
      curvature(Vec2(-50, 0), Vec2(0, 50), Vec2(50, 0), CurvatureSign::kSigned);
  const double signed_down =
      curvature(Vec2(-50, 0), Vec2(0, -50), Vec2(50, 0), CurvatureSign::kSigned);
  EXPECT_NEAR(signed_up, -signed_down, 1e-15);
  EXPECT_NEAR(std::abs(signed_up), 1.0, 1e-12);
}

Eigen::VectorXd pack(const Vec2& a, const Vec2& b, const Vec2& c) {
  Eigen::VectorXd p(6);
  p << a, b, c;
  return p;
}

TEST(Curvature, GradientMatchesCentralDifferencesOnBothSides) {
  DS_SEEDED_RNG(rng);
  std::uniform_real_distribution<double> bow(-40.0, 40.0);
  for (auto sign : {CurvatureSign::kSigned, CurvatureSign::kUnsigned}) {
    for (int i = 0; i < testing::testCases(300); ++i) {
      // A bent line of three markers: bow < 0 and > 0 are the two sides of the flat kink.
      const Vec2 s1 = randomPixel(rng);
      const Vec2 dir = (randomPixel(rng) - s1).normalized();
      const Vec2 nrm(-dir.y(), dir.x());
      double b = bow(rng);
      if (std::abs(b) < 0.5) b = 0.5;
      const Vec2 s2 = s1 + 60.0 * dir + b * nrm;
      const Vec2 s3 = s1 + 120.0 * dir;
      Eigen::Matrix<double, 1, 6> g;
      curvature(s1, s2, s3, sign, &g);
      auto f = [&](const Eigen::VectorXd& p) {
        return Eigen::VectorXd::Constant(
            1, curvature(p.segment<2>(0), p.segment<2>(2), p.segment<2>(4), sign));
      };
      EXPECT_LT(relativeError(g, centralDifference(f, pack(s1, s2, s3), 1e-7)), 1e-5)
          << "bow " << b;
    }
  }
}

TEST(Curvature, NearCollinearIsFiniteAndTendsToZero) {
  const Vec2 s1(100, 100), s3(300, 200);
  const Vec2 mid = 0.5 * (s1 + s3);
  const Vec2 nrm = Vec2(-100, 200).normalized();
  double previous = 1.0;
  for (double offset : {1.0, 1e-2, 1e-4, 1e-8, 1e-12, 0.0}) {
    Eigen::Matrix<double, 1, 6> g;
    const double y = curvature(s1, mid + offset * nrm, s3, CurvatureSign::kUnsigned, &g);
    EXPECT_TRUE(std::isfinite(y));
    EXPECT_TRUE(g.allFinite());
    EXPECT_LE(y, previous);
    // sin of the bend is linear in the offset: 2 offset / half-length for small offsets.
    EXPECT_NEAR(y, 2.0 * offset / (s3 - mid).norm(), 1e-4 * offset + 1e-15);
    previous = y;
    // eq 64 has no circle here (B -> 0): the closed form is the limit.
    if (offset == 0.0) {
      EXPECT_FALSE(circumcenter(s1, mid, s3).has_value());
    }
  }
}

TEST(Curvature, AtTheKinkTheGradientIsTheOneSidedDerivativeOfThePlusSide) {
  const Vec2 s1(0, 0), s2(60, 0), s3(120, 0);
  Eigen::Matrix<double, 1, 6> g;
  EXPECT_EQ(curvature(s1, s2, s3, CurvatureSign::kUnsigned, &g), 0.0);
  Eigen::Matrix<double, 1, 6> gs;
  curvature(s1, s2, s3, CurvatureSign::kSigned, &gs);
  EXPECT_TRUE(g.isApprox(gs));
  // Moving s2 off the line, |y| grows at the rate |dy/dv2| of the reported gradient.
  const double h = 1e-6;
  const double up = curvature(s1, s2 + Vec2(0, h), s3, CurvatureSign::kUnsigned);
  EXPECT_NEAR(up / h, std::abs(g(3)), 1e-6);
}

TEST(Curvature, CoincidentMarkersGiveZeroNotNaN) {
  Eigen::Matrix<double, 1, 6> g;
  const Vec2 p(10, 10);
  EXPECT_EQ(curvature(p, p, Vec2(20, 20), CurvatureSign::kSigned, &g), 0.0);
  EXPECT_TRUE(g.isZero());
}

TEST(FeatureStack, Fig6aCurvatureAndAngleShareMarkers) {
  FeatureStack stack(3);
  stack.emplace<CurvatureFeature>(0, 1, 2, CurvatureSign::kSigned)
      .emplace<LineAngleFeature>(0, 2, AngleReference::kVertical);
  EXPECT_EQ(stack.dimension(), 2);
  EXPECT_FALSE(stack.isAngle(0));
  EXPECT_TRUE(stack.isAngle(1));
  VecX s(6);
  s << 300, 100, 330, 200, 320, 300;
  const VecX y = stack.value(s);
  EXPECT_DOUBLE_EQ(
      y(0), curvature(s.segment<2>(0), s.segment<2>(2), s.segment<2>(4), CurvatureSign::kSigned));
  EXPECT_DOUBLE_EQ(y(1), lineAngle(s.segment<2>(0), s.segment<2>(4), AngleReference::kVertical));
}

FeatureStack fig6bStack() {
  FeatureStack stack(6);
  stack.emplace<LineAngleFeature>(0, 1, AngleReference::kVertical)
      .emplace<LineAngleFeature>(2, 3, AngleReference::kVertical)
      .emplace<LineAngleFeature>(4, 5, AngleReference::kHorizontal);
  return stack;
}

FeatureStack mixedStack() {
  FeatureStack stack(6);
  stack.emplace<CurvatureFeature>(0, 1, 2, CurvatureSign::kUnsigned)
      .emplace<PointFeature>(3)
      .emplace<LineAngleFeature>(4, 1, AngleReference::kHorizontal)
      .emplace<CurvatureFeature>(5, 2, 0, CurvatureSign::kSigned);
  return stack;
}

TEST(FeatureStack, DydsMatchesCentralDifferences) {
  DS_SEEDED_RNG(rng);
  for (const FeatureStack& stack : {fig6bStack(), mixedStack()}) {
    for (int i = 0; i < testing::testCases(100); ++i) {
      VecX s(12);
      for (int m = 0; m < 6; ++m) s.segment<2>(2 * m) = randomPixel(rng);
      auto f = [&](const Eigen::VectorXd& q) { return stack.value(q); };
      Eigen::MatrixXd num = centralDifference(f, s, 1e-7);
      // Angle rows: wrap the central difference (an angle near +-pi jumps by 2 pi).
      const VecX y = stack.value(s);
      for (int r = 0; r < stack.dimension(); ++r) {
        if (!stack.isAngle(r)) continue;
        for (int j = 0; j < 12; ++j) {
          VecX sp = s, sm = s;
          const double h = 1e-7 * std::max(1.0, std::abs(s(j)));
          sp(j) += h;
          sm(j) -= h;
          num(r, j) = wrapAngle(stack.value(sp)(r) - stack.value(sm)(r)) / (2 * h);
        }
      }
      EXPECT_LT(relativeError(stack.dyds(s), num), 1e-5) << "y = " << y.transpose();
    }
  }
}

TEST(FeatureStack, SparseJacobianAndFlowEqualTheDenseProducts) {
  DS_SEEDED_RNG(rng);
  std::normal_distribution<double> n(0.0, 100.0);
  const FeatureStack stack = mixedStack();
  VecX s(12), sdot(12);
  for (int m = 0; m < 6; ++m) s.segment<2>(2 * m) = randomPixel(rng);
  for (int j = 0; j < 12; ++j) sdot(j) = n(rng);
  PointJacobian Js(12, 3);
  for (int r = 0; r < 12; ++r)
    for (int c = 0; c < 3; ++c) Js(r, c) = n(rng);
  VecX y(stack.dimension()), ydot(stack.dimension());
  DeformationJacobian J(stack.dimension(), 3);
  stack.evaluate(s, Js, y, J);
  stack.flow(s, sdot, ydot);
  const MatX dense = stack.dyds(s);
  EXPECT_LT(relativeError(J, dense * Js), 1e-13);
  EXPECT_LT(relativeError(ydot, dense * sdot), 1e-13);
  EXPECT_TRUE(y.isApprox(stack.value(s)));
}

TEST(FeatureStack, ErrorWrapsAnglesOnly) {
  FeatureStack stack(3);
  stack.emplace<LineAngleFeature>(0, 1, AngleReference::kVertical).emplace<PointFeature>(2);
  VecX y(3), ys(3), dy(3);
  y << kPi - 0.1, 700.0, 0.0;
  ys << -kPi + 0.1, 0.0, 0.0;
  stack.error(y, ys, dy);
  EXPECT_NEAR(dy(0), -0.2, 1e-12);  // across +-pi the short way round
  EXPECT_DOUBLE_EQ(dy(1), 700.0);   // pixels are never wrapped
}

TEST(FeatureStack, RejectsBadInputWithClearMessages) {
  FeatureStack stack(3);
  try {
    stack.emplace<LineAngleFeature>(0, 3, AngleReference::kVertical);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("angle(0,3,vertical) reads marker 3"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(LineAngleFeature(1, 1, AngleReference::kVertical), std::invalid_argument);
  EXPECT_THROW(CurvatureFeature(0, 1, 0, CurvatureSign::kSigned), std::invalid_argument);
  EXPECT_THROW(PointFeature(-1), std::invalid_argument);
  stack.emplace<PointFeature>(1);
  EXPECT_THROW(stack.value(VecX::Zero(4)), std::invalid_argument);
}

TEST(FeatureStack, CopiesAreDeep) {
  FeatureStack a = mixedStack();
  FeatureStack b = a;
  a = fig6bStack();
  EXPECT_EQ(b.dimension(), 5);
  EXPECT_EQ(a.dimension(), 3);
  EXPECT_EQ(b.feature(1).name(), "point(3)");
}

TEST(FeatureStack, EvaluateDoesNotAllocate) {
  if (!testing::allocationCountingAvailable()) GTEST_SKIP() << "allocation counting off";
  const FeatureStack stack = mixedStack();
  VecX s = VecX::LinSpaced(12, 10, 400), sdot = VecX::Ones(12), y(5), ydot(5), dy(5);
  PointJacobian Js = PointJacobian::Ones(12, 3);
  DeformationJacobian J(5, 3);
  const VecX ys = VecX::Zero(5);
  testing::AllocationCounter counter;
  stack.evaluate(s, Js, y, J);
  stack.flow(s, sdot, ydot);
  stack.error(y, ys, dy);
  EXPECT_EQ(counter.count(), 0);
}

// Every registered type, with every value of its options, builds the feature it names over the
// ids it is given, and its analytic dy/ds matches central differences: a new registration is
// checked like the shipped ones.
TEST(FeatureRegistry, EveryTypeBuildsWhatItNamesAndItsGradientIsRight) {
  DS_SEEDED_RNG(rng);
  for (const FeatureEntry& e : featureRegistry()) {
    SCOPED_TRACE(e.name);
    ASSERT_EQ(e.saturation.size(), static_cast<std::size_t>(e.dimension));
    for (double a : e.saturation) EXPECT_GT(a, 0.0);
    for (const FeatureOption& o : e.options) ASSERT_FALSE(o.values.empty()) << o.key;
    const std::vector<std::vector<std::string>> choices = e.optionChoices();
    std::size_t combinations = 1;
    for (const FeatureOption& o : e.options) combinations *= o.values.size();
    EXPECT_EQ(choices.size(), combinations);
    std::vector<int> ids;
    for (int m = 0; m < e.markers; ++m) ids.push_back(5 - 2 * m);  // distinct, not in order
    for (const auto& c : choices) {
      FeatureStack stack(6);
      stack.add(e.make(ids, c));
      const Feature& f = stack.feature(0);
      EXPECT_STREQ(f.type(), e.name.c_str());
      EXPECT_EQ(f.dimension(), e.dimension);
      EXPECT_EQ(f.markers(), ids);
      EXPECT_EQ(f.options(), c) << "options() must give back what built it";
      for (int i = 0; i < testing::testCases(20); ++i) {
        VecX s(12);
        for (int m = 0; m < 6; ++m) s.segment<2>(2 * m) = randomPixel(rng);
        auto y = [&](const Eigen::VectorXd& q) { return stack.value(q); };
        const Eigen::MatrixXd num = centralDifference(y, s, 1e-7);
        EXPECT_LT(relativeError(stack.dyds(s), num), 1e-5) << f.name();
      }
    }
    EXPECT_EQ(&findFeature(e.name), &e);
  }
  try {
    findFeature("torsion");
    ADD_FAILURE() << "an unknown type was found";
  } catch (const std::invalid_argument& x) {
    EXPECT_NE(std::string(x.what()).find("point, angle or curvature"), std::string::npos)
        << x.what();
  }
}

// Section 6.3: alpha = 0.25 for a curvature and 0.15 rad for an angle (Fig 6a's task), and
// [20, 20] px for the point of section 6.5.
TEST(FeatureRegistry, TheSaturationBoundsAreThePapers) {
  FeatureStack fig6a(3);
  fig6a.emplace<CurvatureFeature>(0, 1, 2, CurvatureSign::kSigned);
  fig6a.emplace<LineAngleFeature>(1, 2, AngleReference::kVertical);
  EXPECT_EQ(paperSaturationBounds(fig6a), Eigen::Vector2d(0.25, 0.15));
  FeatureStack point(1);
  point.emplace<PointFeature>(0);
  EXPECT_EQ(paperSaturationBounds(point), Eigen::Vector2d(20.0, 20.0));
}

}  // namespace
}  // namespace deformservo
