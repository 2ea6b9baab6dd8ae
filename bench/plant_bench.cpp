// Ticks per second of each Bullet scene under slow motion: physics alone, then physics plus the
// camera rendering a 640 x 480 frame whenever one is due (30 fps webcam, and one per tick). The
// goal is simulated time / wall time >= 20 on one core: the "realtime" counter.

#include <cmath>
#include <string>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

#include <deformservo/camera/renderer.hpp>
#include <deformservo/config/scene.hpp>
#include <deformservo/plant/soft_body_plant.hpp>
#include <deformservo/runner/builders.hpp>

namespace {

using deformservo::Vec3;

// fps = 0: physics only; noise: sensor noise of the rendered frames (grey levels); object: the
// frames show the object and the tool (runner::sceneFacets, as the runs draw them), else the
// markers alone.
void BM_PlantTick(benchmark::State& state, const std::string& name, double fps, double noise,
                  bool object = false) {
  using namespace deformservo;
  const config::SceneSpec scene =
      config::loadScene(std::string(DEFORMSERVO_SCENE_DIR) + "/" + name + ".yaml");
  plant::SoftBodyPlant plant(scene);
  const double tick = plant.tick();
  const Vec3 x0 = scene.x0();
  const config::CameraRigSpec& rig = scene.camera;
  RenderConfig rc;
  rc.frame_rate = fps > 0 ? fps : 1.0;
  rc.noise_std = noise;  // grey levels
  MarkerRenderer renderer(PinholeCamera({rig.fx, rig.fy, rig.cx, rig.cy, rig.width, rig.height}, {},
                                        CameraPose::lookAt(rig.eye, rig.target, rig.up)),
                          rc);
  std::vector<Vec3> markers(static_cast<std::size_t>(plant.markerCount()));
  std::vector<Facet> facets;
  SceneView view;
  view.markers = &markers;
  view.facets = object ? &facets : nullptr;
  cv::Mat image;
  long t = 0, frames = 0;
  for (auto _ : state) {
    const double time = static_cast<double>(t++) * tick;
    // The stability test's slow path: a few centimetres at up to 2.1 cm/s.
    plant.step(
        x0 + 0.03 * Vec3(std::sin(0.5 * time), std::sin(0.35 * time), 0.5 * std::sin(0.6 * time)));
    if (fps > 0 && renderer.frameDue(time)) {
      for (int i = 0; i < plant.markerCount(); ++i)
        markers[static_cast<std::size_t>(i)] = plant.marker(i);
      if (object) runner::sceneFacets(plant, facets);
      renderer.render(view, image);
      ++frames;
    }
  }
  if (!plant.healthy()) state.SkipWithError("the plant became unhealthy");
  state.counters["frames"] = static_cast<double>(frames);
  state.SetItemsProcessed(state.iterations());
  state.counters["realtime"] = benchmark::Counter(static_cast<double>(state.iterations()) * tick,
                                                  benchmark::Counter::kIsRate);
  state.counters["nodes"] = plant.nodeCount();
  state.counters["tets"] = plant.tetraCount();
}

BENCHMARK_CAPTURE(BM_PlantTick, beam, std::string("beam"), 0.0, 0.0)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_PlantTick, foam, std::string("foam"), 0.0, 0.0)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_PlantTick, point, std::string("point"), 0.0, 0.0)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_PlantTick, beam_render30_noise, std::string("beam"), 30.0, 2.0)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_PlantTick, foam_render30_noise, std::string("foam"), 30.0, 2.0)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_PlantTick, point_render30_noise, std::string("point"), 30.0, 2.0)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_PlantTick, beam_render30, std::string("beam"), 30.0, 0.0)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_PlantTick, foam_render30, std::string("foam"), 30.0, 0.0)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_PlantTick, point_render30, std::string("point"), 30.0, 0.0)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_PlantTick, beam_render30_noise_object, std::string("beam"), 30.0, 2.0, true)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_PlantTick, foam_render30_noise_object, std::string("foam"), 30.0, 2.0, true)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_PlantTick, foam_render250_noise_object, std::string("foam"), 250.0, 2.0, true)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_PlantTick, beam_render250_noise, std::string("beam"), 250.0, 2.0)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_PlantTick, foam_render250_noise, std::string("foam"), 250.0, 2.0)
    ->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
