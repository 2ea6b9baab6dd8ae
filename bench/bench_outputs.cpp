// Per-tick cost of the run outputs: the summary accumulator and the CSV trace row, for the
// beam (k = 3, h = 2), the foam sheet (k = 6, h = 3) and k markers with point features.

#include <benchmark/benchmark.h>

#include <deformservo/experiment/run_summary.hpp>
#include <deformservo/experiment/trace_writer.hpp>

namespace {

using namespace deformservo;

struct Tick {
  Tick(int k, int h)
      : x(0.1, 0.2, 0.3),
        v(0.01, -0.02, 0.005),
        s(VecX::LinSpaced(2 * k, 100.0, 500.0)),
        y(VecX::LinSpaced(h, 0.1, 0.9)),
        dy(VecX::LinSpaced(h, -0.3, 0.4)),
        ydot(VecX::LinSpaced(h, 0.01, 0.02)),
        m(VecX::LinSpaced(h, 0.011, 0.019)),
        J(DeformationJacobian::Constant(h, 3, 1.5)),
        Jo(DeformationJacobian::Constant(h, 3, 1.4)) {}
  TickRecord record(double t) const {
    return {t, ServoPhase::kServo, x, v, s, y, dy, ydot, m, J, false, false};
  }
  Vec3 x, v;
  VecX s, y, dy, ydot, m;
  DeformationJacobian J, Jo;
};

void BM_SummaryAdd(benchmark::State& state) {
  const int k = static_cast<int>(state.range(0)), h = static_cast<int>(state.range(1));
  const Tick tick(k, h);
  RunSummaryConfig c;
  c.h = h;
  RunSummaryAccumulator acc(c);
  TickExtras e;
  e.J_oracle = &tick.Jo;
  double t = 0;
  for (auto _ : state) {
    acc.add(tick.record(t), e);
    t += 0.004;
  }
  benchmark::DoNotOptimize(acc.summary(0).flow_rms);
}
BENCHMARK(BM_SummaryAdd)->Args({3, 2})->Args({6, 3})->Args({100, 200});

void BM_TraceRow(benchmark::State& state) {
  const int k = static_cast<int>(state.range(0)), h = static_cast<int>(state.range(1));
  const Tick tick(k, h);
  TraceWriter w("/dev/null", k, h);
  double t = 0;
  for (auto _ : state) {
    w.add(tick.record(t));
    t += 0.004;
  }
}
BENCHMARK(BM_TraceRow)->Args({3, 2})->Args({6, 3})->Args({100, 200});

}  // namespace

BENCHMARK_MAIN();
