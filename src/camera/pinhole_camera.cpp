#include <cmath>

#include <Eigen/Geometry>
#include <Eigen/LU>

#include <deformservo/camera/pinhole_camera.hpp>
#include <deformservo/core/check.hpp>

namespace deformservo {

void CameraIntrinsics::validate() const {
  DS_REQUIRE(std::isfinite(fx) && fx > 0, "CameraIntrinsics.fx", describe("must be > 0, got ", fx));
  DS_REQUIRE(std::isfinite(fy) && fy > 0, "CameraIntrinsics.fy", describe("must be > 0, got ", fy));
  DS_REQUIRE(std::isfinite(cx), "CameraIntrinsics.cx", "must be finite");
  DS_REQUIRE(std::isfinite(cy), "CameraIntrinsics.cy", "must be finite");
  DS_REQUIRE(width > 0 && width <= 16384, "CameraIntrinsics.width",
             describe("must be in 1..16384, got ", width));
  DS_REQUIRE(height > 0 && height <= 16384, "CameraIntrinsics.height",
             describe("must be in 1..16384, got ", height));
}

void Distortion::validate() const {
  DS_REQUIRE(std::isfinite(k1) && std::isfinite(k2) && std::isfinite(p1) && std::isfinite(p2) &&
                 std::isfinite(k3),
             "Distortion", "k1, k2, p1, p2, k3 must be finite");
}

CameraPose CameraPose::lookAt(const Vec3& eye, const Vec3& target, const Vec3& up) {
  const Vec3 zc = (target - eye).normalized();
  Vec3 xc = zc.cross(up);
  DS_REQUIRE(xc.norm() > 1e-9, "CameraPose::lookAt", "up is parallel to the viewing direction");
  xc.normalize();
  const Vec3 yc = zc.cross(xc);
  CameraPose p;
  p.R_cw.row(0) = xc.transpose();
  p.R_cw.row(1) = yc.transpose();
  p.R_cw.row(2) = zc.transpose();
  p.t_cw = -p.R_cw * eye;
  return p;
}

void CameraPose::validate() const {
  DS_REQUIRE(R_cw.allFinite() && t_cw.allFinite(), "CameraPose", "R_cw and t_cw must be finite");
  DS_REQUIRE((R_cw * R_cw.transpose() - Mat3::Identity()).norm() < 1e-6 && R_cw.determinant() > 0,
             "CameraPose.R_cw", "must be a rotation matrix");
}

namespace {
PerspectiveCamera makePerspective(const CameraIntrinsics& K, const CameraPose& p) {
  K.validate();
  p.validate();
  return PerspectiveCamera::fromIntrinsics(K.fx, K.fy, K.cx, K.cy, p.R_cw, p.t_cw);
}
}  // namespace

PinholeCamera::PinholeCamera(CameraIntrinsics intrinsics, Distortion distortion, CameraPose pose)
    : K_(intrinsics), dist_(distortion), pose_(pose), persp_(makePerspective(K_, pose_)) {
  dist_.validate();
}

PinholeCamera PinholeCamera::withPose(const CameraPose& pose) const {
  return PinholeCamera(K_, dist_, pose);
}

bool PinholeCamera::project(const Vec3& r, Vec2& pixel, double min_depth) const {
  const double z = depth(r);
  if (!(z > min_depth)) return false;
  const Vec2 ideal = persp_.project(r);
  pixel = dist_.isZero() ? ideal : distortPixel(ideal);
  return true;
}

double PinholeCamera::radiusInPixels(double radius, double z) const {
  return radius * std::sqrt(K_.fx * K_.fy) / z;
}

bool PinholeCamera::inImage(const Vec2& px, double margin) const {
  return px.x() >= -0.5 + margin && px.y() >= -0.5 + margin && px.x() <= K_.width - 0.5 - margin &&
         px.y() <= K_.height - 0.5 - margin;
}

Vec2 PinholeCamera::distortNormalized(const Vec2& xn) const {
  const double x = xn.x(), y = xn.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (dist_.k1 + r2 * (dist_.k2 + r2 * dist_.k3));
  return Vec2(x * radial + 2.0 * dist_.p1 * x * y + dist_.p2 * (r2 + 2.0 * x * x),
              y * radial + dist_.p1 * (r2 + 2.0 * y * y) + 2.0 * dist_.p2 * x * y);
}

Vec2 PinholeCamera::undistortNormalized(const Vec2& xd) const {
  if (dist_.isZero()) return xd;
  Vec2 x = xd;
  for (int it = 0; it < 20; ++it) {  // fixed point, as cv::undistortPoints
    const double r2 = x.squaredNorm();
    const double radial = 1.0 + r2 * (dist_.k1 + r2 * (dist_.k2 + r2 * dist_.k3));
    const Vec2 tangential(2.0 * dist_.p1 * x.x() * x.y() + dist_.p2 * (r2 + 2.0 * x.x() * x.x()),
                          dist_.p1 * (r2 + 2.0 * x.y() * x.y()) + 2.0 * dist_.p2 * x.x() * x.y());
    x = (xd - tangential) / radial;
  }
  for (int it = 0; it < 3; ++it) {  // Newton with a central-difference Jacobian
    const Vec2 e = distortNormalized(x) - xd;
    if (e.norm() < 1e-15) break;
    Mat2 J;
    const double h = 1e-7;
    for (int j = 0; j < 2; ++j) {
      Vec2 d = Vec2::Zero();
      d(j) = h;
      J.col(j) = (distortNormalized(x + d) - distortNormalized(x - d)) / (2.0 * h);
    }
    x -= J.inverse() * e;
  }
  return x;
}

Vec2 PinholeCamera::distortPixel(const Vec2& ideal) const {
  const Vec2 xn((ideal.x() - K_.cx) / K_.fx, (ideal.y() - K_.cy) / K_.fy);
  const Vec2 xd = distortNormalized(xn);
  return Vec2(K_.fx * xd.x() + K_.cx, K_.fy * xd.y() + K_.cy);
}

Vec2 PinholeCamera::undistortPixel(const Vec2& distorted) const {
  const Vec2 xd((distorted.x() - K_.cx) / K_.fx, (distorted.y() - K_.cy) / K_.fy);
  const Vec2 xn = undistortNormalized(xd);
  return Vec2(K_.fx * xn.x() + K_.cx, K_.fy * xn.y() + K_.cy);
}

PinholeCamera pinholeCamera(const CameraRig& rig, bool with_distortion) {
  Distortion d;
  if (with_distortion && rig.distortion.size() == 5) {
    d = {rig.distortion[0], rig.distortion[1], rig.distortion[2], rig.distortion[3],
         rig.distortion[4]};
  }
  return PinholeCamera({rig.fx, rig.fy, rig.cx, rig.cy, rig.width, rig.height}, d,
                       CameraPose::lookAt(rig.eye, rig.target, rig.up));
}

}  // namespace deformservo
