#include <cmath>

#include <deformservo/core/check.hpp>
#include <deformservo/model/analytic_plant.hpp>

namespace deformservo {

void AffineDeformation::validate() const {
  DS_REQUIRE(!C.empty(), "AffineDeformation", "needs at least one marker");
  DS_REQUIRE(C.size() == o.size(), "AffineDeformation",
             describe("C has ", C.size(), " matrices but o has ", o.size(), " vectors"));
  for (std::size_t i = 0; i < C.size(); ++i) {
    DS_REQUIRE(C[i].allFinite() && o[i].allFinite(), "AffineDeformation",
               describe("marker ", i, " has non-finite parameters"));
  }
}

AnalyticPlant::AnalyticPlant(AffineDeformation model, PerspectiveCamera camera)
    : model_(std::move(model)), camera_(std::move(camera)) {
  model_.validate();
}

double AnalyticPlant::depth(int i, const Vec3& x) const { return camera_.depth(point(i, x)); }

VecX AnalyticPlant::pixels(const Vec3& x) const {
  VecX s(2 * markerCount());
  pixels(x, s);
  return s;
}

void AnalyticPlant::pixels(const Vec3& x, Eigen::Ref<VecX> s) const {
  DS_REQUIRE(s.size() == 2 * markerCount(), "AnalyticPlant::pixels", "s must have 2k entries");
  for (int i = 0; i < markerCount(); ++i) s.segment<2>(2 * i) = camera_.project(point(i, x));
}

PointJacobian AnalyticPlant::depthIndependentJacobian(const Vec3& x) const {
  PointJacobian T(2 * markerCount(), kDof);
  const Mat23 G = camera_.G();
  const Vec3 g3 = camera_.g3();
  for (int i = 0; i < markerCount(); ++i) {
    const Vec2 s = camera_.project(point(i, x));
    T.block<2, 3>(2 * i, 0) = G * model_.C[i] - s * (g3.transpose() * model_.C[i]);
  }
  return T;
}

MatX AnalyticPlant::depthMatrix(const Vec3& x) const {
  MatX Z = MatX::Zero(2 * markerCount(), 2 * markerCount());
  for (int i = 0; i < markerCount(); ++i)
    Z.block<2, 2>(2 * i, 2 * i) = Mat2::Identity() * depth(i, x);
  return Z;
}

PointJacobian AnalyticPlant::pointJacobian(const Vec3& x) const {
  PointJacobian J = depthIndependentJacobian(x);
  for (int i = 0; i < markerCount(); ++i) J.block<2, 3>(2 * i, 0) /= depth(i, x);
  return J;
}

Mat34 AnalyticPlant::deformationProjection(int i) const {
  DS_REQUIRE(i >= 0 && i < markerCount(), "AnalyticPlant::deformationProjection",
             describe("marker ", i, " out of range [0, ", markerCount(), ")"));
  const Mat34& M = camera_.M();
  Mat34 L;
  L.block<3, 3>(0, 0) = M.block<3, 3>(0, 0) * model_.C[i];  // [G C_i; g3^T C_i]
  L.col(3) = M.block<3, 3>(0, 0) * model_.o[i] + M.col(3);  // [a_i; a_i] of eq 12
  return L;
}

double AnalyticPlant::thetaScale(int i, double a_fixed) const {
  const double a = deformationProjection(i)(2, 3);
  DS_REQUIRE(std::abs(a) > 1e-12, "AnalyticPlant::thetaScale",
             describe("marker ", i, " has a_i = 0: theta cannot be normalised"));
  return a_fixed / a;
}

VecX AnalyticPlant::trueTheta(double a_fixed) const {
  VecX theta(kParamsPerPoint * markerCount());
  for (int i = 0; i < markerCount(); ++i) {
    const Mat34 L = deformationProjection(i) * thetaScale(i, a_fixed);
    auto th = theta.segment<kParamsPerPoint>(kParamsPerPoint * i);
    th.segment<3>(0) = L.block<1, 3>(0, 0).transpose();
    th.segment<3>(3) = L.block<1, 3>(1, 0).transpose();
    th.segment<3>(6) = L.block<1, 3>(2, 0).transpose();
    th.segment<2>(9) = L.block<2, 1>(0, 3);
  }
  return theta;
}

}  // namespace deformservo
