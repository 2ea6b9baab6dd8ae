#pragma once
// A hand-made run of two initialisation and five servo ticks (h = 2, k = 1, dt = 0.1 s,
// threshold 1) whose summary is computed by hand in the comments below and checked by the
// C++ and the Python tests.

#include <cmath>
#include <vector>

#include <deformservo/experiment/run_summary.hpp>

namespace deformservo::testing {

inline RunSummaryConfig syntheticConfig() {
  RunSummaryConfig c;
  c.experiment = "synthetic \"point\"\\1";  // quotes and a backslash: JSON escaping
  c.controller = "dynamic";
  c.estimator = "perspective";
  c.h = 2;
  c.dt = 0.1;
  c.threshold = 1.0;
  return c;
}

/// Feeds the run to `feed(record, extras)`, then the final measurement to `final(t, dy)`.
///   servo ||dy||: 5, 0.6, 2, 0.8, 0.6, final 0.5 at t = 0.5: below from t = 0.3 (it dips at
///     t = 0.1 and rises again at 0.2), so settle_time = 0.3 and converged.
///   max ||v|| (servo) = 4 (the init ticks move at 10 m/s and do not count).
///   m - ydot: (1,0), (0,2), (0,0), (3,0) and a NaN tick skipped: per-feature sum of squares
///     (10, 4) over 4 samples -> flow_rms = sqrt(14 / 4), per feature (sqrt(2.5), 1).
///   servo m: (1,0), (1,3), (2,2), (3,0), (0,0): steps (0,3), (1,-1), (1,-2), (-3,0), squared
///     9, 2, 5, 9, mean 6.25 -> flow_roughness = sqrt(6.25) / dt = 25.
///   J = [I2 0]; oracle [[2,0,0],[0,0,0]] (rel sqrt(2) / 2), J itself (0), zero (skipped):
///     jacobian_rel_error = sqrt(2) / 4.
///   deadline misses: one init tick and one servo tick = 2; saturated 2, rank deficient 1.
///   sim_time = 7 ticks * 0.1 s = 0.7 s.
template <typename Feed, typename Final>
void syntheticRun(Feed feed, Final final) {
  const Vec3 x = Vec3(0.1, 0.2, 0.3);
  VecX s(2);
  s << 320, 240;
  DeformationJacobian J = DeformationJacobian::Zero(2, 3);
  J(0, 0) = 1;
  J(1, 1) = 1;
  DeformationJacobian Jo1 = DeformationJacobian::Zero(2, 3);
  Jo1(0, 0) = 2;
  const DeformationJacobian Jzero = DeformationJacobian::Zero(2, 3);
  auto vec2 = [](double a, double b) {
    VecX v(2);
    v << a, b;
    return v;
  };
  const double nan = std::nan("");
  struct Tick {
    double t;
    ServoPhase phase;
    Vec3 v;
    VecX dy, ydot, m;
    bool saturated, rank_deficient, missed;
    const DeformationJacobian* Jo;
  };
  const ServoPhase I = ServoPhase::kInitialisation, S = ServoPhase::kServo;
  const std::vector<Tick> ticks{
      {0.0, I, Vec3(10, 0, 0), vec2(9, 9), vec2(0, 0), vec2(50, 50), true, false, true, &Jzero},
      {0.1, I, Vec3(0, 10, 0), vec2(9, 9), vec2(0, 0), vec2(50, 50), false, false, false, &Jo1},
      {0.0, S, Vec3(1, 2, 2), vec2(3, 4), vec2(0, 0), vec2(1, 0), true, false, false, &Jo1},
      {0.1, S, Vec3(0, 0, 0.5), vec2(0.6, 0), vec2(1, 1), vec2(1, 3), false, true, false, &J},
      {0.2, S, Vec3(0, 0, 4), vec2(0, 2), vec2(2, 2), vec2(2, 2), true, false, true, &Jzero},
      {0.3, S, Vec3(0, 3, 0), vec2(0.8, 0), vec2(0, 0), vec2(3, 0), false, false, false, nullptr},
      {0.4, S, Vec3(0, 0, 1), vec2(0.6, 0), vec2(nan, 0), vec2(0, 0), false, false, false, nullptr},
  };
  for (const Tick& k : ticks) {
    const VecX y = k.dy;  // y* = 0
    const TickRecord r{k.t,  k.phase, x,   k.v, s,           y,
                       k.dy, k.ydot,  k.m, J,   k.saturated, k.rank_deficient};
    TickExtras e;
    e.J_oracle = k.Jo;
    e.deadline_missed = k.missed;
    feed(r, e);
  }
  final(0.5, vec2(0, 0.5));
}

}  // namespace deformservo::testing
