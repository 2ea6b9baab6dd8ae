#pragma once
// A vpServo set up for end-effector deformation control (eq 73 through ViSP's task).

#include <visp3/core/vpColVector.h>
#include <visp3/core/vpMatrix.h>
#include <visp3/vs/vpServo.h>

namespace deformservo::visp {

/// Degrees of freedom of the commanded end-effector velocity.
enum class ServoDof {
  kTranslation = 3,  ///< v (m/s) along the robot base axes: the paper's n = 3 (Remark 1)
  kTwist = 6,        ///< (v, omega) (m/s, rad/s); needs 6-column point Jacobians
};

/**
 * Owns a vpServo configured so that computeControlLaw() is the static law of eq 73,
 * v = -lambda (dy/ds J-hat_s)^+ (y - y*), for the deformation features (FeatureMarkerPoint,
 * FeatureLineAngle, FeatureCurvature) and any ViSP feature stacked with them. Why each setting:
 *
 * - EYEINHAND_L_cVe_eJe with cVe = identity: the features' interaction matrices already map the
 *   end-effector velocity (robot base frame) to feature rates, because J-hat_s is estimated
 *   against the end-effector motion; there is no camera velocity to transform, and the camera
 *   pose is unknown anyway. This law has the sign +1 of eq 73 (the eye-to-hand laws negate L).
 * - eJe = [I3; 0] (6 x 3) for ServoDof::kTranslation: vpServo needs 6-column matrices, and the
 *   task Jacobian L cVe eJe becomes the h x 3 deformation Jacobian itself. Its pseudo-inverse is
 *   3 x h and the null-space projector I - J^+ J is 3 x 3: the rotations, which the
 *   end-effector does not command, do not appear as spurious free directions. With
 *   ServoDof::kTwist, eJe = I6 and the 6 columns of the point Jacobians are used.
 * - The CURRENT interaction type: J-hat_s is re-estimated every tick. The default, DESIRED,
 *   computes L once from the desired features (which have no Jacobian) and caches it, which
 *   gives zero or stale velocities; MEAN needs a Jacobian at s* as well.
 * - eJe is set again before every computeControlLaw(), since vpServo marks it stale after each
 *   call.
 *
 * vpServo's pseudo-inverse is not damped near rank loss (the core's DampedPseudoInverse of
 * eq 35 is): an online estimate that passes through a singular configuration gives a velocity
 * spike for a tick or two. Always bound the output by eq 2 (deformservo::VelocityLimiter), or
 * raise task().setPseudoInverseThreshold(). vpServo and the vpBasicFeature contract return
 * matrices by value, so a tick allocates; the core's own drivers (FlowServoLoop) do not.
 *
 * ViSP's own features (vpFeaturePoint, vpFeatureThetaU, ...) can share the task. vpServo applies
 * the one cVe = identity to every row, so their interaction matrices must then be in the same
 * end-effector coordinates: true for a camera frame that is the end-effector's, otherwise
 * transform L first (e.g. a vpGenericFeature holding L cVe).
 *
 * \code
 * #include <deformservo/estimation/flow_estimator.hpp>
 * #include <deformservo/visp/deformation_servo.hpp>
 * #include <deformservo/visp/feature_marker_point.hpp>
 *
 * int main() {
 *   deformservo::FlowEstimator estimator(1);             // J-hat_s (2 x 3) of one marker
 *   deformservo::visp::FeatureMarkerPoint p(0), p_star(0);
 *   p_star.buildFrom(320.0, 240.0);
 *   deformservo::visp::DeformationServo servo(0.4);      // lambda = 0.4 1/s (sec 6.5)
 *   servo.addFeature(p, p_star);
 *
 *   // One tick: x (m), x-dot (m/s), the tracked pixels s (px) and their flow (px/s).
 *   const deformservo::Vec3 x(0.5, 0.1, -0.1), xdot(0.01, 0.0, 0.005);
 *   deformservo::VecX s(2), sdot(2);
 *   s << 300.0, 250.0;
 *   sdot << 6.0, 1.0;
 *   estimator.update({0.004, x, xdot, s, sdot});        // eq 27, then J-hat_s of eq 32
 *   p.buildFrom(s, estimator.pointJacobian());
 *   vpColVector v = servo.computeControlLaw();          // 3, m/s, robot base frame
 *
 *   // v = -0.4 J-hat_s^+ (s - s*): the least-squares velocity that moves s toward s*.
 *   const deformservo::PointJacobian& Js = estimator.pointJacobian();
 *   const deformservo::VecX e = s - deformservo::Vec2(320.0, 240.0);
 *   const deformservo::VecX flow = Js * deformservo::visp::toEigen(v);  // px/s
 *   const bool least_squares = (Js.transpose() * (flow + 0.4 * e)).norm() < 1e-9 * Js.norm();
 *   return v.frobeniusNorm() > 0 && least_squares && flow.dot(e) < 0 ? 0 : 1;
 * }
 * \endcode
 */
class DeformationServo {
 public:
  /// lambda: gain (1/s, > 0); throws std::invalid_argument otherwise.
  explicit DeformationServo(double lambda = 0.4, ServoDof dof = ServoDof::kTranslation);
  DeformationServo(const DeformationServo&) = delete;
  DeformationServo& operator=(const DeformationServo&) = delete;

  /// Applies the settings above to a vpServo owned by the caller (call eJe-refresh yourself
  /// with task.set_eJe(endEffectorJacobian(dof)) before each computeControlLaw()).
  static void configure(vpServo& task, double lambda, ServoDof dof = ServoDof::kTranslation);
  /// eJe: [I3; 0] (6 x 3) for kTranslation, I6 for kTwist.
  static vpMatrix endEffectorJacobian(ServoDof dof);

  /// vpServo::addFeature: features are referenced, not copied (they must outlive the task).
  void addFeature(vpBasicFeature& s, vpBasicFeature& s_star,
                  unsigned int select = vpBasicFeature::FEATURE_ALL);
  /// With s* = 0 (vpServo duplicates s and calls init() on the copy).
  void addFeature(vpBasicFeature& s, unsigned int select = vpBasicFeature::FEATURE_ALL);

  /// eq 73: v = -lambda J^+ e with J = L eJe (h x 3 or h x 6), e the stacked feature errors.
  /// Returns 3 (m/s) or 6 (m/s, rad/s) components.
  vpColVector computeControlLaw();

  vpServo& task() { return task_; }
  const vpServo& task() const { return task_; }
  ServoDof dof() const { return dof_; }

 private:
  vpServo task_;
  ServoDof dof_;
  vpMatrix eJe_;
};

}  // namespace deformservo::visp
