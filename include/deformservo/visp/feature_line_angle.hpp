#pragma once
// The line-angle feature of eqs 63 and 66 as a ViSP visual feature.

#include <visp3/core/vpImagePoint.h>

#include <deformservo/visp/deformation_feature.hpp>

namespace deformservo::visp {

/**
 * Angle theta (rad, in (-pi, pi]) of the image line from marker a to marker b, measured from
 * the image's vertical or horizontal axis (lineAngle() of the core); h = 1. Its error is
 * wrapped into (-pi, pi], so a task through the +-pi boundary turns the short way.
 *
 * \code
 * #include <cmath>
 *
 * #include <visp3/vs/vpServo.h>
 *
 * #include <deformservo/visp/deformation_servo.hpp>
 * #include <deformservo/visp/feature_line_angle.hpp>
 *
 * int main() {
 *   using deformservo::AngleReference;
 *   deformservo::visp::FeatureLineAngle theta(0, 1, AngleReference::kVertical);
 *   deformservo::visp::FeatureLineAngle theta_star(0, 1, AngleReference::kVertical);
 *   theta_star.buildFrom(vpImagePoint(200, 300), vpImagePoint(300, 340));  // desired (i, j)
 *
 *   deformservo::visp::DeformationServo servo(0.4);  // v = -0.4 J^+ (theta - theta*)
 *   servo.addFeature(theta, theta_star);
 *
 *   // Each tick: the tracked pixels (u, v) and J-hat_s (4 x 3, px/m) of the two markers,
 *   // e.g. rows of deformservo::FlowEstimator::pointJacobian().
 *   Eigen::Matrix<double, 4, 3> Js;
 *   Js << 600, 0, 50, 0, 600, 20, 500, 30, 0, 10, 550, 40;
 *   deformservo::VecX s(4);
 *   s << 300.0, 200.0, 360.0, 290.0;  // (u, v) of marker 0, then of marker 1
 *   theta.buildFrom(s, Js);
 *   vpColVector v = servo.computeControlLaw();  // end-effector velocity (3, m/s)
 *
 *   // Moved by v for 1 ms, the markers turn theta toward theta* at the rate 0.4 1/s.
 *   const double e0 = theta.error(theta_star)[0], dt = 1e-3;  // rad
 *   theta.buildFrom(s + Js * deformservo::visp::toEigen(v) * dt, Js);
 *   const double de = theta.error(theta_star)[0] - e0;
 *   return e0 != 0 && std::abs(de + 0.4 * dt * e0) < 0.01 * 0.4 * dt * std::abs(e0) ? 0 : 1;
 * }
 * \endcode
 */
class FeatureLineAngle final : public DeformationFeature {
 public:
  /// a, b: marker ids in the stacked pixel vector (used by buildFrom(s, Js)).
  explicit FeatureLineAngle(int a = 0, int b = 1, AngleReference ref = AngleReference::kVertical);

  using DeformationFeature::buildFrom;
  /// From the pixel coordinates (u, v) of markers a and b (px).
  void buildFrom(double u_a, double v_a, double u_b, double v_b);
  /// From ViSP image points (row i = v, column j = u).
  void buildFrom(const vpImagePoint& a, const vpImagePoint& b);

  /// theta (rad).
  double get_angle() const { return s[0]; }
  AngleReference reference() const { return ref_; }

  FeatureLineAngle* duplicate() const override { return new FeatureLineAngle(*this); }

  /// Selects theta (the only row), for interaction(), error() and vpServo::addFeature().
  static unsigned int selectAngle() { return FEATURE_LINE[0]; }

 protected:
  std::vector<std::string> coordinateNames() const override { return {"theta"}; }
  std::string qualifier() const override;

 private:
  AngleReference ref_;
};

}  // namespace deformservo::visp
