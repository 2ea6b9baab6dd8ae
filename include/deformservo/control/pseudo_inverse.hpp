#pragma once
// Moore-Penrose pseudo-inverse of the h x 3 deformation Jacobian (eq 35), damped near rank loss.

#include <deformservo/core/types.hpp>

namespace deformservo {

/// Both bounds are relative to the largest singular value of J, so one setting serves features
/// in pixels and in radians alike.
struct PseudoInverseConfig {
  /// Damping starts when sigma_min < singular_threshold * sigma_max (Nakamura's damped least
  /// squares: lambda^2 = (1 - (sigma_min/eps)^2) lambda_max^2, eps = threshold * sigma_max).
  double singular_threshold = 0.02;
  /// lambda_max / sigma_max: the damping reached at exact rank loss; it bounds |J^+| by
  /// 1 / (2 lambda_max).
  double max_damping = 0.02;
  void validate() const;
};

struct PseudoInverseReport {
  int rank_expected = 0;        ///< min(h, 3)
  double sigma_min = 0.0;       ///< the min(h,3)-th singular value of J
  double sigma_max = 0.0;       ///< the largest singular value of J
  double damping = 0.0;         ///< lambda applied (0 when well conditioned)
  bool rank_deficient = false;  ///< sigma_min < singular_threshold * sigma_max
  /// Unit right singular vector of sigma_min (robot base frame, dimensionless): the end-effector
  /// direction in which J moves the features least outside its structural null space.
  Vec3 weak_direction = Vec3::Zero();
};

/// rank_expected, sigma_min, sigma_max, weak_direction and rank_deficient (sigma_min <
/// singular_threshold * sigma_max) of an h x 3 J, damping left at 0; allocates nothing, O(h).
PseudoInverseReport singularReport(const Eigen::Ref<const DeformationJacobian>& J,
                                   double singular_threshold);

/// J^+ = J^T (J J^T)^-1 for full row rank (eq 35), in general V diag(1/sigma^2) V^T J^T with
/// the eigen-decomposition J^T J = V diag(sigma^2) V^T (3x3): no allocation, any h.
class DampedPseudoInverse {
 public:
  explicit DampedPseudoInverse(PseudoInverseConfig config = {});
  /// J: h x 3; Jplus receives 3 x h (resized by the caller beforehand to avoid allocation).
  PseudoInverseReport compute(const Eigen::Ref<const DeformationJacobian>& J,
                              Eigen::Ref<Eigen::Matrix<double, kDof, Eigen::Dynamic>> Jplus) const;
  const PseudoInverseConfig& config() const { return config_; }

 private:
  PseudoInverseConfig config_;
};

}  // namespace deformservo
