// Physics ticks per second of each Bullet scene under slow motion (no rendering). The goal is
// simulated time / wall time >= 20 on one core: the "realtime" counter.

#include <cmath>
#include <string>

#include <benchmark/benchmark.h>

#include <deformservo/config/scene.hpp>
#include <deformservo/plant/soft_body_plant.hpp>

namespace {

using deformservo::Vec3;

void BM_PlantTick(benchmark::State& state, const std::string& name) {
  const deformservo::config::SceneSpec scene =
      deformservo::config::loadScene(std::string(DEFORMSERVO_SCENE_DIR) + "/" + name + ".yaml");
  deformservo::plant::SoftBodyPlant plant(scene);
  const double tick = plant.tick();
  const Vec3 x0 = scene.x0();
  long t = 0;
  for (auto _ : state) {
    const double time = static_cast<double>(t++) * tick;
    // The stability test's slow path: a few centimetres at up to 2.1 cm/s.
    plant.step(
        x0 + 0.03 * Vec3(std::sin(0.5 * time), std::sin(0.35 * time), 0.5 * std::sin(0.6 * time)));
  }
  if (!plant.healthy()) state.SkipWithError("the plant became unhealthy");
  state.SetItemsProcessed(state.iterations());
  state.counters["realtime"] = benchmark::Counter(static_cast<double>(state.iterations()) * tick,
                                                  benchmark::Counter::kIsRate);
  state.counters["nodes"] = plant.nodeCount();
  state.counters["tets"] = plant.tetraCount();
}

BENCHMARK_CAPTURE(BM_PlantTick, beam, std::string("beam"))->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_PlantTick, foam, std::string("foam"))->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_PlantTick, point, std::string("point"))->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
