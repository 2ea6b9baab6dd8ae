#include <cmath>
#include <limits>
#include <random>

#include <Eigen/Cholesky>

#include <deformservo/core/check.hpp>
#include <deformservo/robot/arm.hpp>

namespace deformservo {

const char* toString(ArmKind arm) { return arm == ArmKind::kIdeal ? "ideal" : "tx60"; }

SimulatedArm::SimulatedArm(ArmKinematics kinematics, const JointVector& q0)
    : kin_(std::move(kinematics)) {
  reset(q0);
}

void SimulatedArm::reset(const JointVector& q) {
  DS_REQUIRE(kin_.withinLimits(q), "SimulatedArm::reset",
             "the joint positions must be finite and within the joint limits");
  q_ = q;
  qdot_.setZero();
  pose_ = kin_.toolPose(q_);
  x_ = pose_.translation();
  xdot_.setZero();
}

SimulatedArm::StepReport SimulatedArm::step(const JointVector& omega_in, double dt) {
  if (!(std::isfinite(dt) && dt > 0))  // the message is built only on failure: no allocation
    DS_REQUIRE(false, "SimulatedArm::step", describe("dt must be positive, got ", dt));
  StepReport rep;
  JointVector omega = omega_in;
  if (!omega.allFinite()) {
    omega.setZero();
    rep.non_finite = true;
  }
  const ArmModel& m = kin_.model();
  const double ratio = (omega.cwiseAbs().array() / m.qdot_max.array()).maxCoeff();
  if (ratio > 1.0) {
    omega /= ratio;
    rep.speed_limited = true;
  }
  const JointVector q_new = kin_.clampToLimits(q_ + omega * dt);
  rep.at_limit = (q_new - (q_ + omega * dt)).cwiseAbs().maxCoeff() > 0.0;
  qdot_ = (q_new - q_) / dt;
  q_ = q_new;
  pose_ = kin_.toolPose(q_);
  xdot_ = (pose_.translation() - x_) / dt;
  x_ = pose_.translation();
  return rep;
}

CartesianArm::CartesianArm(ArmKinematics kinematics, const JointVector& q0, ResolverConfig config)
    : resolver_(kinematics, std::move(config)), arm_(std::move(kinematics), q0) {
  R_hold_ = arm_.toolPose().linear();
}

void CartesianArm::reset(const JointVector& q) {
  arm_.reset(q);
  R_hold_ = arm_.toolPose().linear();
  omega_.setZero();
}

ResolveReport CartesianArm::command(const Vec3& v, double dt) {
  const ResolveReport rep = resolver_.resolveTranslation(arm_.q(), v, R_hold_, omega_);
  arm_.step(omega_, dt);
  return rep;
}

ResolveReport CartesianArm::commandJoints(const JointVector& omega, double dt) {
  ResolveReport rep;
  omega_ = omega;
  if (!omega_.allFinite()) {
    omega_.setZero();
    rep.non_finite = true;
  }
  const JointVector& c = resolver_.config().joint_velocity_limits;
  const double ratio = (omega_.cwiseAbs().array() / c.array()).maxCoeff();
  if (ratio > 1.0) {
    rep.scale = 1.0 / ratio;
    rep.saturated = true;
    omega_ = (omega_ * rep.scale).cwiseMax(-c).cwiseMin(c);
  }
  arm_.step(omega_, dt);
  return rep;
}

void IkConfig::validate() const {
  DS_REQUIRE(max_iterations > 0, "IkConfig.max_iterations",
             describe("must be positive, got ", max_iterations));
  DS_REQUIRE(position_tolerance > 0 && orientation_tolerance > 0, "IkConfig.tolerance",
             "tolerances must be positive");
  DS_REQUIRE(std::isfinite(damping) && damping > 0, "IkConfig.damping",
             describe("must be positive, got ", damping));
  DS_REQUIRE(std::isfinite(max_step) && max_step > 0, "IkConfig.max_step",
             describe("must be positive, got ", max_step));
  DS_REQUIRE(restarts >= 0, "IkConfig.restarts", describe("must be >= 0, got ", restarts));
}

namespace {

IkResult solveFrom(const ArmKinematics& kin, const Pose& target, const JointVector& q0,
                   const IkConfig& cfg) {
  IkResult r;
  r.q = kin.clampToLimits(q0);
  const double l2 = cfg.damping * cfg.damping;
  for (int it = 0; it <= cfg.max_iterations; ++it) {
    const Pose T = kin.toolPose(r.q);
    Vec6 e;
    e.head<3>() = target.translation() - T.translation();
    e.tail<3>() = orientationError(target.linear(), T.linear());
    r.position_error = e.head<3>().norm();
    r.orientation_error = e.tail<3>().norm();
    r.iterations = it;
    if (r.position_error < cfg.position_tolerance &&
        r.orientation_error < cfg.orientation_tolerance) {
      r.converged = true;
      return r;
    }
    if (it == cfg.max_iterations) break;
    const GeometricJacobian J = kin.jacobian(r.q);
    const Mat6 A = J * J.transpose() + l2 * Mat6::Identity();
    JointVector dq = J.transpose() * A.ldlt().solve(e);
    const double big = dq.cwiseAbs().maxCoeff();
    if (!std::isfinite(big)) break;
    if (big > cfg.max_step) dq *= cfg.max_step / big;
    r.q = kin.clampToLimits(r.q + dq);
  }
  return r;
}

}  // namespace

IkResult solveInverseKinematics(const ArmKinematics& kin, const Pose& target,
                                const JointVector& q_seed, const IkConfig& cfg) {
  cfg.validate();
  DS_REQUIRE(target.matrix().allFinite(), "solveInverseKinematics",
             "the target pose is not finite");
  DS_REQUIRE(q_seed.allFinite(), "solveInverseKinematics", "the seed is not finite");
  IkResult best = solveFrom(kin, target, q_seed, cfg);
  if (best.converged) return best;
  std::mt19937_64 rng(cfg.seed);
  const ArmModel& m = kin.model();
  double best_dist = std::numeric_limits<double>::infinity();
  IkResult closest_fail = best;
  for (int k = 0; k < cfg.restarts; ++k) {
    JointVector q0;
    for (int i = 0; i < kArmJoints; ++i) {
      // Starts within one turn: the wrist's +-270 deg add nothing but wrapped copies.
      const double lo = std::max(m.q_min(i), -3.14159265358979323846);
      const double hi = std::min(m.q_max(i), 3.14159265358979323846);
      q0(i) = std::uniform_real_distribution<double>(lo, hi)(rng);
    }
    const IkResult r = solveFrom(kin, target, q0, cfg);
    if (r.converged) {
      const double d = (r.q - q_seed).norm();
      if (d < best_dist) {
        best_dist = d;
        best = r;
      }
    } else if (!best.converged &&
               r.position_error + r.orientation_error <
                   closest_fail.position_error + closest_fail.orientation_error) {
      closest_fail = r;
    }
  }
  return best.converged ? best : closest_fail;
}

}  // namespace deformservo
