// The camera's projection agrees with ViSP's vpMeterPixelConversion (no distortion, ViSP's
// one-coefficient radial model, and its OpenCV-parameter variant with the full lens model).

#include <random>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <visp3/core/vpCameraParameters.h>
#include <visp3/core/vpMeterPixelConversion.h>
#include <visp3/core/vpPixelMeterConversion.h>

#include <deformservo/camera/pinhole_camera.hpp>

#include "support/seeded.hpp"

namespace deformservo {
namespace {

TEST(VispAgreement, PerspectiveWithoutDistortion) {
  DS_SEEDED_RNG(rng);
  const CameraIntrinsics K{812.5, 798.25, 321.7, 238.1, 640, 480};
  const CameraPose pose =
      CameraPose::lookAt(Vec3(0.8, -0.2, 0.7), Vec3(0.3, 0, 0.3), Vec3::UnitZ());
  const PinholeCamera cam(K, {}, pose);
  const vpCameraParameters vcam(K.fx, K.fy, K.cx, K.cy);
  std::uniform_real_distribution<double> u(-0.2, 0.2);
  for (int c = 0; c < testing::testCases(500); ++c) {
    const Vec3 r(0.3 + u(rng), u(rng), 0.3 + u(rng));
    const Vec3 rc = pose.R_cw * r + pose.t_cw;
    double vu, vv;
    vpMeterPixelConversion::convertPoint(vcam, rc.x() / rc.z(), rc.y() / rc.z(), vu, vv);
    Vec2 px;
    ASSERT_TRUE(cam.project(r, px));
    ASSERT_NEAR(px.x(), vu, 1e-9);
    ASSERT_NEAR(px.y(), vv, 1e-9);
    double x, y;
    vpPixelMeterConversion::convertPoint(vcam, px.x(), px.y(), x, y);
    ASSERT_NEAR(x, rc.x() / rc.z(), 1e-12);
    ASSERT_NEAR(y, rc.y() / rc.z(), 1e-12);
  }
}

TEST(VispAgreement, OneCoefficientRadialModel) {
  // ViSP's perspectiveProjWithDistortion: u = u0 + px x (1 + kud r^2), i.e. our k1 = kud.
  DS_SEEDED_RNG(rng);
  const CameraIntrinsics K{800, 805, 320.2, 240.9, 640, 480};
  Distortion d;
  d.k1 = -0.18;
  const PinholeCamera cam(K, d, {});
  const vpCameraParameters vcam(K.fx, K.fy, K.cx, K.cy, d.k1, 0.17);
  std::uniform_real_distribution<double> u(-0.45, 0.45);
  for (int c = 0; c < testing::testCases(500); ++c) {
    const Vec3 r(u(rng), 0.75 * u(rng), 1.0);
    double vu, vv;
    vpMeterPixelConversion::convertPoint(vcam, r.x(), r.y(), vu, vv);
    Vec2 px;
    ASSERT_TRUE(cam.project(r, px));
    ASSERT_NEAR(px.x(), vu, 1e-9);
    ASSERT_NEAR(px.y(), vv, 1e-9);
  }
}

TEST(VispAgreement, OpenCvLensModel) {
  DS_SEEDED_RNG(rng);
  const CameraIntrinsics K{790, 810, 318.9, 241.4, 640, 480};
  Distortion d;
  d.k1 = -0.21;
  d.k2 = 0.08;
  d.p1 = 1.2e-3;
  d.p2 = -6e-4;
  d.k3 = -0.01;
  const PinholeCamera cam(K, d, {});
  const cv::Mat Km = (cv::Mat_<double>(3, 3) << K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1);
  const cv::Mat D = (cv::Mat_<double>(1, 5) << d.k1, d.k2, d.p1, d.p2, d.k3);
  std::uniform_real_distribution<double> u(-0.45, 0.45);
  for (int c = 0; c < testing::testCases(500); ++c) {
    const Vec3 r(u(rng), 0.75 * u(rng), 1.0);
    double vu, vv;
    vpMeterPixelConversion::convertPoint(Km, D, r.x(), r.y(), vu, vv);
    Vec2 px;
    ASSERT_TRUE(cam.project(r, px));
    ASSERT_NEAR(px.x(), vu, 1e-8);
    ASSERT_NEAR(px.y(), vv, 1e-8);
  }
}

}  // namespace
}  // namespace deformservo
