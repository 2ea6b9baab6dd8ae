#pragma once
// Shared helpers of the plant suites: the paper scenes and a settle-then-displace procedure.

#include <cmath>
#include <string>

#include <deformservo/config/scene.hpp>
#include <deformservo/plant/soft_body_plant.hpp>

namespace deformservo::plant::testing {

inline config::SceneSpec paperScene(const std::string& name,
                                    const std::vector<std::string>& overrides = {}) {
  return config::loadScene(std::string(DEFORMSERVO_SCENE_DIR) + "/" + name + ".yaml", overrides);
}

/// Holds x for n ticks.
inline void hold(SoftBodyPlant& p, int n) {
  const Vec3 x = p.endEffector();
  for (int i = 0; i < n; ++i) p.step(x);
}

/// Ramps x by dx over `ramp` ticks, then holds for `settle` ticks (the oracle's procedure).
inline void displace(SoftBodyPlant& p, const Vec3& dx, int ramp = 25, int settle = 75) {
  const Vec3 x0 = p.endEffector();
  for (int t = 1; t <= ramp; ++t) p.step(x0 + dx * (static_cast<double>(t) / ramp));
  hold(p, settle);
}

/// A slow, smooth excursion of a few centimetres around x0 (m), starting at x0, periods of
/// 10-18 s per axis, top speed 2.1 cm/s.
inline Vec3 slowPath(const Vec3& x0, double t, double amplitude = 0.03) {
  return x0 + amplitude * Vec3(std::sin(0.5 * t), std::sin(0.35 * t), 0.5 * std::sin(0.6 * t));
}

}  // namespace deformservo::plant::testing
