// The KLT tracker on images of the real scenes: the Bullet plant deforms the object along a slow
// path, the scene's camera rig renders the object's textured surface, the tool and the markers
// at 30 fps, and the tracked pixels are compared with the analytic projection of the simulated
// markers (issue 5's accuracy budget).

#include <cmath>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <deformservo/camera/renderer.hpp>
#include <deformservo/config/scene.hpp>
#include <deformservo/plant/soft_body_plant.hpp>
#include <deformservo/runner/builders.hpp>
#include <deformservo/tracking/klt_tracker.hpp>

#include "support/seeded.hpp"

namespace deformservo {
namespace {

class KltOnScenes : public ::testing::TestWithParam<std::string> {};

TEST_P(KltOnScenes, StaysWithinTheAccuracyBudgetWithoutDrift) {
  DS_SEEDED_RNG(rng);
  const config::SceneSpec scene =
      config::loadScene(std::string(DEFORMSERVO_SCENE_DIR) + "/" + GetParam() + ".yaml");
  for (double noise : {0.0, 2.0}) {  // grey levels
    plant::SoftBodyPlant plant(scene);
    RenderConfig rc;
    rc.noise_std = noise;
    rc.noise_seed = rng();
    rc.frame_rate = 30.0;
    MarkerRenderer renderer(pinholeCamera(scene.camera), rc);
    const int k = plant.markerCount();
    std::vector<Vec3> markers(static_cast<std::size_t>(k));
    std::vector<Facet> facets;
    auto grab = [&](cv::Mat& img) {
      for (int i = 0; i < k; ++i) markers[static_cast<std::size_t>(i)] = plant.marker(i);
      runner::sceneFacets(plant, facets);
      SceneView view;
      view.markers = &markers;
      view.facets = &facets;
      renderer.render(view, img);
    };
    cv::Mat img;
    grab(img);
    // Every marker sits on the drawn object: the ring around its disc is the object's surface
    // (lit, textured: well above the background), not the background.
    for (int i = 0; i < k; ++i) {
      const Vec2 c = renderer.truth().pixels[static_cast<std::size_t>(i)];
      const double r = renderer.truth().radii[static_cast<std::size_t>(i)];
      double sum = 0;
      int n_ring = 0;
      for (int v = static_cast<int>(c.y() - 3 * r); v <= static_cast<int>(c.y() + 3 * r); ++v) {
        for (int u = static_cast<int>(c.x() - 3 * r); u <= static_cast<int>(c.x() + 3 * r); ++u) {
          const double d = (Vec2(u, v) - c).norm();
          if (d < 1.5 * r + 2 || d > 3 * r) continue;
          sum += img.at<std::uint8_t>(v, u);
          ++n_ring;
        }
      }
      ASSERT_GT(n_ring, 0);
      EXPECT_GT(sum / n_ring, rc.background_level + 40)
          << "marker " << i << " is not on the object";
    }
    if (noise == 0.0) {
      const std::string png = ::testing::TempDir() + "deformservo_" + GetParam() + "_frame.png";
      cv::imwrite(png, img);
      std::printf("[  FRAME   ] %s\n", png.c_str());
    }
    KltTrackerConfig kc;  // approximate initial pixels, as an experiment file gives them
    std::normal_distribution<double> guess(0.0, 3.0);
    for (const Vec2& p : renderer.truth().pixels) {
      kc.initial_pixels.emplace_back(p.x() + guess(rng), p.y() + guess(rng));
    }
    KltTracker tracker(kc);
    MarkerMeasurement out;
    const Vec3 x0 = scene.x0();
    double sum2_first = 0, sum2_last = 0, sum2 = 0;
    long n = 0, n_first = 0, n_last = 0, invalid = 0;
    const long ticks = 2500;  // 10 s of a slow deformation, a few centimetres
    for (long t = 0; t <= ticks; ++t) {
      const double time = static_cast<double>(t) * plant.tick();
      if (t > 0) {
        plant.step(x0 + 0.02 * Vec3(std::sin(0.5 * time), std::sin(0.35 * time),
                                    0.5 * std::sin(0.6 * time)));
      }
      if (!renderer.frameDue(time)) continue;
      grab(img);
      TrackerFrame fr;
      fr.time = time;
      fr.image = &img;
      ASSERT_TRUE(tracker.track(fr, out));
      for (int i = 0; i < k; ++i) {
        if (!out.valid[static_cast<std::size_t>(i)]) {
          ++invalid;
          continue;
        }
        const double e2 =
            (out.s.segment<2>(2 * i) - renderer.truth().pixels[static_cast<std::size_t>(i)])
                .squaredNorm();
        sum2 += e2;
        ++n;
        if (t < ticks / 5) {
          sum2_first += e2;
          ++n_first;
        } else if (t > 4 * ticks / 5) {
          sum2_last += e2;
          ++n_last;
        }
      }
    }
    ASSERT_TRUE(plant.healthy());
    const double rms = std::sqrt(sum2 / static_cast<double>(n));
    const double rms_first = std::sqrt(sum2_first / static_cast<double>(n_first));
    const double rms_last = std::sqrt(sum2_last / static_cast<double>(n_last));
    std::printf(
        "[  STATS   ] %s noise %.0f: RMS %.4f px (first fifth %.4f, last fifth %.4f), "
        "%ld invalid\n",
        GetParam().c_str(), noise, rms, rms_first, rms_last, invalid);
    EXPECT_EQ(invalid, 0);
    EXPECT_LT(rms, noise > 0 ? 0.3 : 0.1);
    EXPECT_LT(rms_last, (noise > 0 ? 0.3 : 0.1)) << "no drift over the run";
  }
}

INSTANTIATE_TEST_SUITE_P(Scenes, KltOnScenes, ::testing::Values("beam", "foam", "point"),
                         [](const auto& scene_case) { return scene_case.param; });

}  // namespace
}  // namespace deformservo
