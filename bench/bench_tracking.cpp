// Tracking time per 640 x 480 frame for k = 1, 6, 30 markers (issue 5; goal <= 0.3 ms for 6).

#include <cmath>
#include <vector>

#include <benchmark/benchmark.h>

#include <deformservo/camera/renderer.hpp>
#include <deformservo/tracking/klt_tracker.hpp>

namespace deformservo {
namespace {

std::vector<Vec3> grid(int k, double dx) {
  std::vector<Vec3> m;
  const int cols = k <= 1 ? 1 : (k <= 6 ? 3 : 6);
  const int rows = (k + cols - 1) / cols;
  for (int i = 0; i < k; ++i)
    m.emplace_back(-0.12 + 0.24 * (i % cols + 0.37) / cols + dx,
                   -0.08 + 0.16 * (i / cols + 0.41) / rows, 0.0);
  return m;
}

/// Frames of k markers moving 1 px per frame back and forth, with 2 grey levels of noise;
/// rendered before timing, tracked in the loop.
void BM_KltTrack(benchmark::State& state) {
  const int k = static_cast<int>(state.range(0));
  RenderConfig rc;
  rc.noise_std = 2.0;
  const CameraPose pose = CameraPose::lookAt(Vec3(0.05, 0.03, 0.8), Vec3::Zero(), Vec3::UnitY());
  MarkerRenderer renderer(PinholeCamera({800, 800, 319.5, 239.5, 640, 480}, {}, pose), rc);
  const std::vector<Vec3> outline{
      {-0.15, -0.1, 0}, {0.15, -0.1, 0}, {0.15, 0.1, 0}, {-0.15, 0.1, 0}};
  constexpr int kFrames = 32;
  std::vector<cv::Mat> frames(kFrames);
  std::vector<Vec2> first;
  for (int f = 0; f < kFrames; ++f) {
    const double dx = 0.001 * (f < kFrames / 2 ? f : kFrames - f);
    const std::vector<Vec3> m = grid(k, dx);
    SceneView view;
    view.markers = &m;
    view.outline = &outline;
    renderer.render(view, frames[static_cast<std::size_t>(f)]);
    if (f == 0) first = renderer.truth().pixels;
  }
  KltTrackerConfig kc;
  kc.initial_pixels = first;
  KltTracker tracker(kc);
  MarkerMeasurement out;
  TrackerFrame fr;
  fr.image = &frames[0];
  tracker.track(fr, out);  // initialisation is not part of the per-frame cost
  int f = 1;
  for (auto _ : state) {
    fr.image = &frames[static_cast<std::size_t>(f)];
    tracker.track(fr, out);
    benchmark::DoNotOptimize(out.s.data());
    f = (f + 1) % kFrames;
  }
  state.counters["markers"] = k;
}

/// The ideal tracker, for comparison.
void BM_IdealTrack(benchmark::State& state) {
  const int k = static_cast<int>(state.range(0));
  IdealTrackerConfig c;
  c.noise_std = 0.1;
  IdealTracker tracker(k, c);
  std::vector<Vec2> truth(static_cast<std::size_t>(k), Vec2(100, 100));
  TrackerFrame fr;
  fr.truth = &truth;
  MarkerMeasurement out;
  for (auto _ : state) {
    tracker.track(fr, out);
    benchmark::DoNotOptimize(out.s.data());
  }
}

BENCHMARK(BM_KltTrack)->Arg(1)->Arg(6)->Arg(30)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_IdealTrack)->Arg(1)->Arg(6)->Arg(30)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace deformservo

BENCHMARK_MAIN();
