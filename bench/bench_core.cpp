// One control tick (estimator update + features + dynamic law) for k markers, next to the dense
// textbook form of eqs 23-27 (full Q, Gamma_1 and K_1) in the same run.
//   build/bin/bench_core --benchmark_min_time=0.2

#include <Eigen/Dense>
#include <benchmark/benchmark.h>

#include <deformservo/control/controllers.hpp>
#include <deformservo/estimation/flow_estimator.hpp>
#include <deformservo/model/analytic_scenes.hpp>
#include <deformservo/servo/paper_setups.hpp>

namespace {

using namespace deformservo;

// The foam task's three angles on the first six markers (a point for k = 1).
FeatureStack makeFeatures(int k) {
  FeatureStack f(k);
  if (k < 6) {
    f.emplace<PointFeature>(0);
  } else {
    f.emplace<LineAngleFeature>(0, 1, AngleReference::kVertical)
        .emplace<LineAngleFeature>(2, 3, AngleReference::kVertical)
        .emplace<LineAngleFeature>(4, 5, AngleReference::kHorizontal);
  }
  return f;
}

struct Signals {
  Vec3 x{0.5, 0.15, -0.15}, xdot{0.01, -0.02, 0.015};
  VecX s, sdot;
  explicit Signals(const AnalyticPlant& p) : s(p.pixels(x)), sdot(p.pointJacobian(x) * xdot) {}
};

void BM_Tick(benchmark::State& state) {
  const int k = static_cast<int>(state.range(0));
  const AnalyticPlant plant = makeSheetPlant(k);
  const FeatureStack features = makeFeatures(k);
  const int h = features.dimension();
  FlowEstimator est(k);
  DynamicStateController ctrl(h, paperFlowConfig(features, LawKind::kDynamic).dynamic);
  VelocityLimiter limiter(Vec3::Constant(0.05));
  const Signals sig(plant);
  VecX y(h), dy(h);
  const VecX ys = VecX::Zero(h);
  DeformationJacobian J(h, 3);
  for (auto _ : state) {
    est.update({0.004, sig.x, sig.xdot, sig.s, sig.sdot});
    features.evaluate(sig.s, est.pointJacobian(), y, J);
    features.error(y, ys, dy);
    Vec3 v = ctrl.step(dy, J, 0.004).v;
    limiter.apply(v);
    benchmark::DoNotOptimize(v);
  }
  state.counters["k"] = k;
  state.counters["h"] = h;
  state.SetComplexityN(k);
}

// Eqs 23-27 and 32 as printed: dense Q (2k x 11k), Gamma_1 (11k x 11k) and K_1 (2k x 2k).
void BM_TickDenseTextbook(benchmark::State& state) {
  const int k = static_cast<int>(state.range(0));
  const AnalyticPlant plant = makeSheetPlant(k);
  const FeatureStack features = makeFeatures(k);
  const int h = features.dimension();
  DynamicStateController ctrl(h, paperFlowConfig(features, LawKind::kDynamic).dynamic);
  VelocityLimiter limiter(Vec3::Constant(0.05));
  const Signals sig(plant);
  const Vec11 gamma = FlowEstimatorConfig{}.gamma;
  MatX Gamma = MatX::Zero(11 * k, 11 * k);
  for (int i = 0; i < k; ++i) Gamma.block(11 * i, 11 * i, 11, 11) = gamma.asDiagonal();
  const MatX K1 = MatX::Identity(2 * k, 2 * k);
  VecX theta = VecX::Ones(11 * k);
  MatX Q = MatX::Zero(2 * k, 11 * k);
  MatX That(2 * k, 3), Zhat = MatX::Zero(2 * k, 2 * k);
  VecX y(h), dy(h), e(2 * k);
  const VecX ys = VecX::Zero(h);
  DeformationJacobian J(h, 3);
  PointJacobian Js(2 * k, 3);
  for (auto _ : state) {
    for (int i = 0; i < k; ++i) {
      const Vec11 th = theta.segment<11>(11 * i);
      const Vec2 si = sig.s.segment<2>(2 * i), sdi = sig.sdot.segment<2>(2 * i);
      That.block<2, 3>(2 * i, 0) << th.segment<3>(0).transpose() -
                                        si(0) * th.segment<3>(6).transpose(),
          th.segment<3>(3).transpose() - si(1) * th.segment<3>(6).transpose();
      Zhat.block<2, 2>(2 * i, 2 * i) = Mat2::Identity() * (th.segment<3>(6).dot(sig.x) + 1.0);
      Q.block<2, 11>(2 * i, 11 * i) = FlowEstimator::regressionBlock(sig.x, sig.xdot, si, sdi);
    }
    e.noalias() = That * sig.xdot - Zhat * sig.sdot;                       // eq 23
    theta.noalias() -= 0.004 * (Gamma * (Q.transpose() * (K1 * e)));       // eq 27
    for (int i = 0; i < 2 * k; ++i) Js.row(i) = That.row(i) / Zhat(i, i);  // eq 32
    features.evaluate(sig.s, Js, y, J);
    features.error(y, ys, dy);
    Vec3 v = ctrl.step(dy, J, 0.004).v;
    limiter.apply(v);
    benchmark::DoNotOptimize(v);
  }
  state.counters["k"] = k;
  state.SetComplexityN(k);
}

BENCHMARK(BM_Tick)->Arg(1)->Arg(6)->Arg(100)->Arg(1000)->Complexity(benchmark::oN);
BENCHMARK(BM_TickDenseTextbook)->Arg(1)->Arg(6)->Arg(100)->Arg(1000)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
