#include <Eigen/Dense>

#include <deformservo/core/check.hpp>
#include <deformservo/model/camera.hpp>

namespace deformservo {

PerspectiveCamera::PerspectiveCamera(const Mat34& M) : M_(M) {
  DS_REQUIRE(M.allFinite(), "PerspectiveCamera", "M has non-finite entries");
  Eigen::FullPivLU<Mat34> lu(M);
  DS_REQUIRE(lu.rank() == 3, "PerspectiveCamera", "M must have rank 3 (eq 8)");
}

PerspectiveCamera PerspectiveCamera::fromIntrinsics(double fx, double fy, double cx, double cy,
                                                    const Mat3& R_cw, const Vec3& t_cw) {
  DS_REQUIRE(fx > 0 && fy > 0, "PerspectiveCamera::fromIntrinsics",
             describe("focal lengths must be positive, got fx=", fx, " fy=", fy));
  Mat3 K;
  K << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  Mat34 Rt;
  Rt << R_cw, t_cw;
  return PerspectiveCamera(K * Rt);
}

PerspectiveCamera PerspectiveCamera::lookAt(double fx, double fy, double cx, double cy,
                                            const Vec3& eye, const Vec3& target, const Vec3& up) {
  const Vec3 zc = (target - eye).normalized();
  Vec3 xc = zc.cross(up);
  DS_REQUIRE(xc.norm() > 1e-9, "PerspectiveCamera::lookAt",
             "up is parallel to the viewing direction");
  xc.normalize();
  const Vec3 yc = zc.cross(xc);  // image v grows along -up
  Mat3 R_cw;
  R_cw.row(0) = xc.transpose();
  R_cw.row(1) = yc.transpose();
  R_cw.row(2) = zc.transpose();
  return fromIntrinsics(fx, fy, cx, cy, R_cw, -R_cw * eye);
}

Vec2 PerspectiveCamera::project(const Vec3& r) const { return (G() * r + b()) / depth(r); }

}  // namespace deformservo
