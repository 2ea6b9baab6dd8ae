#pragma once
// A simulated kinematically controlled arm (section 2.2): joint velocities in, q, x, x-dot out,
// and the numerical inverse kinematics that places it at a scene's start pose.

#include <cstdint>

#include <deformservo/robot/resolver.hpp>

namespace deformservo {

/// How the commanded end-effector velocity moves the end effector.
enum class ArmKind {
  kIdeal,  ///< x integrates v exactly (no arm)
  kTx60,   ///< v is resolved into TX-60 joint velocities (eq 2 on the joints), then integrated
};
/// "ideal" or "tx60".
const char* toString(ArmKind arm);

/// Integrates omega over dt (exactly, omega being constant over the tick) with the joint limits
/// and the drives' maximum speed enforced. Deterministic, no allocation.
class SimulatedArm {
 public:
  /// q0 must lie within the joint limits; throws std::invalid_argument otherwise.
  SimulatedArm(ArmKinematics kinematics, const JointVector& q0);

  struct StepReport {
    bool non_finite = false;     ///< omega was not finite and was replaced by zero
    bool at_limit = false;       ///< some joint stopped at a limit during this step
    bool speed_limited = false;  ///< omega exceeded qdot_max and was scaled down
  };
  /// Applies omega (rad/s) for dt (s, > 0).
  StepReport step(const JointVector& omega, double dt);
  /// Places the arm at q (within limits) at rest.
  void reset(const JointVector& q);

  const JointVector& q() const { return q_; }
  /// Joint velocity actually realised over the last step (rad/s).
  const JointVector& qdot() const { return qdot_; }
  /// x: tool point in the base frame (m).
  const Vec3& x() const { return x_; }
  /// x-dot: (x(t) - x(t - dt)) / dt over the last step (m/s, base frame); zero at rest.
  const Vec3& xdot() const { return xdot_; }
  const Pose& toolPose() const { return pose_; }
  const ArmKinematics& kinematics() const { return kin_; }

 private:
  ArmKinematics kin_;
  JointVector q_, qdot_;
  Vec3 x_, xdot_;
  Pose pose_;
};

/// The arm as the controllers see it: end-effector velocity v in (m/s, the orientation held at
/// the pose it had when constructed or reset), resolved and saturated, then integrated.
class CartesianArm {
 public:
  CartesianArm(ArmKinematics kinematics, const JointVector& q0, ResolverConfig config = {});

  /// Algorithm 1 step 9 and the motion: v -> omega (resolver) -> arm.step.
  ResolveReport command(const Vec3& v, double dt);
  /// Joint-velocity command, saturated by eq 2 (scaling) before it reaches the arm.
  ResolveReport commandJoints(const JointVector& omega, double dt);
  /// Places the arm at q and holds its current orientation from then on.
  void reset(const JointVector& q);

  const SimulatedArm& arm() const { return arm_; }
  const VelocityResolver& resolver() const { return resolver_; }
  const Mat3& heldOrientation() const { return R_hold_; }
  /// The last joint-velocity command sent to the arm (rad/s).
  const JointVector& omega() const { return omega_; }

 private:
  VelocityResolver resolver_;
  SimulatedArm arm_;
  Mat3 R_hold_;
  JointVector omega_ = JointVector::Zero();
};

struct IkConfig {
  int max_iterations = 300;
  double position_tolerance = 1e-7;     ///< m
  double orientation_tolerance = 1e-6;  ///< rad
  double damping = 1e-3;                ///< Levenberg-Marquardt lambda
  double max_step = 0.3;                ///< rad per iteration (largest joint change)
  int restarts = 16;                    ///< extra starts, deterministic from `seed`
  std::uint64_t seed = 1;
  void validate() const;
};

struct IkResult {
  JointVector q = JointVector::Zero();
  bool converged = false;
  double position_error = 0.0;     ///< m
  double orientation_error = 0.0;  ///< rad
  int iterations = 0;              ///< in the successful (or last) start
};

/// Numerical inverse kinematics (damped Newton on the 6-D pose error, joint limits enforced) of
/// the tool pose target (base frame). Starts from q_seed; if that fails, from `restarts`
/// deterministic random starts and returns the converged solution closest to q_seed (or, when
/// none converges, the closest miss with converged = false).
IkResult solveInverseKinematics(const ArmKinematics& kinematics, const Pose& target,
                                const JointVector& q_seed, const IkConfig& config = {});

}  // namespace deformservo
