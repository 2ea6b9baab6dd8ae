#pragma once
// The analytic plant: the affine deformation model (eq 3) seen by a perspective camera (eq 6).
// Given C_i, o_i and M it gives s(x), the depths, T (eq 21), Z (eq 22), ds/dx (eq 10), L_i
// (eq 11-13) and the true parameter vector theta (eq 15) exactly: the independent truth for
// tests and benchmarks of every estimator and controller.

#include <vector>

#include <deformservo/core/types.hpp>
#include <deformservo/model/camera.hpp>

namespace deformservo {

/// r_i = C_i x + o_i (eq 3) for k markers; C_i is 3x3 (dimensionless), o_i in metres.
struct AffineDeformation {
  std::vector<Mat3> C;
  std::vector<Vec3> o;

  int markerCount() const { return static_cast<int>(C.size()); }
  /// Throws std::invalid_argument unless C and o have the same non-zero size and finite entries.
  void validate() const;
  Vec3 point(int i, const Vec3& x) const { return C[i] * x + o[i]; }
};

class AnalyticPlant {
 public:
  /// Throws std::invalid_argument on an invalid model (see AffineDeformation::validate).
  AnalyticPlant(AffineDeformation model, PerspectiveCamera camera);

  int markerCount() const { return model_.markerCount(); }
  const AffineDeformation& model() const { return model_; }
  const PerspectiveCamera& camera() const { return camera_; }

  /// Marker i's world position r_i(x) (m).
  Vec3 point(int i, const Vec3& x) const { return model_.point(i, x); }
  /// Depth z_i(x) of marker i (eq 7).
  double depth(int i, const Vec3& x) const;
  /// Stacked pixels s(x) (2k, px).
  VecX pixels(const Vec3& x) const;
  void pixels(const Vec3& x, Eigen::Ref<VecX> s) const;
  /// True point Jacobian ds/dx = Z^-1 T (eq 10), 2k x 3, px/m.
  PointJacobian pointJacobian(const Vec3& x) const;
  /// Depth-independent Jacobian T (eq 21), 2k x 3, evaluated at the pixels s(x).
  PointJacobian depthIndependentJacobian(const Vec3& x) const;
  /// Depth matrix Z (eq 22), 2k x 2k diagonal.
  MatX depthMatrix(const Vec3& x) const;
  /// L_i with kappa = 1 (eq 11): [G C_i, a_i; g3^T C_i, a_i] (3x4), so z_i [s_i;1] = L_i [x;1].
  Mat34 deformationProjection(int i) const;
  /// True theta (eq 15), 11k: each L_i scaled so its (3,4) entry equals `a_fixed`.
  VecX trueTheta(double a_fixed = 1.0) const;
  /// The scale kappa_i that maps L_i (kappa = 1) to the a_fixed normalisation.
  double thetaScale(int i, double a_fixed = 1.0) const;

 private:
  AffineDeformation model_;
  PerspectiveCamera camera_;
};

}  // namespace deformservo
