// The simulated camera against independent truth: OpenCV's projectPoints for the lens model,
// intensity centroids of the rendered blobs for the renderer, sample statistics for the noise.

#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <deformservo/camera/overlay.hpp>
#include <deformservo/camera/renderer.hpp>

#include "support/seeded.hpp"

namespace deformservo {
namespace {

/// A webcam-like lens (Logitech C210 class, section 6.1).
Distortion webcamLens() {
  Distortion d;
  d.k1 = -0.21;
  d.k2 = 0.08;
  d.p1 = 1.2e-3;
  d.p2 = -6e-4;
  d.k3 = -0.01;
  return d;
}

CameraPose frontPose() {
  return CameraPose::lookAt(Vec3(0.9, 0.1, 0.6), Vec3(0.3, 0.0, 0.3), Vec3::UnitZ());
}

/// Intensity-weighted centroid of (reference - I) in a square window around `guess`.
Vec2 blobCentroid(const cv::Mat& img, const Vec2& guess, int half, double reference) {
  double sw = 0, su = 0, sv = 0;
  const int u0 = static_cast<int>(std::lround(guess.x())),
            v0 = static_cast<int>(std::lround(guess.y()));
  for (int v = std::max(0, v0 - half); v <= std::min(img.rows - 1, v0 + half); ++v)
    for (int u = std::max(0, u0 - half); u <= std::min(img.cols - 1, u0 + half); ++u) {
      const double w = reference - img.at<std::uint8_t>(v, u);
      sw += w;
      su += w * u;
      sv += w * v;
    }
  return Vec2(su / sw, sv / sw);
}

TEST(PinholeCamera, ProjectsLikeKRt) {
  DS_SEEDED_RNG(rng);
  const PinholeCamera cam({810, 790, 322.3, 241.7, 640, 480}, {}, frontPose());
  std::uniform_real_distribution<double> u(-0.2, 0.2);
  for (int c = 0; c < testing::testCases(100); ++c) {
    const Vec3 r(0.3 + u(rng), u(rng), 0.3 + u(rng));
    const Vec3 rc = frontPose().R_cw * r + frontPose().t_cw;
    Vec2 px;
    ASSERT_TRUE(cam.project(r, px));
    ASSERT_NEAR(px.x(), 810 * rc.x() / rc.z() + 322.3, 1e-9);
    ASSERT_NEAR(px.y(), 790 * rc.y() / rc.z() + 241.7, 1e-9);
    ASSERT_NEAR(cam.depth(r), rc.z(), 1e-12);
  }
  Vec2 px(1, 2);
  EXPECT_FALSE(cam.project(Vec3(2.0, 0.2, 0.8), px));  // behind the camera
  EXPECT_EQ(px, Vec2(1, 2));
}

TEST(PinholeCamera, DistortionMatchesOpenCvProjectPoints) {
  DS_SEEDED_RNG(rng);
  const CameraIntrinsics K{805, 795, 318.2, 243.9, 640, 480};
  const Distortion d = webcamLens();
  const PinholeCamera cam(K, d, frontPose());
  std::uniform_real_distribution<double> u(-0.25, 0.25);
  std::vector<cv::Point3d> pts;
  std::vector<Vec2> ours;
  for (int c = 0; c < testing::testCases(200); ++c) {
    const Vec3 r(0.3 + u(rng), u(rng), 0.3 + u(rng));
    Vec2 px;
    ASSERT_TRUE(cam.project(r, px));
    pts.emplace_back(r.x(), r.y(), r.z());
    ours.push_back(px);
  }
  cv::Mat R(3, 3, CV_64F), t(3, 1, CV_64F), rvec;
  for (int i = 0; i < 3; ++i) {
    t.at<double>(i) = frontPose().t_cw(i);
    for (int j = 0; j < 3; ++j) R.at<double>(i, j) = frontPose().R_cw(i, j);
  }
  cv::Rodrigues(R, rvec);
  const cv::Matx33d Km(K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1);
  const std::vector<double> dist{d.k1, d.k2, d.p1, d.p2, d.k3};
  std::vector<cv::Point2d> cvpx;
  cv::projectPoints(pts, rvec, t, Km, dist, cvpx);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    ASSERT_NEAR(ours[i].x(), cvpx[i].x, 1e-8);
    ASSERT_NEAR(ours[i].y(), cvpx[i].y, 1e-8);
  }
}

TEST(PinholeCamera, DistortionRoundTrip) {
  DS_SEEDED_RNG(rng);
  const PinholeCamera cam({800, 800, 319.5, 239.5, 640, 480}, webcamLens(), {});
  std::uniform_real_distribution<double> U(-0.5, 639.5), V(-0.5, 479.5);
  double worst = 0;
  for (int c = 0; c < testing::testCases(2000); ++c) {
    const Vec2 ideal(U(rng), V(rng));
    const Vec2 distorted = cam.distortPixel(ideal);
    worst = std::max(worst, (cam.undistortPixel(distorted) - ideal).norm());
    const Vec2 back = cam.distortPixel(cam.undistortPixel(ideal));
    worst = std::max(worst, (back - ideal).norm());
  }
  EXPECT_LT(worst, 1e-9);
  // And the model does distort: a corner moves by pixels.
  EXPECT_GT((cam.distortPixel(Vec2(0, 0)) - Vec2(0, 0)).norm(), 5.0);
}

TEST(PinholeCamera, RejectsInvalidParametersByName) {
  CameraIntrinsics K;
  K.fy = -1;
  try {
    PinholeCamera cam(K);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("CameraIntrinsics.fy"), std::string::npos);
  }
  K = {};
  K.width = 0;
  EXPECT_THROW(PinholeCamera{K}, std::invalid_argument);
  Distortion d;
  d.k2 = std::nan("");
  EXPECT_THROW(PinholeCamera({}, d), std::invalid_argument);
  CameraPose p;
  p.R_cw(0, 0) = 2;
  EXPECT_THROW(PinholeCamera({}, {}, p), std::invalid_argument);
}

