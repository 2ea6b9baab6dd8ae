// Long slow motion in every scene: no NaN, no energy blow-up, the object comes back to rest.
// DEFORMSERVO_STABILITY_SECONDS sets the simulated duration (10 s in the default suite, 60 s in
// the `long` suite).

#include <cmath>

#include <gtest/gtest.h>

#include "plant_support.hpp"

#ifndef DEFORMSERVO_STABILITY_SECONDS
#define DEFORMSERVO_STABILITY_SECONDS 10.0
#endif

namespace deformservo::plant {
namespace {

class SlowMotion : public ::testing::TestWithParam<const char*> {};

TEST_P(SlowMotion, StaysStableAndSettles) {
  const config::SceneSpec s = testing::paperScene(GetParam());
  SoftBodyPlant p(s);
  const double tick = s.simulation.tick;
  const long n = std::lround(DEFORMSERVO_STABILITY_SECONDS / tick);
  double mass = 0.0;
  for (int t = 0; t < p.tetraCount(); ++t)
    mass += s.material.density * p.mesh().volume(t, p.mesh().nodes);
  // The path's top speed is 2.1 cm/s; a rigid object at that speed has this much energy.
  const double rigid_energy = 0.5 * mass * 0.021 * 0.021;
  double max_energy = 0.0, max_excursion = 0.0;
  const MarkerPoints r_rest = p.markerPositions();
  for (long t = 0; t < n; ++t) {
    ASSERT_TRUE(p.step(testing::slowPath(s.x0(), static_cast<double>(t) * tick)))
        << "non-finite state at t = " << static_cast<double>(t) * tick << " s";
    max_energy = std::max(max_energy, p.kineticEnergy());
    if (t % 25 == 0) {
      const MarkerPoints r = p.markerPositions();
      ASSERT_TRUE(r.allFinite());
      max_excursion = std::max(max_excursion, (r - r_rest).rowwise().norm().maxCoeff());
    }
  }
  // Return to x0 and hold: the object must come back to rest where it started.
  const Vec3 x_end = p.endEffector();
  for (int t = 1; t <= 250; ++t) p.step(x_end + (s.x0() - x_end) * (t / 250.0));
  testing::hold(p, 500);
  std::printf(
      "[ STABLE   ] %s: %.0f s, max KE %.3e J (rigid %.3e J), excursion %.3f m, "
      "final KE %.2e J\n",
      GetParam(), DEFORMSERVO_STABILITY_SECONDS, max_energy, rigid_energy, max_excursion,
      p.kineticEnergy());
  EXPECT_TRUE(p.healthy());
  EXPECT_LT(max_energy, 10.0 * rigid_energy);
  EXPECT_LT(max_excursion, 0.1);  // the tool moves at most ~4.3 cm
  EXPECT_LT(p.kineticEnergy(), 1e-9);
  EXPECT_LT((p.markerPositions() - r_rest).cwiseAbs().maxCoeff(), 1e-3);
}

INSTANTIATE_TEST_SUITE_P(Scenes, SlowMotion, ::testing::Values("beam", "foam", "point"));

}  // namespace
}  // namespace deformservo::plant
