#pragma once
// Common sizes and Eigen aliases of the core library (Eigen is its only dependency).

#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace deformservo {

/// Degrees of freedom of the end-effector displacement x (the paper's n, Remark 1).
inline constexpr int kDof = 3;
/// Independent deformation-projection parameters per marker (eq 15): g1C, g2C, g3C, a.
inline constexpr int kParamsPerPoint = 11;
/// Parameters per marker of the affine-camera estimator: the 2x3 matrix G C_i, row-major.
inline constexpr int kAffineParamsPerPoint = 6;

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Mat2 = Eigen::Matrix2d;
using Mat3 = Eigen::Matrix3d;
using Mat23 = Eigen::Matrix<double, 2, 3>;
using Mat34 = Eigen::Matrix<double, 3, 4>;
using Vec11 = Eigen::Matrix<double, kParamsPerPoint, 1>;
using Mat2x11 = Eigen::Matrix<double, 2, kParamsPerPoint>;
using Mat11 = Eigen::Matrix<double, kParamsPerPoint, kParamsPerPoint>;
using VecX = Eigen::VectorXd;
using MatX = Eigen::MatrixXd;
/// 2k x 3 point Jacobian ds/dx (pixels per metre), marker i in rows 2i, 2i+1.
using PointJacobian = Eigen::Matrix<double, Eigen::Dynamic, kDof>;
/// h x 3 deformation Jacobian dy/dx (eq 19).
using DeformationJacobian = Eigen::Matrix<double, Eigen::Dynamic, kDof>;
/// Per-marker validity (1 = measured this tick); empty means all valid.
using MarkerMask = std::vector<std::uint8_t>;

/// Marker i's pixel s_i = (mu_i, nu_i) inside the stacked 2k vector s (eq 5).
template <typename Derived>
inline auto markerPixel(const Eigen::MatrixBase<Derived>& s, int i) {
  return s.template segment<2>(2 * i);
}

inline bool markerValid(const MarkerMask* mask, int i) {
  return mask == nullptr || mask->empty() || (*mask)[static_cast<std::size_t>(i)] != 0;
}

}  // namespace deformservo