struct CentroidCase {
  const char* name;
  Distortion lens;
  double noise_std;
  double tolerance;               ///< px
  double min_radius, max_radius;  ///< m, physical marker radii (1 m from the camera: 800 px/m)
};

class BlobCentroid : public ::testing::TestWithParam<CentroidCase> {};

TEST_P(BlobCentroid, LiesOnTheAnalyticProjection) {
  DS_SEEDED_RNG(rng);
  const CentroidCase& tc = GetParam();
  RenderConfig cfg;
  cfg.background_level = 200;
  cfg.marker_level = 30;
  cfg.noise_std = tc.noise_std;
  cfg.noise_seed = rng();
  // Camera on the z axis looking down -z at the origin: depth = 1 - z.
  const CameraPose pose = CameraPose::lookAt(Vec3(0, 0, 1), Vec3::Zero(), Vec3::UnitY());
  MarkerRenderer renderer(PinholeCamera({800, 800, 319.5, 239.5, 640, 480}, tc.lens, pose), cfg);
  std::uniform_real_distribution<double> xy(-0.25, 0.25), z(-0.6, 0.4),
      R(tc.min_radius, tc.max_radius);
  cv::Mat img;
  double worst = 0.0, sum2 = 0.0;
  int n = 0;
  for (int c = 0; c < testing::testCases(300); ++c) {
    std::vector<Vec3> markers{Vec3(xy(rng) * 0.8, xy(rng) * 0.6, z(rng))};
    const std::vector<double> radii{R(rng)};
    SceneView view;
    view.markers = &markers;
    view.radii = &radii;
    renderer.render(view, img);
    const Vec2 truth = renderer.truth().pixels[0];
    const double rpx = renderer.truth().radii[0];
    if (!renderer.camera().inImage(truth, rpx + 3)) continue;
    const Vec2 found = blobCentroid(img, truth, static_cast<int>(std::ceil(rpx)) + 3, 200.0);
    const double e = (found - truth).norm();
    worst = std::max(worst, e);
    sum2 += e * e;
    ++n;
    ASSERT_LT(e, tc.tolerance) << "marker at " << markers[0].transpose() << " radius " << rpx
                               << " px, truth " << truth.transpose();
  }
  ASSERT_GT(n, testing::testCases(300) / 2);
  std::printf("[  STATS   ] %s: %d blobs, centroid error RMS %.4f px, worst %.4f px\n", tc.name, n,
              std::sqrt(sum2 / n), worst);
}

