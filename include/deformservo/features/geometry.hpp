#pragma once
// The deformation features of section 6 as pure functions of marker pixels, each with its
// analytic gradient. These are the single implementation behind FeatureStack and the ViSP
// features.

#include <optional>

#include <deformservo/core/types.hpp>

namespace deformservo {

/// Wraps an angle (rad) into (-pi, pi].
double wrapAngle(double a);

/// Reference axis of a line angle.
enum class AngleReference {
  kVertical,    ///< from the image's vertical axis: atan2(du, dv) (eq 63 row 2, eq 66 rows 1-2)
  kHorizontal,  ///< from the image's horizontal axis: atan2(dv, du) (eq 66 row 3)
};

/// Angle (rad, in (-pi, pi]) of the directed line from pixel a to pixel b.
/// The OCR of eqs 63 and 66 reads atan((mu2 - mu2)/(nu2 - nu1)); the prose says the angle of
/// the line joining the two markers, so this is atan2 of the difference, defined over the whole
/// circle (no jump at a horizontal line, unlike atan of the ratio).
/// If grad is given it receives d angle / d(mu_a, nu_a, mu_b, nu_b) (1x4, rad/px); it is zero
/// when a and b coincide (the angle is then undefined and reported as 0).
double lineAngle(const Vec2& a, const Vec2& b, AngleReference ref,
                 Eigen::Matrix<double, 1, 4>* grad = nullptr);

/// Sign convention of the curvature feature.
enum class CurvatureSign {
  kUnsigned,  ///< eq 63 as written: 0 when flat, kink there (gradient of the + side at 0)
  kSigned,    ///< the signed variant: smooth through the flat configuration
};

/// Circumcenter pi of s1, s2, s3 (eqs 64-65), px; nullopt when B (eq 65) is too small
/// (|B| <= 1e-12 times the squared triangle size): the points are collinear and the circle is a
/// line.
std::optional<Vec2> circumcenter(const Vec2& s1, const Vec2& s2, const Vec2& s3);

/// Normalised quasi-curvature of eq 63 row 1: (1/2)|s1 - s3| / R with R the radius of the
/// circle through s1, s2, s3. By the law of sines it equals sin of the interior angle at s2:
///   y = ((s1 - s2) x (s3 - s2)) / (|s1 - s2| |s3 - s2|)          (kSigned)
/// and |y| for kUnsigned. This closed form is finite for collinear points, where eq 64 divides
/// by B = 0: the limit is 0 (a straight line has infinite radius). Coincident markers give 0
/// with a zero gradient. If grad is given it receives dy/d(s1, s2, s3) (1x6, 1/px).
double curvature(const Vec2& s1, const Vec2& s2, const Vec2& s3, CurvatureSign sign,
                 Eigen::Matrix<double, 1, 6>* grad = nullptr);

}  // namespace deformservo
