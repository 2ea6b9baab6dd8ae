// Rendering time per 640 x 480 frame for k = 1, 6, 30 markers (issue 4's camera).

#include <vector>

#include <benchmark/benchmark.h>

#include <deformservo/camera/renderer.hpp>

namespace deformservo {
namespace {

/// k markers of 6 mm on a 0.3 x 0.2 m sheet 0.8 m in front of the camera (about 6 px each).
std::vector<Vec3> sheetMarkers(int k) {
  std::vector<Vec3> m;
  const int cols = k <= 1 ? 1 : (k <= 6 ? 3 : 6);
  for (int i = 0; i < k; ++i) {
    const int r = i / cols, c = i % cols;
    m.emplace_back(-0.12 + 0.24 * (c + 0.37) / cols,
                   -0.08 + 0.16 * (r + 0.41) / ((k + cols - 1) / cols), 0.0);
  }
  return m;
}

void renderFrame(benchmark::State& state, bool noise, bool silhouette) {
  const int k = static_cast<int>(state.range(0));
  RenderConfig cfg;
  cfg.noise_std = noise ? 2.0 : 0.0;
  const CameraPose pose = CameraPose::lookAt(Vec3(0.05, 0.03, 0.8), Vec3::Zero(), Vec3::UnitY());
  MarkerRenderer renderer(PinholeCamera({800, 800, 319.5, 239.5, 640, 480}, {}, pose), cfg);
  const std::vector<Vec3> markers = sheetMarkers(k);
  const std::vector<Vec3> outline{
      {-0.15, -0.1, 0}, {0.15, -0.1, 0}, {0.15, 0.1, 0}, {0.02, 0.12, 0}, {-0.15, 0.1, 0}};
  SceneView view;
  view.markers = &markers;
  view.outline = silhouette ? &outline : nullptr;
  cv::Mat image;
  for (auto _ : state) {
    renderer.render(view, image);
    benchmark::DoNotOptimize(image.data);
    benchmark::ClobberMemory();
  }
  state.counters["markers"] = k;
}

void BM_RenderMarkersOnly(benchmark::State& s) { renderFrame(s, false, false); }
void BM_RenderSilhouette(benchmark::State& s) { renderFrame(s, false, true); }
void BM_RenderSilhouetteNoise(benchmark::State& s) { renderFrame(s, true, true); }

BENCHMARK(BM_RenderMarkersOnly)->Arg(1)->Arg(6)->Arg(30)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_RenderSilhouette)->Arg(1)->Arg(6)->Arg(30)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_RenderSilhouetteNoise)->Arg(1)->Arg(6)->Arg(30)->Unit(benchmark::kMicrosecond);

// Drawing the noise pool: once per renderer (construction) and per reseed.
void BM_NoiseReseed(benchmark::State& state) {
  RenderConfig cfg;
  cfg.noise_std = 2.0;
  MarkerRenderer renderer(PinholeCamera{}, cfg);
  std::uint64_t seed = 1;
  for (auto _ : state) {
    renderer.reseed(++seed);
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_NoiseReseed)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace deformservo

BENCHMARK_MAIN();