INSTANTIATE_TEST_SUITE_P(
    Renderer, BlobCentroid,
    // Without noise, from sub-pixel to 13 px blobs; with noise, blobs of 3 px and more (a
    // tinier blob's centroid is dominated by the noise of its few pixels).
    ::testing::Values(CentroidCase{"pinhole", {}, 0.0, 0.1, 0.0005, 0.01},
                      CentroidCase{"webcam_lens", webcamLens(), 0.0, 0.1, 0.0005, 0.01},
                      CentroidCase{"noise_2_levels", {}, 2.0, 0.1, 0.006, 0.01}),
    [](const auto& param_info) { return std::string(param_info.param.name); });

TEST(Renderer, DiscCentroidIsUnbiasedAtEverySubpixelPhase) {
  // The tent-splatted disc's intensity centroid equals the centroid of its sub-samples; sweep
  // the phase finely for small radii, where plain area coverage would be biased.
  cv::Mat work(40, 40, CV_32FC1);
  double worst = 0.0;
  for (double r : {0.7, 1.3, 2.0, 3.7, 6.0}) {
    for (int a = 0; a < 16; ++a)
      for (int b = 0; b < 16; ++b) {
        const Vec2 c(19.0 + a / 16.0, 20.0 + b / 16.0 + 0.013);
        work.setTo(0.0);
        MarkerRenderer::drawDisc(work, c, r, 1.0, 16);
        double sw = 0, su = 0, sv = 0;
        for (int v = 0; v < work.rows; ++v)
          for (int u = 0; u < work.cols; ++u) {
            const double w = work.at<float>(v, u);
            sw += w;
            su += w * u;
            sv += w * v;
          }
        worst = std::max(worst, (Vec2(su / sw, sv / sw) - c).norm());
        ASSERT_NEAR(sw, 3.14159265358979 * r * r, 0.005 * r * r + 0.005) << "area at r " << r;
      }
  }
  EXPECT_LT(worst, 0.005);
  std::printf("[  STATS   ] disc centroid worst error over phases %.5f px\n", worst);
}

TEST(Renderer, BlobSizeFollowsDepth) {
  RenderConfig cfg;
  cfg.background_level = 220;
  cfg.marker_level = 20;
  cfg.marker_radius = 0.01;
  const CameraPose pose = CameraPose::lookAt(Vec3(0, 0, 1), Vec3::Zero(), Vec3::UnitY());
  MarkerRenderer renderer(PinholeCamera({800, 800, 319.5, 239.5, 640, 480}, {}, pose), cfg);
  cv::Mat img;
  for (double depth : {0.5, 1.0, 2.0}) {
    const std::vector<Vec3> m{Vec3(0.0, 0.0, 1.0 - depth)};
    renderer.render(m, img);
    const double expected_r = 0.01 * 800 / depth;
    EXPECT_NEAR(renderer.truth().radii[0], expected_r, 1e-12);
    const double dark = cv::sum(cv::Scalar(220) - img)[0] / 200.0;  // covered px
    EXPECT_NEAR(dark, 3.14159265358979 * expected_r * expected_r,
                0.02 * expected_r * expected_r + 1);
  }
}

