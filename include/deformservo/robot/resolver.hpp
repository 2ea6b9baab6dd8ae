#pragma once
// Algorithm 1 step 9: solve the end-effector command v for joint velocities omega, damped near
// singularities, then saturate omega (eq 2) keeping its direction.

#include <deformservo/robot/kinematics.hpp>

namespace deformservo {

struct ResolverConfig {
  /// c_i of eq 2 (rad/s), one per joint, positive. Default: 1 rad/s, well inside the drives.
  JointVector joint_velocity_limits = JointVector::Constant(1.0);
  /// Damped least squares (Nakamura): below this smallest singular value of the 6x6 Jacobian
  /// (m/rad for the arm's metric rows) damping starts, lambda^2 = (1 - (s/eps)^2) lambda_max^2.
  double singular_threshold = 0.04;
  /// lambda_max: the damping reached at exact rank loss.
  double max_damping = 0.04;
  /// Gain (1/s) of the orientation-holding term w = k e_R of the 3-DOF mode.
  double orientation_gain = 2.0;
  /// Joints within this distance (rad) of a limit are not driven further into it.
  double limit_margin = 1e-6;
  /// Throws std::invalid_argument naming the field.
  void validate() const;
};

struct ResolveReport {
  double sigma_min = 0.0;   ///< smallest singular value of the (reduced) Jacobian
  double damping = 0.0;     ///< lambda applied (0 when well conditioned)
  double scale = 1.0;       ///< eq 2 scaling applied to omega (1 = unsaturated)
  bool damped = false;      ///< sigma_min < singular_threshold
  bool saturated = false;   ///< some |omega_i| would have exceeded c_i
  bool non_finite = false;  ///< the input or the solution was not finite: omega = 0
  int locked_joints = 0;    ///< joints held at a limit this step
};

/// v or a twist -> omega. Holds no state but its workspace; no allocation per call.
class VelocityResolver {
 public:
  VelocityResolver(ArmKinematics kinematics, ResolverConfig config = {});

  /// 3-DOF mode (the paper's n = 3): tool-point velocity v (m/s, base frame) with the tool
  /// orientation held at R_hold (base frame) by w = orientation_gain * e_R.
  ResolveReport resolveTranslation(const JointVector& q, const Vec3& v, const Mat3& R_hold,
                                   JointVector& omega) const;
  /// Full 6-DOF twist [v; w] of the tool (base frame).
  ResolveReport resolveTwist(const JointVector& q, const Twist& twist, JointVector& omega) const;

  const ArmKinematics& kinematics() const { return kin_; }
  const ResolverConfig& config() const { return config_; }

 private:
  ArmKinematics kin_;
  ResolverConfig config_;
};

}  // namespace deformservo
