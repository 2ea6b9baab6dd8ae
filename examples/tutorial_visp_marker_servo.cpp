// Tutorial: servo a marker of a deformable object to a desired pixel with vpServo, using the
// deformservo point feature and the online flow estimator of J-hat_s (section 4, eq 73).
// The object is the analytic plant of Fig 15 (a marker on a beam seen by an unknown camera).
// Prints |s - s*| (px) every second; exits 0 once it is below 1 px.

#include <cmath>
#include <cstdio>

#include <deformservo/control/controllers.hpp>
#include <deformservo/estimation/filter.hpp>
#include <deformservo/estimation/flow_estimator.hpp>
#include <deformservo/model/analytic_scenes.hpp>
#include <deformservo/servo/analytic_servo_plant.hpp>
#include <deformservo/servo/loops.hpp>
#include <deformservo/visp/deformation_servo.hpp>
#include <deformservo/visp/feature_marker_point.hpp>

int main() {
  using namespace deformservo;
  const AnalyticScene scene = makePointScene();  // plant, start x0, reachable target
  AnalyticServoPlant robot(scene.plant, scene.x0);
  const double dt = 0.004;  // s, one tick

  FlowEstimator estimator(1);                   // J-hat_s (2 x 3, px/m) of eqs 27 and 32
  FilteredDifferentiator sdot(2, 30.0);         // optical flow with the filter of eq 70
  LowPassFilter xdot(3, 30.0);                  // the same lag on the end-effector velocity
  VelocityLimiter limit(Vec3::Constant(0.05));  // eq 2: |v_i| <= 5 cm/s
  const ExplorationMotion explore(Vec3::Constant(0.01), 2.0, dt);  // Algorithm 1 step 1

  visp::FeatureMarkerPoint p(0), p_star(0);
  p_star.buildFrom(scene.plant.pixels(scene.x_target));
  visp::DeformationServo servo(0.4);  // vpServo: EYEINHAND_L_cVe_eJe, CURRENT, lambda = 0.4
  servo.addFeature(p, p_star);

  Vec3 x, v = Vec3::Zero();
  VecX s(2);  // marker pixels (u, v)
  MarkerMask seen;
  for (long tick = 0; tick < 20000; ++tick) {
    robot.measure(x, s, seen);
    estimator.update({dt, x, Vec3(xdot.update(v, dt)), s, sdot.update(s, dt), &seen});
    p.buildFrom(s, estimator.pointJacobian());
    if (tick < explore.ticks()) {  // Algorithm 1 step 1: slow motion to excite J-hat_s
      v = explore.velocity(tick);
    } else {
      const vpColVector command = servo.computeControlLaw();  // eq 73
      const double error = servo.task().getError().frobeniusNorm();
      if ((tick - explore.ticks()) % 250 == 0)
        std::printf("t = %4.1f s  |s - s*| = %7.3f px\n", (tick - explore.ticks()) * dt, error);
      if (error < 1.0) {
        std::printf("reached the target: |s - s*| = %.3f px\n", error);
        return 0;
      }
      v = Vec3(command[0], command[1], command[2]);
    }
    limit.apply(v);
    robot.command(v, dt);
  }
  std::printf("did not converge\n");
  return 1;
}