TEST(Renderer, SilhouetteVisibilityAndTruth) {
  RenderConfig cfg;
  const CameraPose pose = CameraPose::lookAt(Vec3(0, 0, 1), Vec3::Zero(), Vec3::UnitY());
  MarkerRenderer renderer(PinholeCamera({800, 800, 319.5, 239.5, 640, 480}, {}, pose), cfg);
  const std::vector<Vec3> outline{{-0.1, -0.1, 0}, {0.1, -0.1, 0}, {0.1, 0.1, 0}, {-0.1, 0.1, 0}};
  const std::vector<Vec3> markers{{0.05, 0.0, 0}, {-0.05, 0.02, 0}, {0.0, 0.0, 2.0}};
  const MarkerMask visible{1, 0, 1};
  SceneView view;
  view.markers = &markers;
  view.outline = &outline;
  view.visible = &visible;
  cv::Mat img;
  renderer.render(view, img);
  ASSERT_EQ(img.type(), CV_8UC1);
  ASSERT_EQ(img.cols, 640);
  ASSERT_EQ(img.rows, 480);
  EXPECT_EQ(img.at<std::uint8_t>(5, 5), 60);  // background
  const RenderTruth& t = renderer.truth();
  // Marker 0 drawn dark on the object; marker 1 hidden: the object shows; marker 2 behind.
  const auto at = [&](const Vec2& p) {
    return img.at<std::uint8_t>(static_cast<int>(std::lround(p.y())),
                                static_cast<int>(std::lround(p.x())));
  };
  EXPECT_EQ(at(t.pixels[0]), 20);
  EXPECT_EQ(at(t.pixels[1]), 190);
  EXPECT_EQ(t.drawn, (MarkerMask{1, 0, 0}));
  EXPECT_TRUE(std::isnan(t.pixels[2].x()));
  // The silhouette square spans 0.2 m at 1 m: 160 px, centred.
  EXPECT_EQ(img.at<std::uint8_t>(240, 319 - 70), 190);
  EXPECT_EQ(img.at<std::uint8_t>(240, 319 - 90), 60);
  // Another pose gives the image of a camera built with that pose.
  const CameraPose other = CameraPose::lookAt(Vec3(0.1, 0.05, 0.9), Vec3::Zero(), Vec3::UnitY());
  cv::Mat a, b;
  renderer.render(view, other, a);
  MarkerRenderer direct(PinholeCamera({800, 800, 319.5, 239.5, 640, 480}, {}, other), cfg);
  direct.render(view, b);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a, img, cv::NORM_INF), 0.0);
  // Bad views are errors.
  const MarkerMask short_mask{1};
  view.visible = &short_mask;
  EXPECT_THROW(renderer.render(view, img), std::invalid_argument);
}

TEST(Renderer, NoiseStatisticsMatchTheConfiguration) {
  DS_SEEDED_RNG(rng);
  for (const auto& [mean, sd] : {std::pair{0.0, 2.0}, std::pair{1.5, 5.0}}) {
    RenderConfig cfg;
    cfg.background_level = 128;
    cfg.noise_mean = mean;
    cfg.noise_std = sd;
    cfg.noise_seed = rng();
    MarkerRenderer renderer(PinholeCamera{}, cfg);
    cv::Mat img;
    renderer.render(std::vector<Vec3>{}, img);
    cv::Scalar m, s;
    cv::meanStdDev(img, m, s);
    // 307200 samples: the mean is known to ~sd/554; rounding to 8 bits adds 1/12 of variance.
    EXPECT_NEAR(m[0], 128 + mean, 5 * sd / 554.0 + 1e-3);
    EXPECT_NEAR(s[0], std::sqrt(sd * sd + 1.0 / 12.0), 0.01 * sd);
    // Successive frames carry fresh noise; the same seed repeats the sequence.
    cv::Mat img2;
    renderer.render(std::vector<Vec3>{}, img2);
    EXPECT_GT(cv::norm(img, img2, cv::NORM_L1), 0.0);
    cv::Mat cimg;
    img.convertTo(cimg, CV_32F);
    cv::Mat cimg2;
    img2.convertTo(cimg2, CV_32F);
    const double corr = (cimg - m[0]).dot(cimg2 - m[0]) / (s[0] * s[0] * img.total());
    EXPECT_LT(std::abs(corr), 0.02);
    MarkerRenderer again(PinholeCamera{}, cfg);
    cv::Mat img3;
    again.render(std::vector<Vec3>{}, img3);
    EXPECT_EQ(cv::norm(img, img3, cv::NORM_INF), 0.0);
  }
}

