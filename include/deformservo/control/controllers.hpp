#pragma once
// Velocity control laws of sections 4.3, 4.4 and 6.5 and the saturation of eq 2.

#include <Eigen/Cholesky>

#include <deformservo/control/pseudo_inverse.hpp>
#include <deformservo/core/types.hpp>

namespace deformservo {

/// The saturated potential of eq 69: dU/dy = K_y sat(dy), |sat_i| <= alpha_i, so U is the
/// Huber function U_i = K_y (dy^2/2 for |dy| <= alpha_i, alpha_i |dy| - alpha_i^2/2 beyond).
struct SaturatedPotential {
  double Ky = 3.0;  ///< gain (1/s^2 in p units)
  VecX alpha;       ///< h bounds, units of y (0.25 curvature, 0.15 rad angles, 20 px points)
  void validate(int h) const;
  double value(const Eigen::Ref<const VecX>& dy) const;
  void gradient(const Eigen::Ref<const VecX>& dy, Eigen::Ref<VecX> out) const;
};

struct DynamicControllerConfig {
  SaturatedPotential potential;
  MatX D;  ///< h x h symmetric positive definite damping (10 I in sec 6.3, 5 I in sec 6.5)
  PseudoInverseConfig pinv;
  void validate(int h) const;
};

/// Result of one control step.
struct ControlOutput {
  Vec3 v = Vec3::Zero();  ///< end-effector velocity command, m/s, robot base frame
  PseudoInverseReport pinv;
};

/// Dynamic-state feedback (eqs 34-36): p_dot = -K_y sat(dy) - D p, v = J-hat^+ p, p(0) = 0.
/// p is integrated by backward Euler on the damping (stable for any dt) and v uses the updated
/// p, so v(0) = 0 and the command rises smoothly (section 4.4).
class DynamicStateController {
 public:
  DynamicStateController(int h, DynamicControllerConfig config);
  /// dy: h (wrapped error); J: h x 3 estimate; dt: s. No allocation.
  ControlOutput step(const Eigen::Ref<const VecX>& dy,
                     const Eigen::Ref<const DeformationJacobian>& J, double dt);
  void reset();
  /// Visual momenta p (h).
  const VecX& momentum() const { return p_; }
  /// H = U(dy) + 1/2 p^T p (eq 38).
  double hamiltonian(const Eigen::Ref<const VecX>& dy) const;
  int dimension() const { return h_; }

 private:
  int h_;
  DynamicControllerConfig config_;
  DampedPseudoInverse pinv_;
  VecX p_, grad_;
  MatX lhs_;
  Eigen::LDLT<MatX> ldlt_;
  Eigen::Matrix<double, kDof, Eigen::Dynamic> Jplus_;
  double ldlt_dt_ = -1.0;
};

struct StaticControllerConfig {
  double lambda = 0.4;  ///< 1/s (sec 6.5)
  PseudoInverseConfig pinv;
  void validate() const;
};

/// Static-state feedback (eq 73): v = -lambda J-hat^+ dy. Largest at t = 0 (section 4.4).
class StaticStateController {
 public:
  StaticStateController(int h, StaticControllerConfig config);
  ControlOutput step(const Eigen::Ref<const VecX>& dy,
                     const Eigen::Ref<const DeformationJacobian>& J);

 private:
  int h_;
  StaticControllerConfig config_;
  DampedPseudoInverse pinv_;
  Eigen::Matrix<double, kDof, Eigen::Dynamic> Jplus_;
};

/// How eq 2 is enforced on a velocity vector.
enum class SaturationMode {
  kScale,  ///< scale the whole vector so every |v_i| <= c_i: keeps the direction
  kClamp,  ///< clamp each component independently
};

/// |v_i| <= c_i (eq 2). A non-finite input gives zero: NaN never reaches a robot.
class VelocityLimiter {
 public:
  /// limits: c (positive, one per component); throws otherwise.
  explicit VelocityLimiter(const Eigen::Ref<const VecX>& limits,
                           SaturationMode mode = SaturationMode::kScale);
  struct Result {
    bool saturated = false;
    bool non_finite = false;
  };
  /// Limits v in place.
  Result apply(Eigen::Ref<VecX> v) const;
  Result apply(Vec3& v) const;
  const VecX& limits() const { return c_; }

 private:
  VecX c_;
  SaturationMode mode_;
};

}  // namespace deformservo
