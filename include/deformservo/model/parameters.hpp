#pragma once
// Per-marker views of the deformation-projection parameter vector theta (eq 15).
// Layout for marker i: theta.segment<11>(11 i) = [g1^T C_i, g2^T C_i, g3^T C_i, a_i^T].

#include <deformservo/core/types.hpp>

namespace deformservo::params {

template <typename V>
inline auto g1C(const Eigen::MatrixBase<V>& th) {
  return th.template segment<3>(0);
}
template <typename V>
inline auto g2C(const Eigen::MatrixBase<V>& th) {
  return th.template segment<3>(3);
}
template <typename V>
inline auto g3C(const Eigen::MatrixBase<V>& th) {
  return th.template segment<3>(6);
}
template <typename V>
inline auto offset(const Eigen::MatrixBase<V>& th) {
  return th.template segment<2>(9);
}

/// G C_i estimate (2x3) from one marker's 11 parameters.
inline Mat23 GC(const Vec11& th) {
  Mat23 m;
  m.row(0) = g1C(th).transpose();
  m.row(1) = g2C(th).transpose();
  return m;
}

/// Depth-independent Jacobian T_i = G C_i - s_i g3^T C_i (eq 10, one block of eq 21), 2x3.
inline Mat23 depthIndependentJacobian(const Vec11& th, const Vec2& s) {
  return GC(th) - s * g3C(th).transpose();
}

/// Depth estimate z_i = g3^T C_i x + a_i (eq 7 through eq 13); a_fixed is the scalar a_i.
inline double depth(const Vec11& th, const Vec3& x, double a_fixed) {
  return g3C(th).dot(x) + a_fixed;
}

/// Projection with estimated parameters (note 2 of the paper): s = (G C x + a) / z, pixels.
inline Vec2 project(const Vec11& th, const Vec3& x, double a_fixed) {
  return (GC(th) * x + offset(th)) / depth(th, x, a_fixed);
}

}  // namespace deformservo::params
