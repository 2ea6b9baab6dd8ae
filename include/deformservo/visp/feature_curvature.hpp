#pragma once
// The curvature feature of eq 63 (row 1) as a ViSP visual feature.

#include <visp3/core/vpImagePoint.h>

#include <deformservo/visp/deformation_feature.hpp>

namespace deformservo::visp {

/**
 * Normalised quasi-curvature c = (1/2)|s1 - s3| / R of the circle through three markers
 * (eq 63 row 1, curvature() of the core): 0 for collinear markers, +-1 at a right angle in s2;
 * signed (smooth through the straight configuration) or unsigned as eq 63 writes it; h = 1.
 *
 * \code
 * #include <cmath>
 *
 * #include <deformservo/visp/deformation_servo.hpp>
 * #include <deformservo/visp/feature_curvature.hpp>
 *
 * int main() {
 *   using deformservo::CurvatureSign;
 *   deformservo::visp::FeatureCurvature c(0, 1, 2, CurvatureSign::kSigned);
 *   deformservo::visp::FeatureCurvature c_star(0, 1, 2, CurvatureSign::kSigned);
 *   c_star.buildFrom(300.0, 100.0, 320.0, 200.0, 300.0, 300.0);  // (u, v) of s1, s2, s3
 *
 *   deformservo::visp::DeformationServo servo(0.4);
 *   servo.addFeature(c, c_star);
 *
 *   Eigen::Matrix<double, 6, 3> Js = Eigen::Matrix<double, 6, 3>::Zero();  // px/m
 *   Js.bottomRows<2>() << 600, 0, 40, 0, 600, 30;  // only s3 follows the end-effector
 *   deformservo::VecX s(6);
 *   s << 300.0, 100.0, 310.0, 200.0, 340.0, 300.0;  // (u, v) of s1, s2, s3
 *   c.buildFrom(s, Js);
 *   vpColVector v = servo.computeControlLaw();  // end-effector velocity (3, m/s)
 *
 *   // Moved by v for 1 ms, the markers bring the curvature toward its target at 0.4 1/s.
 *   const double e0 = c.error(c_star)[0], dt = 1e-3;
 *   c.buildFrom(s + Js * deformservo::visp::toEigen(v) * dt, Js);
 *   const double de = c.error(c_star)[0] - e0;
 *   return e0 != 0 && std::abs(de + 0.4 * dt * e0) < 0.01 * 0.4 * dt * std::abs(e0) ? 0 : 1;
 * }
 * \endcode
 */
class FeatureCurvature final : public DeformationFeature {
 public:
  /// m1, m2, m3: marker ids in the stacked pixel vector (used by buildFrom(s, Js)); m2 is the
  /// middle one.
  explicit FeatureCurvature(int m1 = 0, int m2 = 1, int m3 = 2,
                            CurvatureSign sign = CurvatureSign::kSigned);

  using DeformationFeature::buildFrom;
  /// From the pixel coordinates (u, v) of s1, s2, s3 (px).
  void buildFrom(double u1, double v1, double u2, double v2, double u3, double v3);
  /// From ViSP image points (row i = v, column j = u).
  void buildFrom(const vpImagePoint& s1, const vpImagePoint& s2, const vpImagePoint& s3);

  /// c (dimensionless).
  double get_curvature() const { return s[0]; }
  CurvatureSign sign() const { return sign_; }

  FeatureCurvature* duplicate() const override { return new FeatureCurvature(*this); }

  /// Selects c (the only row), for interaction(), error() and vpServo::addFeature().
  static unsigned int selectCurvature() { return FEATURE_LINE[0]; }

 protected:
  std::vector<std::string> coordinateNames() const override { return {"c"}; }
  std::string qualifier() const override;

 private:
  CurvatureSign sign_;
};

}  // namespace deformservo::visp
