// Trackers against rendered sequences with known ground truth (the renderer's analytic pixels).

#include <algorithm>
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include <deformservo/camera/renderer.hpp>
#include <deformservo/tracking/factory.hpp>

#include "support/seeded.hpp"

namespace deformservo {
namespace {

constexpr double kPi = 3.14159265358979323846;

/// A moving marker layout seen by a fixed camera, standing in for the plant's scenes: markers
/// on a sheet 0.8 m in front of the camera that translates and bends smoothly.
struct Sequence {
  std::vector<Vec3> rest;   ///< marker positions at t = 0 (m, world)
  double amplitude = 0.02;  ///< m
  double period = 4.0;      ///< s
  std::vector<Vec3> at(double t) const {
    std::vector<Vec3> m = rest;
    const double w = 2 * kPi / period;
    for (Vec3& r : m) {
      r.x() += amplitude * std::sin(w * t);
      r.y() += 0.6 * amplitude * std::sin(0.7 * w * t + 0.3);
      r.z() += 0.05 * std::sin(w * t) * r.x() * 10.0 * amplitude;  // bending: depth varies
    }
    return m;
  }
};

std::vector<Vec3> beamMarkers() {  // Fig 6a: markers along a beam
  return {{-0.10, 0.0, 0}, {-0.03, 0.01, 0}, {0.04, 0.015, 0}, {0.10, 0.01, 0}};
}
std::vector<Vec3> sheetMarkers() {  // Fig 6b: six markers, three line pairs
  return {{-0.08, -0.06, 0}, {-0.08, 0.02, 0}, {0.0, -0.06, 0},
          {0.0, 0.02, 0},    {-0.06, 0.07, 0}, {0.06, 0.07, 0}};
}
std::vector<Vec3> pointMarker() { return {{0.02, -0.01, 0}}; }  // Fig 15

PinholeCamera testCamera() {
  return PinholeCamera({800, 800, 319.5, 239.5, 640, 480}, {},
                       CameraPose::lookAt(Vec3(0.01, 0.02, 0.8), Vec3::Zero(), Vec3::UnitY()));
}

const std::vector<Vec3> kOutline{
    {-0.16, -0.12, 0}, {0.16, -0.12, 0}, {0.16, 0.12, 0}, {-0.16, 0.12, 0}};

KltTrackerConfig kltFor(const std::vector<Vec2>& truth, std::mt19937_64& rng, double guess_error) {
  KltTrackerConfig c;
  std::normal_distribution<double> n(0.0, guess_error);
  for (const Vec2& p : truth) c.initial_pixels.emplace_back(p.x() + n(rng), p.y() + n(rng));
  return c;
}

struct RunStats {
  double rms = 0, worst = 0;
  long invalid = 0, samples = 0;
};

TEST(KltTracker, RmsErrorOnRenderedSequencesOfEveryScene) {
  DS_SEEDED_RNG(rng);
  struct Case {
    const char* name;
    std::vector<Vec3> markers;
  };
  for (const Case& sc :
       {Case{"beam", beamMarkers()}, Case{"sheet", sheetMarkers()}, Case{"point", pointMarker()}}) {
    for (double noise : {0.0, 2.0}) {  // 2 grey levels: the default sensor noise of the scenes
      RenderConfig rc;
      rc.noise_std = noise;
      rc.noise_seed = rng();
      MarkerRenderer renderer(testCamera(), rc);
      Sequence seq{sc.markers};
      cv::Mat img;
      const std::vector<Vec3> m0 = seq.at(0.0);
      SceneView view;
      view.markers = &m0;
      view.outline = &kOutline;
      renderer.render(view, img);
      KltTracker tracker(kltFor(renderer.truth().pixels, rng, 3.0));
      MarkerMeasurement out;
      RunStats st;
      double sum2 = 0;
      for (int f = 0; f < 300; ++f) {  // 10 s at 30 frames per second
        const double t = f / 30.0;
        const std::vector<Vec3> m = seq.at(t);
        view.markers = &m;
        renderer.render(view, img);
        TrackerFrame fr;
        fr.time = t;
        fr.image = &img;
        ASSERT_TRUE(tracker.track(fr, out));
        ASSERT_EQ(out.frame, f);
        for (int i = 0; i < tracker.markerCount(); ++i) {
          ++st.samples;
          if (!out.valid[static_cast<std::size_t>(i)]) {
            ++st.invalid;
            continue;
          }
          const double e =
              (out.s.segment<2>(2 * i) - renderer.truth().pixels[static_cast<std::size_t>(i)])
                  .norm();
          sum2 += e * e;
          st.worst = std::max(st.worst, e);
        }
      }
      st.rms = std::sqrt(sum2 / static_cast<double>(st.samples - st.invalid));
      std::printf("[  STATS   ] %s noise %.0f: RMS %.4f px, worst %.4f px, %ld of %ld invalid\n",
                  sc.name, noise, st.rms, st.worst, st.invalid, st.samples);
      EXPECT_EQ(st.invalid, 0) << sc.name;
      EXPECT_LT(st.rms, noise > 0 ? 0.3 : 0.1) << sc.name;
    }
  }
}

TEST(KltTracker, NoDriftOverALongRun) {
  DS_SEEDED_RNG(rng);
  RenderConfig rc;
  rc.noise_std = 2.0;
  rc.noise_seed = rng();
  MarkerRenderer renderer(testCamera(), rc);
  Sequence seq{sheetMarkers()};
  cv::Mat img;
  std::vector<Vec3> m = seq.at(0.0);
  SceneView view;
  view.markers = &m;
  view.outline = &kOutline;
  renderer.render(view, img);
  KltTracker tracker(kltFor(renderer.truth().pixels, rng, 3.0));
  MarkerMeasurement out;
  constexpr int kFrames = 1800;  // 60 s at 30 frames per second
  double first = 0, last = 0;
  for (int f = 0; f < kFrames; ++f) {
    m = seq.at(f / 30.0);
    renderer.render(view, img);
    TrackerFrame fr;
    fr.time = f / 30.0;
    fr.image = &img;
    tracker.track(fr, out);
    for (int i = 0; i < 6; ++i) {
      ASSERT_TRUE(out.valid[static_cast<std::size_t>(i)]);
      const double e2 =
          (out.s.segment<2>(2 * i) - renderer.truth().pixels[static_cast<std::size_t>(i)])
              .squaredNorm();
      if (f < 300) first += e2;
      if (f >= kFrames - 300) last += e2;
    }
  }
  first = std::sqrt(first / 1800.0);
  last = std::sqrt(last / 1800.0);
  std::printf("[  STATS   ] RMS first 10 s %.4f px, last 10 s %.4f px\n", first, last);
  EXPECT_LT(last, 0.3);
  EXPECT_LT(last, 2.0 * first + 0.01);
}

TEST(KltTracker, OccludedMarkerIsInvalidThenReacquiredWithItsId) {
  DS_SEEDED_RNG(rng);
  RenderConfig rc;
  rc.noise_std = 2.0;
  rc.noise_seed = rng();
  MarkerRenderer renderer(testCamera(), rc);
  Sequence seq{sheetMarkers()};
  cv::Mat img;
  std::vector<Vec3> m = seq.at(0.0);
  SceneView view;
  view.markers = &m;
  view.outline = &kOutline;
  renderer.render(view, img);
  KltTracker tracker(kltFor(renderer.truth().pixels, rng, 3.0));
  MarkerMask visible(6, 1);
  view.visible = &visible;
  MarkerMeasurement out;
  const int hidden = 3, from = 60, until = 80;  // hidden for 20 frames
  int reacquired_at = -1;
  for (int f = 0; f < 150; ++f) {
    m = seq.at(f / 30.0);
    visible[hidden] = (f >= from && f < until) ? 0 : 1;
    renderer.render(view, img);
    TrackerFrame fr;
    fr.time = f / 30.0;
    fr.image = &img;
    tracker.track(fr, out);
    for (int i = 0; i < 6; ++i) {
      if (i == hidden) continue;
      ASSERT_TRUE(out.valid[static_cast<std::size_t>(i)]) << "frame " << f << " marker " << i;
    }
    if (f >= from && f < until) {
      ASSERT_FALSE(out.valid[hidden]) << "frame " << f;
      ASSERT_TRUE(std::isnan(out.s(2 * hidden)));
    }
    if (f >= until && reacquired_at < 0 && out.valid[hidden]) reacquired_at = f;
    if (out.valid[hidden]) {
      ASSERT_LT((out.s.segment<2>(2 * hidden) - renderer.truth().pixels[hidden]).norm(), 0.5)
          << "frame " << f;
    }
  }
  ASSERT_GE(reacquired_at, until);
  EXPECT_LE(reacquired_at - until, 3);
}

TEST(KltTracker, MarkerLeavingTheImageIsInvalidNotFrozen) {
  RenderConfig rc;
  MarkerRenderer renderer(testCamera(), rc);
  cv::Mat img;
  std::vector<Vec3> m{{0.15, 0.0, 0}, {-0.1, 0.0, 0}};
  renderer.render(m, img);
  KltTrackerConfig kc;
  kc.initial_pixels = renderer.truth().pixels;
  KltTracker tracker(kc);
  MarkerMeasurement out;
  bool lost = false;
  for (int f = 0; f < 120 && !lost; ++f) {
    m[0].x() = 0.15 + 0.002 * f;  // 2 px per frame to the right, out of the image
    renderer.render(m, img);
    TrackerFrame fr;
    fr.image = &img;
    tracker.track(fr, out);
    ASSERT_TRUE(out.valid[1]);
    if (!out.valid[0]) {
      lost = true;
      EXPECT_GT(renderer.truth().pixels[0].x(), 639 - 2 * renderer.truth().radii[0] - 2);
    } else {
      ASSERT_LT((out.s.head<2>() - renderer.truth().pixels[0]).norm(), 0.3) << "frame " << f;
    }
  }
  EXPECT_TRUE(lost);
}

TEST(KltTracker, WrongInitialGuessIsAClearError) {
  MarkerRenderer renderer(testCamera(), RenderConfig{});
  cv::Mat img;
  const std::vector<Vec3> m = sheetMarkers();
  renderer.render(m, img);
  KltTrackerConfig kc;
  kc.initial_pixels = renderer.truth().pixels;
  kc.initial_pixels[4] += Vec2(150, 80);  // far from any marker
  KltTracker tracker(kc);
  TrackerFrame fr;
  fr.image = &img;
  MarkerMeasurement out;
  try {
    tracker.track(fr, out);
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("marker 4"), std::string::npos) << e.what();
  }
  KltTrackerConfig empty;
  EXPECT_THROW(KltTracker{empty}, std::invalid_argument);
}

TEST(KltTracker, CloseMarkersAreNotSwapped) {
  DS_SEEDED_RNG(rng);
  RenderConfig rc;
  rc.noise_std = 2.0;
  rc.noise_seed = rng();
  rc.marker_radius = 0.004;  // 4 px
  MarkerRenderer renderer(testCamera(), rc);
  cv::Mat img;
  // Two markers 12 mm apart (12 px, a 4 px gap between the blobs), moving together.
  Sequence seq{{{0.0, 0.0, 0}, {0.012, 0.0, 0}, {-0.05, 0.05, 0}}};
  std::vector<Vec3> m = seq.at(0);
  renderer.render(m, img);
  KltTrackerConfig kc;
  kc.initial_pixels = renderer.truth().pixels;
  // Each guess is off by 5 px towards the other marker: still nearer its own.
  kc.initial_pixels[0].x() += 5;
  kc.initial_pixels[1].x() -= 5;
  KltTracker tracker(kc);
  MarkerMeasurement out;
  for (int f = 0; f < 150; ++f) {
    m = seq.at(f / 30.0);
    renderer.render(m, img);
    TrackerFrame fr;
    fr.image = &img;
    tracker.track(fr, out);
    for (int i = 0; i < 2; ++i) {
      ASSERT_TRUE(out.valid[static_cast<std::size_t>(i)]) << "frame " << f;
      ASSERT_LT(
          (out.s.segment<2>(2 * i) - renderer.truth().pixels[static_cast<std::size_t>(i)]).norm(),
          0.3)
          << "frame " << f << " marker " << i;
    }
  }
}

TEST(IdealTracker, NoiseStatisticsMatchItsConfiguration) {
  DS_SEEDED_RNG(rng);
  IdealTrackerConfig c;
  c.noise_std = 0.25;
  c.seed = rng();
  IdealTracker tracker(3, c);
  const std::vector<Vec2> truth{{100.5, 200.25}, {300, 50}, {600.75, 470.5}};
  TrackerFrame fr;
  fr.truth = &truth;
  MarkerMeasurement out;
  double sum = 0, sum2 = 0;
  long n = 0;
  for (int f = 0; f < 20000; ++f) {
    fr.time = f * 0.033;
    ASSERT_TRUE(tracker.track(fr, out));
    for (int i = 0; i < 3; ++i)
      for (int a = 0; a < 2; ++a) {
        const double e = out.s(2 * i + a) - truth[static_cast<std::size_t>(i)](a);
        sum += e;
        sum2 += e * e;
        ++n;
      }
  }
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(mean, 0.0, 5 * 0.25 / std::sqrt(double(n)));
  EXPECT_NEAR(sd, 0.25, 0.01 * 0.25);
}

TEST(IdealTracker, DropoutsDelayOcclusionAndVisibility) {
  DS_SEEDED_RNG(rng);
  IdealTrackerConfig c;
  c.dropout_rate = 0.2;
  c.delay_frames = 3;
  c.seed = rng();
  c.width = 640;
  c.height = 480;
  c.occlusion = {3, 100 * 0.04, 50 * 0.04};  // marker 3 hidden over frames 100..149
  IdealTracker tracker(4, c);
  std::vector<Vec2> truth(4);
  const MarkerMask visible{1, 1, 0, 1};
  TrackerFrame fr;
  fr.truth = &truth;
  fr.truth_visible = &visible;
  MarkerMeasurement out;
  long dropped = 0, shown = 0;
  for (int f = 0; f < 5000; ++f) {
    truth[0] = Vec2(10.0 + 0.1 * f, 20.0);
    truth[1] = Vec2(-3.0, 20.0);  // outside the image
    truth[2] = Vec2(50, 50);      // not drawn
    truth[3] = Vec2(60.0 + 0.1 * f, 70.0);
    fr.time = f * 0.04;
    ASSERT_TRUE(tracker.track(fr, out)) << "frame " << f;
    ASSERT_TRUE(out.ready);
    // Before the delay has passed, the latest measurement is the initialisation's (frame 0),
    // which has every visible marker (no dropout on it).
    const int src = std::max(0, f - 3);
    ASSERT_EQ(out.frame, src);
    ASSERT_DOUBLE_EQ(out.time, src * 0.04);
    ASSERT_EQ(out.valid[1], 0);
    ASSERT_EQ(out.valid[2], 0);
    ASSERT_TRUE(std::isnan(out.s(4)));
    if (src == 0) {
      ASSERT_EQ(out.valid[0], 1);
      ASSERT_EQ(out.valid[3], 1);
    }
    if (src >= 100 && src < 150) {
      ASSERT_EQ(out.valid[3], 0) << "occluded at frame " << src;
    }
    if (out.valid[0]) {
      ++shown;
      ASSERT_DOUBLE_EQ(out.s(0), 10.0 + 0.1 * src);  // the delayed frame's pixel, no noise
    } else {
      ++dropped;
      ASSERT_TRUE(std::isnan(out.s(0)));
    }
  }
  const double rate = double(dropped) / double(dropped + shown);
  EXPECT_NEAR(rate, 0.2, 0.02);
  // Same seed, same sequence.
  tracker.reset();
  MarkerMeasurement again;
  IdealTracker twin(4, c);
  for (int f = 0; f < 50; ++f) {
    tracker.track(fr, out);
    twin.track(fr, again);
    ASSERT_EQ(out.valid, again.valid);
  }
  IdealTrackerConfig bad;
  bad.dropout_rate = 1.0;
  EXPECT_THROW(IdealTracker(1, bad), std::invalid_argument);
  bad = IdealTrackerConfig{};
  bad.occlusion = {1, 0.0, 1.0};
  EXPECT_THROW(IdealTracker(1, bad), std::invalid_argument) << "marker 1 of 1";
  bad.occlusion = {0, 0.0, -1.0};
  EXPECT_THROW(IdealTracker(1, bad), std::invalid_argument) << "negative duration";
  std::vector<Vec2> wrong(2);
  fr.truth = &wrong;
  EXPECT_THROW(tracker.track(fr, out), std::invalid_argument);
}

TEST(TrackerFactory, BothTrackersBehindOneInterface) {
  MarkerRenderer renderer(testCamera(), RenderConfig{});
  cv::Mat img;
  const std::vector<Vec3> m = sheetMarkers();
  renderer.render(m, img);
  TrackerSettings s;
  s.markers = 6;
  s.klt.initial_pixels = renderer.truth().pixels;
  TrackerFrame fr;
  fr.image = &img;
  fr.truth = &renderer.truth().pixels;
  for (const char* name : {"ideal", "klt"}) {
    s.kind = trackerKindFromString(name);
    EXPECT_STREQ(toString(s.kind), name);
    const std::unique_ptr<MarkerTracker> t = makeTracker(s);
    MarkerMeasurement out;
    ASSERT_TRUE(t->track(fr, out));
    ASSERT_EQ(t->markerCount(), 6);
    for (int i = 0; i < 6; ++i)
      EXPECT_LT(
          (out.s.segment<2>(2 * i) - renderer.truth().pixels[static_cast<std::size_t>(i)]).norm(),
          0.05);
  }
  try {
    trackerKindFromString("lk", "experiment.tracker");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("experiment.tracker"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("ideal or klt"), std::string::npos);
  }
  s.kind = TrackerKind::kKlt;
  s.markers = 5;
  EXPECT_THROW(makeTracker(s), std::invalid_argument);
}

}  // namespace
}  // namespace deformservo
