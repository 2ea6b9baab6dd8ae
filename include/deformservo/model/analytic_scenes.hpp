#pragma once
// Analytic stand-ins (eqs 3, 6) for the paper's three set-ups, with the paper's camera class
// (640 x 480 webcam, f ~ 600 px) and targets that are reachable by construction. They are the
// known-parameter truth for tests, benchmarks, examples and the default demonstration.

#include <string>

#include <deformservo/features/feature.hpp>
#include <deformservo/model/analytic_plant.hpp>

namespace deformservo {

struct AnalyticScene {
  std::string name;
  CameraRig rig;  ///< the camera of `plant`
  AnalyticPlant plant;
  Vec3 x0;        ///< start position (m)
  Vec3 x_target;  ///< end-effector position that realises y_star (m)
  FeatureStack features;
  VecX y_star;  ///< y(s(x_target))
};

/// Fig 6a: beam of 3 markers; y = (curvature(0,1,2), angle(0,2) from vertical), h = 2;
/// Delta y(0) close to (0.7, 0.4 rad).
AnalyticScene makeBeamScene();
/// Fig 6b: foam sheet of 6 markers; three line angles (0-1 and 2-3 from vertical, 4-5 from
/// horizontal), h = 3; Delta y(0) close to (1, 0.8, 0.5) rad.
AnalyticScene makeFoamScene();
/// Fig 15: one marker, y = s_0 (eq 42), a target about 100 px away.
AnalyticScene makePointScene();
/// Scene by name ("beam", "foam", "point"); throws std::invalid_argument otherwise.
AnalyticScene makeAnalyticScene(const std::string& name);

/// A plant of k markers spread on a 0.3 m sheet, for benchmarks and property tests.
AnalyticPlant makeSheetPlant(int k);

}  // namespace deformservo
