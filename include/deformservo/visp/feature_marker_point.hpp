#pragma once
// The point feature of eq 42 (a marker's pixel) as a ViSP visual feature.

#include <visp3/core/vpImagePoint.h>

#include <deformservo/visp/deformation_feature.hpp>

namespace deformservo::visp {

/**
 * A marker's pixel y = s_i = (u, v) (px, eq 42); h = 2, u and v selectable separately. Unlike
 * vpFeaturePoint it lives in pixels and its interaction matrix is J-hat_s of the marker, the
 * estimated ds_i/dx of the deformable object, not the rigid-point matrix of a calibrated camera.
 *
 * \code
 * #include <cmath>
 *
 * #include <deformservo/visp/deformation_servo.hpp>
 * #include <deformservo/visp/feature_marker_point.hpp>
 *
 * int main() {
 *   deformservo::visp::FeatureMarkerPoint p(0), p_star(0);
 *   p_star.buildFrom(320.0, 240.0);  // desired pixel (u, v)
 *
 *   deformservo::visp::DeformationServo servo(0.4);
 *   servo.addFeature(p, p_star, deformservo::visp::FeatureMarkerPoint::selectU());  // u only
 *
 *   Eigen::Matrix<double, 2, 3> Js;  // ds_0/dx (px/m), e.g. from deformservo::FlowEstimator
 *   Js << 600, 0, 40, 0, 600, 30;
 *   p.buildFrom(vpImagePoint(250.0, 300.0));  // (i = v, j = u)
 *   p.setPointJacobian(Js);
 *   vpColVector v = servo.computeControlLaw();  // end-effector velocity (3, m/s)
 *
 *   // u moves at -0.4 (u - u*) = 8 px/s; v, not selected, is free.
 *   const double u_dot = (Js.row(0) * deformservo::visp::toEigen(v))(0);  // px/s
 *   return std::abs(u_dot - 8.0) < 1e-9 ? 0 : 1;
 * }
 * \endcode
 */
class FeatureMarkerPoint final : public DeformationFeature {
 public:
  /// marker: id in the stacked pixel vector (used by buildFrom(s, Js)).
  explicit FeatureMarkerPoint(int marker = 0);

  using DeformationFeature::buildFrom;
  /// From the pixel coordinates (u = column, v = row, px).
  void buildFrom(double u, double v);
  /// From a ViSP image point (row i = v, column j = u).
  void buildFrom(const vpImagePoint& ip);

  double get_u() const { return s[0]; }
  double get_v() const { return s[1]; }

  FeatureMarkerPoint* duplicate() const override { return new FeatureMarkerPoint(*this); }

  /// Selects u (px, image column), for interaction(), error() and vpServo::addFeature().
  static unsigned int selectU() { return FEATURE_LINE[0]; }
  /// Selects v (px, image row).
  static unsigned int selectV() { return FEATURE_LINE[1]; }

 protected:
  std::vector<std::string> coordinateNames() const override { return {"u", "v"}; }
};

}  // namespace deformservo::visp