TEST(FrameClock, SchedulesFramesAtTheConfiguredRate) {
  FrameClock clock(30.0);
  const double dt = 0.004;  // the paper's servo period
  int frames = 0;
  long last_tick = -1;
  for (long tick = 0; tick <= 2500; ++tick) {  // 10 s
    const double t = tick * dt;
    if (clock.due(t)) {
      ++frames;
      // Taken on the first tick at or after its nominal time.
      EXPECT_GE(t + 1e-12, clock.lastFrameTime());
      EXPECT_LT(t - clock.lastFrameTime(), dt);
      if (last_tick >= 0) {
        EXPECT_TRUE(tick - last_tick == 8 || tick - last_tick == 9) << tick - last_tick;
      }
      last_tick = tick;
    }
  }
  EXPECT_EQ(frames, 301);  // frames 0..300
  EXPECT_EQ(clock.lastFrame(), 300);
  EXPECT_FALSE(clock.due(10.0));
  // A jump drops the skipped frames.
  EXPECT_TRUE(clock.due(11.0));
  EXPECT_EQ(clock.lastFrame(), 330);
  EXPECT_NEAR(clock.nextFrameTime(), 331.0 / 30.0, 1e-12);
  clock.reset(0.5);
  EXPECT_FALSE(clock.due(0.49));
  EXPECT_TRUE(clock.due(0.5));
  EXPECT_THROW(FrameClock(0.0), std::invalid_argument);
}

TEST(Overlay, DrawsFeaturesRedAndTargetsGreen) {
  cv::Mat gray(120, 160, CV_8UC1, cv::Scalar(128)), bgr;
  toColor(gray, bgr);
  ASSERT_EQ(bgr.type(), CV_8UC3);
  VecX s(4), s_star(4);
  s << 40, 30, 120, 30;
  s_star << 40, 90, 120, 90;
  OverlayStyle style;
  style.circle_radius = 8;
  style.thickness = 2;
  style.lines = {{0, 1}};
  drawFeatureOverlay(bgr, s, nullptr, s_star, style);
  const auto px = [&](int u, int v) { return bgr.at<cv::Vec3b>(v, u); };
  // On the circles (radius 8 to the right of each centre) and at the lines' midpoints.
  EXPECT_EQ(px(48, 30), cv::Vec3b(0, 0, 255));
  EXPECT_EQ(px(80, 30), cv::Vec3b(0, 0, 255));
  EXPECT_EQ(px(48, 90), cv::Vec3b(0, 255, 0));
  EXPECT_EQ(px(80, 90), cv::Vec3b(0, 255, 0));
  // Circle centres and empty places keep the image.
  EXPECT_EQ(px(40, 26), cv::Vec3b(128, 128, 128));
  EXPECT_EQ(px(80, 60), cv::Vec3b(128, 128, 128));
  // An invalid marker and its line are not drawn.
  toColor(gray, bgr);
  const MarkerMask valid{1, 0};
  drawFeatureOverlay(bgr, s, &valid, VecX(), style);
  EXPECT_EQ(px(48, 30), cv::Vec3b(0, 0, 255));
  EXPECT_EQ(px(128, 30), cv::Vec3b(128, 128, 128));
  EXPECT_EQ(px(80, 30), cv::Vec3b(128, 128, 128));
  style.lines = {{0, 2}};
  EXPECT_THROW(drawFeatureOverlay(bgr, s, nullptr, s_star, style), std::invalid_argument);
  EXPECT_THROW(drawFeatureOverlay(gray, s, nullptr, s_star, OverlayStyle{}), std::invalid_argument);
}

}  // namespace
}  // namespace deformservo
