// Writes the outputs the Python tests check: the hand-made run's summary.json and tables, and
// traces + summaries of real closed loops on the analytic plant (the point task under the
// three laws of Fig 20, and the beam of Fig 8a).
//
// usage: write_sample_runs OUTDIR   (created if missing)

#include <chrono>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <string>
#include <vector>

#include <deformservo/estimation/registry.hpp>
#include <deformservo/experiment/run_summary.hpp>
#include <deformservo/experiment/trace_writer.hpp>
#include <deformservo/model/analytic_scenes.hpp>
#include <deformservo/servo/analytic_servo_plant.hpp>
#include <deformservo/servo/paper_setups.hpp>

#include "experiment/synthetic_run.hpp"

namespace fs = std::filesystem;
using namespace deformservo;

namespace {

struct Member {
  std::string name, scene, controller;
};

RunSummary runMember(const Member& m, const fs::path& dir) {
  fs::create_directories(dir);
  const AnalyticScene scene = makeAnalyticScene(m.scene);
  AnalyticServoPlant plant(scene.plant, scene.x0);
  const int k = scene.plant.markerCount();
  const auto t0 = std::chrono::steady_clock::now();
  RunSummaryConfig sc;
  sc.experiment = m.name;
  sc.controller = m.controller;
  TraceWriter* trace = nullptr;
  RunSummaryAccumulator* acc = nullptr;
  auto observe = [&](const TickRecord& r) {
    trace->add(r);
    acc->add(r);
  };
  ServoResult res;
  if (m.controller == "adaptive") {
    const AdaptiveServoConfig cfg = paperAdaptiveConfig();
    sc.estimator = "none";
    sc.h = 2;
    sc.dt = cfg.dt;
    sc.threshold = cfg.small_val;
    TraceWriter w((dir / "trace.csv").string(), k, sc.h);
    RunSummaryAccumulator a(sc);
    trace = &w;
    acc = &a;
    AdaptiveServoLoop loop(0, scene.y_star, cfg);
    res = loop.run(plant, observe);
    a.addFinalMeasurement(res);
    w.close();
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return a.summary(wall);
  }
  const LawKind law = m.controller == "static" ? LawKind::kStatic : LawKind::kDynamic;
  const FlowServoConfig cfg = paperFlowConfig(scene.features, law);
  auto estimator = makeEstimator("perspective", k);
  sc.estimator = "perspective";
  sc.h = scene.features.dimension();
  sc.dt = cfg.dt;
  sc.threshold = cfg.small_val;
  TraceWriter w((dir / "trace.csv").string(), k, sc.h);
  RunSummaryAccumulator a(sc);
  trace = &w;
  acc = &a;
  FlowServoLoop loop(scene.features, scene.y_star, *estimator, cfg);
  res = loop.run(plant, observe);
  a.addFinalMeasurement(res);
  w.close();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return a.summary(wall);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: write_sample_runs OUTDIR\n");
    return 2;
  }
  try {
    const fs::path out = argv[1];
    fs::create_directories(out / "synthetic");
    RunSummaryAccumulator acc(testing::syntheticConfig());
    testing::syntheticRun([&](const TickRecord& r, const TickExtras& e) { acc.add(r, e); },
                          [&](double t, const VecX& dy) { acc.addFinalMeasurement(t, dy); });
    const RunSummary synthetic = acc.summary(1.25);
    saveSummaryJson(synthetic, (out / "synthetic" / "summary.json").string());
    saveSummaryTables({synthetic, synthetic}, (out / "synthetic" / "table").string());

    std::vector<RunSummary> compare;
    for (const Member& m :
         {Member{"point_adaptive", "point", "adaptive"},
          Member{"point_dynamic", "point", "dynamic"}, Member{"point_static", "point", "static"}}) {
      compare.push_back(runMember(m, out / "compare" / m.controller));
      saveSummaryJson(compare.back(), (out / "compare" / m.controller / "summary.json").string());
    }
    saveSummaryTables(compare, (out / "compare" / "summary").string());
    const RunSummary beam = runMember({"beam", "beam", "dynamic"}, out / "beam");
    saveSummaryJson(beam, (out / "beam" / "summary.json").string());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "write_sample_runs: %s\n", e.what());
    return 1;
  }
  return 0;
}
