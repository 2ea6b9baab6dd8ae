// Uses the installed headers and libraries: a line-angle feature driving vpServo with a
// flow-estimator Jacobian.

#include <cmath>
#include <cstdio>

#include <deformservo/estimation/flow_estimator.hpp>
#include <deformservo/visp/deformation_servo.hpp>
#include <deformservo/visp/feature_line_angle.hpp>

int main() {
  deformservo::FlowEstimator estimator(2);
  deformservo::visp::FeatureLineAngle theta(0, 1), theta_star(0, 1);
  theta_star.buildFrom(300.0, 100.0, 300.0, 300.0);
  deformservo::visp::DeformationServo servo(0.4);
  servo.addFeature(theta, theta_star);
  deformservo::VecX s(4);
  s << 300.0, 100.0, 340.0, 290.0;
  deformservo::Vec3 x(0.5, 0.1, -0.2), xdot(0.01, 0.0, 0.0);
  deformservo::VecX sdot = deformservo::VecX::Constant(4, 1.0);
  estimator.update({0.004, x, xdot, s, sdot});
  theta.buildFrom(s, estimator.pointJacobian());
  const vpColVector v = servo.computeControlLaw();
  const bool ok = v.size() == 3 && std::isfinite(v.frobeniusNorm()) && v.frobeniusNorm() > 0.0;
  std::printf("consumer %s: theta error %.4f rad, v = (%.4f, %.4f, %.4f) m/s\n",
              ok ? "ok" : "FAILED", servo.task().getError()[0], v[0], v[1], v[2]);
  return ok ? 0 : 1;
}
