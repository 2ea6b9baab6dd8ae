#include <algorithm>
#include <cmath>

#include <deformservo/features/geometry.hpp>

namespace deformservo {

namespace {
constexpr double kPi = 3.14159265358979323846;

double cross(const Vec2& a, const Vec2& b) { return a.x() * b.y() - a.y() * b.x(); }
}  // namespace

double wrapAngle(double a) {
  double r = std::remainder(a, 2.0 * kPi);  // [-pi, pi]
  if (r <= -kPi) r += 2.0 * kPi;
  return r;
}

double lineAngle(const Vec2& a, const Vec2& b, AngleReference ref,
                 Eigen::Matrix<double, 1, 4>* grad) {
  const double du = b.x() - a.x();
  const double dv = b.y() - a.y();
  const double r2 = du * du + dv * dv;
  if (!(r2 > 0.0)) {
    if (grad != nullptr) grad->setZero();
    return 0.0;
  }
  if (ref == AngleReference::kVertical) {
    if (grad != nullptr) *grad << -dv / r2, du / r2, dv / r2, -du / r2;
    return wrapAngle(std::atan2(du, dv));
  }
  if (grad != nullptr) *grad << dv / r2, -du / r2, -dv / r2, du / r2;
  return wrapAngle(std::atan2(dv, du));
}

std::optional<Vec2> circumcenter(const Vec2& s1, const Vec2& s2, const Vec2& s3) {
  const double B = s1.x() * (s2.y() - s3.y()) + s2.x() * (s3.y() - s1.y()) +
                   s3.x() * (s1.y() - s2.y());  // eq 65: twice the signed triangle area
  const double size2 =
      std::max({(s1 - s2).squaredNorm(), (s2 - s3).squaredNorm(), (s3 - s1).squaredNorm()});
  if (!(std::abs(B) > 1e-12 * size2)) return std::nullopt;
  Eigen::Matrix<double, 2, 3> A;
  A << s2.y() - s3.y(), s3.y() - s1.y(), s1.y() - s2.y(),  //
      s3.x() - s2.x(), s1.x() - s3.x(), s2.x() - s1.x();
  const Vec3 n(s1.squaredNorm(), s2.squaredNorm(), s3.squaredNorm());
  return Vec2(A * n / (2.0 * B));  // eq 64
}

double curvature(const Vec2& s1, const Vec2& s2, const Vec2& s3, CurvatureSign sign,
                 Eigen::Matrix<double, 1, 6>* grad) {
  const Vec2 u = s1 - s2;
  const Vec2 w = s3 - s2;
  const double nu = u.norm();
  const double nw = w.norm();
  const double scale = std::max({nu, nw, 1.0});
  if (!(nu > 1e-12 * scale) || !(nw > 1e-12 * scale)) {
    if (grad != nullptr) grad->setZero();
    return 0.0;  // coincident markers: no circle is defined
  }
  const double n = nu * nw;
  const double y = cross(u, w) / n;  // sin of the signed interior angle at s2 (law of sines)
  if (grad != nullptr) {
    const Vec2 dy_du = Vec2(w.y(), -w.x()) / n - y * u / (nu * nu);
    const Vec2 dy_dw = Vec2(-u.y(), u.x()) / n - y * w / (nw * nw);
    *grad << dy_du.transpose(), -(dy_du + dy_dw).transpose(), dy_dw.transpose();
    // |y| has a kink at the flat configuration; there we report the gradient of the + side.
    if (sign == CurvatureSign::kUnsigned && y < 0.0) *grad = -*grad;
  }
  return sign == CurvatureSign::kUnsigned ? std::abs(y) : y;
}

}  // namespace deformservo
