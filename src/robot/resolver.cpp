#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>

#include <deformservo/core/check.hpp>
#include <deformservo/robot/resolver.hpp>

namespace deformservo {

void ResolverConfig::validate() const {
  for (int i = 0; i < kArmJoints; ++i)
    DS_REQUIRE(
        std::isfinite(joint_velocity_limits(i)) && joint_velocity_limits(i) > 0,
        "ResolverConfig.joint_velocity_limits",
        describe("joint ", i + 1, " needs a positive finite c_i, got ", joint_velocity_limits(i)));
  DS_REQUIRE(std::isfinite(singular_threshold) && singular_threshold > 0,
             "ResolverConfig.singular_threshold",
             describe("must be positive, got ", singular_threshold));
  DS_REQUIRE(std::isfinite(max_damping) && max_damping > 0, "ResolverConfig.max_damping",
             describe("must be positive, got ", max_damping));
  DS_REQUIRE(std::isfinite(orientation_gain) && orientation_gain >= 0,
             "ResolverConfig.orientation_gain", describe("must be >= 0, got ", orientation_gain));
  DS_REQUIRE(std::isfinite(limit_margin) && limit_margin >= 0, "ResolverConfig.limit_margin",
             describe("must be >= 0, got ", limit_margin));
}

VelocityResolver::VelocityResolver(ArmKinematics kinematics, ResolverConfig config)
    : kin_(std::move(kinematics)), config_(std::move(config)) {
  config_.validate();
}

ResolveReport VelocityResolver::resolveTranslation(const JointVector& q, const Vec3& v,
                                                   const Mat3& R_hold, JointVector& omega) const {
  Twist twist;
  twist.head<3>() = v;
  if (q.allFinite() && R_hold.allFinite()) {
    twist.tail<3>() =
        config_.orientation_gain * orientationError(R_hold, kin_.toolPose(q).linear());
  } else {
    twist.tail<3>().setConstant(std::nan(""));  // reported as non-finite below
  }
  return resolveTwist(q, twist, omega);
}

ResolveReport VelocityResolver::resolveTwist(const JointVector& q, const Twist& twist,
                                             JointVector& omega) const {
  ResolveReport rep;
  if (!q.allFinite() || !twist.allFinite()) {
    omega.setZero();
    rep.non_finite = true;
    return rep;
  }
  const GeometricJacobian J = kin_.jacobian(q);
  const ArmModel& m = kin_.model();
  Eigen::Matrix<bool, kArmJoints, 1> locked;
  locked.setConstant(false);
  // Damped least squares on the Jacobian of the free joints; a joint that the solution drives
  // into its limit is locked and the rest re-solved (at most once per joint).
  for (int pass = 0; pass <= kArmJoints; ++pass) {
    GeometricJacobian Jr = J;
    for (int i = 0; i < kArmJoints; ++i)
      if (locked(i)) Jr.col(i).setZero();
    // Jr = U S V^T: the eigenvectors of Jr Jr^T are U and its eigenvalues S^2 (ascending), and
    // V S g = Jr^T U g, so omega = V S (S^2 + lambda^2)^-1 U^T twist costs a 6x6 symmetric
    // eigensolve (a third of a JacobiSVD's time). The squared spectrum loses nothing here: an
    // eigenvalue's error, ~1e-16 sigma_max^2, is far below the threshold's square.
    Mat6 A;
    A.noalias() = Jr * Jr.transpose();
    const Eigen::SelfAdjointEigenSolver<Mat6> eig(A);
    const Vec6& s2 = eig.eigenvalues();
    rep.sigma_min = std::sqrt(std::max(0.0, s2(0)));
    double lambda2 = 0.0;
    if (rep.sigma_min < config_.singular_threshold) {
      const double r = rep.sigma_min / config_.singular_threshold;
      lambda2 = (1.0 - r * r) * config_.max_damping * config_.max_damping;
    }
    rep.damping = std::sqrt(lambda2);
    rep.damped = lambda2 > 0.0;
    Vec6 g = eig.eigenvectors().transpose() * twist;
    for (int i = 0; i < kArmJoints; ++i) {
      const double den = std::max(0.0, s2(i)) + lambda2;
      g(i) = den > 1e-300 ? g(i) / den : 0.0;
    }
    omega.noalias() = Jr.transpose() * (eig.eigenvectors() * g);
    bool relocked = false;
    for (int i = 0; i < kArmJoints; ++i) {
      if (locked(i)) {
        omega(i) = 0.0;
        continue;
      }
      const bool at_max = q(i) >= m.q_max(i) - config_.limit_margin && omega(i) > 0.0;
      const bool at_min = q(i) <= m.q_min(i) + config_.limit_margin && omega(i) < 0.0;
      if (at_max || at_min) {
        locked(i) = true;
        relocked = true;
      }
    }
    if (!relocked) break;
  }
  rep.locked_joints = static_cast<int>(locked.count());
  if (!omega.allFinite()) {
    omega.setZero();
    rep.non_finite = true;
    return rep;
  }
  // Eq 2 by scaling: the direction of omega (hence of the tool motion) is kept.
  const double ratio =
      (omega.cwiseAbs().array() / config_.joint_velocity_limits.array()).maxCoeff();
  if (ratio > 1.0) {
    rep.scale = 1.0 / ratio;
    rep.saturated = true;
    omega *= rep.scale;
    omega = omega.cwiseMax(-config_.joint_velocity_limits).cwiseMin(config_.joint_velocity_limits);
  }
  return rep;
}

}  // namespace deformservo
