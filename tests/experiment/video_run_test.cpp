// A whole run on video, as in Fig 8a: the beam under the dynamic law, rendered at the camera's
// frame rate from the scene's rig, the tracked features red and the targets green. The file
// reads back with one frame per frame due, and the overlay sits on the markers' pixels.

#include <algorithm>
#include <cmath>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/videoio.hpp>

#include <deformservo/camera/renderer.hpp>
#include <deformservo/camera/video_recorder.hpp>
#include <deformservo/estimation/registry.hpp>
#include <deformservo/model/analytic_scenes.hpp>
#include <deformservo/servo/analytic_servo_plant.hpp>
#include <deformservo/servo/paper_setups.hpp>

namespace deformservo {
namespace {

bool reddish(const cv::Vec3b& p) { return p[2] > 120 && p[2] > p[1] + 60 && p[2] > p[0] + 60; }
bool greenish(const cv::Vec3b& p) { return p[1] > 120 && p[1] > p[2] + 60 && p[1] > p[0] + 60; }

/// True when some pixel on the circle of radius r around (u, v) satisfies `colour`.
template <typename Pred>
bool ringHas(const cv::Mat& f, double u, double v, int r, Pred colour) {
  for (int a = 0; a < 360; a += 5) {
    const double th = a * 3.14159265358979323846 / 180.0;
    const int x = static_cast<int>(std::lround(u + r * std::cos(th)));
    const int y = static_cast<int>(std::lround(v + r * std::sin(th)));
    if (x >= 0 && y >= 0 && x < f.cols && y < f.rows && colour(f.at<cv::Vec3b>(y, x))) return true;
  }
  return false;
}

TEST(RunVideo, BeamRunIsRecordedWithFeaturesRedAndTargetsGreen) {
  const AnalyticScene scene = makeBeamScene();
  AnalyticServoPlant plant(scene.plant, scene.x0);
  auto estimator = makeEstimator("perspective", scene.plant.markerCount());
  FlowServoConfig cfg = paperFlowConfig(scene.features, LawKind::kDynamic);
  cfg.duration = 4.0;  // a shortened run: the video, not convergence, is under test
  FlowServoLoop loop(scene.features, scene.y_star, *estimator, cfg);

  RenderConfig rc;
  rc.frame_rate = 30.0;
  rc.supersampling = 2;  // sub-pixel accuracy is not under test
  MarkerRenderer renderer(pinholeCamera(scene.rig), rc);
  const std::string path = ::testing::TempDir() + "/beam_run.avi";
  VideoConfig vc;
  vc.frame_rate = rc.frame_rate;
  vc.style.thickness = 3;
  vc.style.circle_radius = 9;
  VideoRecorder video(path, cv::Size(scene.rig.width, scene.rig.height), vc);
  const VecX s_star = scene.plant.pixels(scene.x_target);
  const int k = scene.plant.markerCount();
  std::vector<Vec3> markers(static_cast<std::size_t>(k));
  cv::Mat image;
  VecX s_first;
  long tick = 0;
  const ServoResult res = loop.run(plant, [&](const TickRecord& r) {
    const double t = static_cast<double>(tick++) * cfg.dt;  // one clock over both phases
    if (!renderer.frameDue(t)) return;
    for (int i = 0; i < k; ++i) markers[static_cast<std::size_t>(i)] = scene.plant.point(i, r.x);
    renderer.render(markers, image);
    video.write(image, r.s, nullptr, s_star);
    if (s_first.size() == 0) s_first = r.s;
  });
  video.close();
  const long expected =
      static_cast<long>(std::floor(static_cast<double>(tick - 1) * cfg.dt * rc.frame_rate + 1e-9)) +
      1;
  EXPECT_EQ(video.frames(), expected);
  EXPECT_GT(res.ticks, 0);

  cv::VideoCapture cap(path);
  ASSERT_TRUE(cap.isOpened());
  cv::Mat frame;
  ASSERT_TRUE(cap.read(frame));
  int targets_seen = 0;
  for (int i = 0; i < k; ++i) {
    EXPECT_TRUE(ringHas(frame, s_first(2 * i), s_first(2 * i + 1), 9, reddish)) << "marker " << i;
    // Features are drawn over targets: a target is visible where no feature covers it.
    double nearest = 1e9;
    for (int j = 0; j < k; ++j) {
      nearest = std::min(nearest, (markerPixel(s_star, i) - markerPixel(s_first, j)).norm());
    }
    if (nearest < 2 * 9 + 6) continue;
    EXPECT_TRUE(ringHas(frame, s_star(2 * i), s_star(2 * i + 1), 9, greenish)) << "target " << i;
    ++targets_seen;
  }
  EXPECT_GE(targets_seen, 1) << "the beam's tip target lies apart from every feature";
  EXPECT_FALSE(ringHas(frame, 20, 20, 9, reddish)) << "a corner without overlay";
  long count = 1;
  while (cap.read(frame)) ++count;
  EXPECT_EQ(count, video.frames());
  std::remove(path.c_str());
}

}  // namespace
}  // namespace deformservo
