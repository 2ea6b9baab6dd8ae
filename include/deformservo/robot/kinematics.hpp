#pragma once
// Kinematics of a 6R serial arm (section 2.2, eq 1): forward kinematics, the geometric Jacobian,
// joint limits, with the Staubli TX-60 as the default model.
//
// TX-60 kinematics, standard (distal) Denavit-Hartenberg convention,
// T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i), theta_i = q_i + offset_i:
//
//   i | offset_i | d_i (m) | a_i (m) | alpha_i
//   1 |    0     |  0.375  |  0      |  -pi/2
//   2 |  -pi/2   |  0      |  0.290  |   0
//   3 |  +pi/2   |  0.020  |  0      |  +pi/2
//   4 |    0     |  0.310  |  0      |  -pi/2
//   5 |    0     |  0      |  0      |  +pi/2
//   6 |    0     |  0.070  |  0      |   0
//
// Source: Staubli's TX-60 dimensions (shoulder 375 mm above the mounting face, upper arm 290 mm,
// forearm 310 mm, 20 mm lateral offset between the axes of joints 1 and 4, 70 mm from the wrist
// centre to the flange), as restated by ROS-Industrial's staubli_experimental package
// (staubli_tx60_support/urdf/tx60_macro.xacro and the OPW parameters c1 = 0.375, c2 = 0.29,
// c3 = 0.31, c4 = 0.07, b = 0.02 of its TX2-60 package). The zero of every joint is Staubli's:
// arm straight up, flange pointing up (+z), flange frame parallel to the base frame, flange at
// (0, 0.020, 1.045) m. Base frame: origin on the mounting face on axis 1, z up.
// Joint ranges (deg): J1 +-180, J2 +-127.5, J3 +-142.5, J4 +-270, J5 -122.5..+132.5, J6 +-270;
// maximum joint speeds (deg/s): 435, 410, 540, 995, 1065, 1445 (same source, from Staubli's
// TX-60 instruction manual).

#include <array>

#include <Eigen/Geometry>

#include <deformservo/core/types.hpp>

namespace deformservo {

inline constexpr int kArmJoints = 6;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;
/// Joint positions q (rad) or velocities omega = q-dot (rad/s), joint 1 first.
using JointVector = Vec6;
/// Twist [v; w]: linear velocity v (m/s) of the tool point and angular velocity w (rad/s), both
/// in the base frame.
using Twist = Vec6;
/// 6x6 geometric Jacobian: twist = J q-dot, rows [v; w] in the base frame, columns per joint.
using GeometricJacobian = Mat6;
/// 3x6 position Jacobian dx/dq of eq 1 (m/rad), x the tool point in the base frame.
using ArmPositionJacobian = Eigen::Matrix<double, 3, kArmJoints>;
using Pose = Eigen::Isometry3d;

/// One link in the standard DH convention; theta = q + theta_offset.
struct DhLink {
  double d = 0.0;             ///< m, along z_{i-1}
  double a = 0.0;             ///< m, along x_i
  double alpha = 0.0;         ///< rad, about x_i
  double theta_offset = 0.0;  ///< rad, added to the joint position
};

/// Immutable description of a 6R arm.
struct ArmModel {
  std::array<DhLink, kArmJoints> dh;
  JointVector q_min;     ///< rad
  JointVector q_max;     ///< rad
  JointVector qdot_max;  ///< rad/s, the drives' maximum speed
  /// Tool point and frame in the flange frame (gripper or rod tip); identity = the flange.
  Pose flange_T_tool = Pose::Identity();

  /// The Staubli TX-60 (table above), tool = flange.
  static ArmModel tx60();
  /// Throws std::invalid_argument naming the field on non-finite or inconsistent values.
  void validate() const;
};

/// Forward kinematics and Jacobians of an ArmModel. Pure functions of q, no allocation.
class ArmKinematics {
 public:
  explicit ArmKinematics(ArmModel model = ArmModel::tx60());

  const ArmModel& model() const { return model_; }

  /// Flange pose in the base frame (m).
  Pose flangePose(const JointVector& q) const;
  /// Tool pose in the base frame: flangePose(q) * flange_T_tool.
  Pose toolPose(const JointVector& q) const;
  /// x (eq 1): the tool point in the base frame (m).
  Vec3 position(const JointVector& q) const { return toolPose(q).translation(); }

  /// 6x6 geometric Jacobian at the tool point, rows [v; w] in the base frame.
  GeometricJacobian jacobian(const JointVector& q) const;
  /// 3x6 position Jacobian dx/dq of eq 1.
  ArmPositionJacobian positionJacobian(const JointVector& q) const {
    return jacobian(q).topRows<3>();
  }

  /// True when q_min <= q <= q_max component-wise (and q is finite).
  bool withinLimits(const JointVector& q) const;
  JointVector clampToLimits(const JointVector& q) const;

 private:
  ArmModel model_;
};

/// Orientation error e (rad, base frame) with R_target = exp([e]x) R: the rotation vector of
/// R_target R^T. w = k e turns R towards R_target.
Vec3 orientationError(const Mat3& R_target, const Mat3& R);

}  // namespace deformservo
