#pragma once
// Online estimators of the point Jacobian ds/dx (2k x 3): the flow-based perspective estimator
// of section 4 (eqs 21-32), the Broyden update and the affine-camera estimator of section 6.6.

#include <string>

#include <deformservo/core/types.hpp>

namespace deformservo {

/// The signals of one tick (Algorithm 1 step 4-5), already low-pass filtered where the paper
/// filters them. Frames: x in the robot base frame (m), s in image pixels.
struct EstimatorInput {
  double dt;                          ///< s since the previous update (> 0)
  const Vec3& x;                      ///< end-effector position x(t), m
  const Vec3& xdot;                   ///< end-effector velocity, m/s (or v(t - dt), section 4.4)
  const VecX& s;                      ///< marker pixels s(t), 2k, px
  const VecX& sdot;                   ///< optical flow, 2k, px/s
  const MarkerMask* valid = nullptr;  ///< markers measured this tick (null: all)
};

/// How the continuous update law is discretised.
enum class Integration {
  kExplicit,  ///< theta += dt * theta_dot: the textbook Euler step of the continuous law
  kImplicit,  ///< backward Euler of the same law: identical as dt -> 0, stable for any dt
};

/// Common face of the point-Jacobian estimators: one update per tick, cost linear in k,
/// no allocation inside update().
class PointJacobianEstimator {
 public:
  virtual ~PointJacobianEstimator() = default;
  virtual std::string name() const = 0;
  int markerCount() const { return k_; }
  /// One tick. Throws std::invalid_argument on size mismatches or dt <= 0.
  virtual void update(const EstimatorInput& in) = 0;
  /// Current estimate of ds/dx (2k x 3, px/m), marker i in rows 2i, 2i+1.
  const PointJacobian& pointJacobian() const { return Js_; }

 protected:
  explicit PointJacobianEstimator(int k);
  void checkInput(const EstimatorInput& in, const char* who) const;
  int k_;
  PointJacobian Js_;
};

}  // namespace deformservo
