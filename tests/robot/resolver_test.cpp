// The resolver of Algorithm 1 step 9 and the simulated arm: tracking, eq 2, singularities,
// joint limits, non-finite input, inverse kinematics.

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include <deformservo/robot/arm.hpp>

#include "support/alloc_counter.hpp"
#include "support/seeded.hpp"

namespace deformservo {
namespace {

constexpr double kPi = 3.14159265358979323846;

/// The paper's working posture: forearm forward, tool down, in front of the robot.
JointVector workPosture() {
  JointVector q;
  q << 0.2, 0.3, 1.6, 0.1, 1.2, -0.3;
  return q;
}

JointVector randomWellConditioned(std::mt19937_64& rng, const ArmKinematics& kin) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (;;) {
    JointVector q = workPosture();
    for (int i = 0; i < kArmJoints; ++i) q(i) += 0.6 * u(rng);
    const Eigen::JacobiSVD<GeometricJacobian> svd(kin.jacobian(q));
    if (kin.withinLimits(q) && svd.singularValues()(5) > 0.08) return q;
  }
}

Vec3 randomUnit(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Vec3(n(rng), n(rng), n(rng)).normalized();
}

TEST(VelocityResolver, TracksTheCommandedTranslationWhenUnsaturated) {
  DS_SEEDED_RNG(rng);
  const ArmKinematics kin;
  const VelocityResolver res(kin);
  for (int c = 0; c < testing::testCases(200); ++c) {
    const JointVector q = randomWellConditioned(rng, kin);
    const Vec3 v = 0.02 * randomUnit(rng);  // 2 cm/s, the paper's slow motion
    const Mat3 R_hold = kin.toolPose(q).linear();
    JointVector omega;
    const ResolveReport rep = res.resolveTranslation(q, v, R_hold, omega);
    ASSERT_FALSE(rep.saturated);
    ASSERT_FALSE(rep.damped);
    const Twist t = kin.jacobian(q) * omega;
    ASSERT_NEAR((t.head<3>() - v).norm(), 0.0, 1e-12) << q.transpose();
    ASSERT_NEAR(t.tail<3>().norm(), 0.0, 1e-12);  // orientation held: no rotation
  }
}

TEST(VelocityResolver, OrientationTermTurnsTheToolBack) {
  const ArmKinematics kin;
  ResolverConfig cfg;
  cfg.orientation_gain = 3.0;
  const VelocityResolver res(kin, cfg);
  const JointVector q = workPosture();
  const Mat3 R = kin.toolPose(q).linear();
  const Vec3 e(0.02, -0.01, 0.03);
  const Mat3 R_hold = Eigen::AngleAxisd(e.norm(), e.normalized()).matrix() * R;
  JointVector omega;
  res.resolveTranslation(q, Vec3::Zero(), R_hold, omega);
  const Twist t = kin.jacobian(q) * omega;
  EXPECT_NEAR((t.tail<3>() - 3.0 * e).norm(), 0.0, 1e-6);
  EXPECT_NEAR(t.head<3>().norm(), 0.0, 1e-9);
}

TEST(VelocityResolver, SaturationHoldsForEveryJointAndKeepsTheDirection) {
  DS_SEEDED_RNG(rng);
  const ArmKinematics kin;
  ResolverConfig cfg;
  cfg.joint_velocity_limits << 0.3, 0.2, 0.25, 0.5, 0.4, 0.6;
  const VelocityResolver res(kin, cfg);
  ResolverConfig loose = cfg;
  loose.joint_velocity_limits.setConstant(1e9);
  const VelocityResolver free(kin, loose);
  int saturated = 0;
  for (int c = 0; c < testing::testCases(200); ++c) {
    const JointVector q = randomWellConditioned(rng, kin);
    const Vec3 v = std::exp(std::uniform_real_distribution<double>(-3, 2)(rng)) * randomUnit(rng);
    const Mat3 R_hold = kin.toolPose(q).linear();
    JointVector omega, omega_free;
    const ResolveReport rep = res.resolveTranslation(q, v, R_hold, omega);
    free.resolveTranslation(q, v, R_hold, omega_free);
    for (int i = 0; i < kArmJoints; ++i)
      ASSERT_LE(std::abs(omega(i)), cfg.joint_velocity_limits(i)) << "joint " << i + 1;
    ASSERT_NEAR((omega - rep.scale * omega_free).norm(), 0.0, 1e-12 * (1 + omega_free.norm()));
    if (rep.saturated) {
      ++saturated;
      ASSERT_LT(rep.scale, 1.0);
      // Exactly one joint sits on its bound.
      ASSERT_NEAR((omega.cwiseAbs().array() / cfg.joint_velocity_limits.array()).maxCoeff(), 1.0,
                  1e-12);
    }
    const Twist t = kin.jacobian(q) * omega;
    ASSERT_NEAR((t.head<3>() - rep.scale * v).norm(), 0.0, 1e-9);  // same direction, shorter
  }
  EXPECT_GT(saturated, testing::testCases(200) / 5);  // the test exercises saturation
}

TEST(VelocityResolver, StaysFiniteAndBoundedAtSingularities) {
  const ArmKinematics kin;
  const VelocityResolver res(kin);
  JointVector stretched = JointVector::Zero();  // elbow singular: arm straight up
  JointVector wrist = workPosture();
  wrist(4) = 0.0;  // axes 4 and 6 aligned
  for (const JointVector& q0 : {stretched, wrist}) {
    for (double eps : {0.0, 1e-9, 1e-6, 1e-3}) {
      JointVector q = q0;
      q(2) += eps;
      q(4) += eps;
      const Eigen::JacobiSVD<GeometricJacobian> svd(kin.jacobian(q));
      for (const Vec3& v : {Vec3(0, 0, 0.05), Vec3(0.05, 0, 0), Vec3(0, 0.05, 0.01)}) {
        JointVector omega;
        const ResolveReport rep = res.resolveTranslation(q, v, kin.toolPose(q).linear(), omega);
        ASSERT_TRUE(omega.allFinite());
        ASSERT_TRUE(rep.damped) << "sigma_min " << svd.singularValues()(5);
        ASSERT_LE(omega.cwiseAbs().maxCoeff(), res.config().joint_velocity_limits.maxCoeff());
        // Damped least squares never moves against the command.
        const Twist t = kin.jacobian(q) * omega;
        ASSERT_GE(t.head<3>().dot(v), -1e-12);
      }
    }
  }
}

// Damped least squares from an independent SVD of J: sigma_min, lambda and omega = V S (S^2 +
// lambda^2)^-1 U^T twist, on random, near-singular and singular postures (unsaturated twists).
TEST(VelocityResolver, IsTheDampedLeastSquaresOfTheSvd) {
  DS_SEEDED_RNG(rng);
  const ArmKinematics kin;
  ResolverConfig cfg;
  cfg.joint_velocity_limits.setConstant(1e6);  // eq 2 out of the way
  const VelocityResolver res(kin, cfg);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> n(0.0, 1.0);
  int damped = 0;
  for (int c = 0; c < testing::testCases(300); ++c) {
    JointVector q = workPosture();
    for (int i = 0; i < kArmJoints; ++i) q(i) += 0.6 * u(rng);
    if (c % 3 == 1) q(4) = 1e-3 * u(rng);  // near the wrist singularity (axes 4 and 6)
    if (c % 3 == 2) q(2) = 1e-2 * u(rng);  // near the elbow singularity (arm stretched)
    if (!kin.withinLimits(q)) continue;
    Twist twist;
    for (int i = 0; i < 6; ++i) twist(i) = 0.05 * n(rng);
    JointVector omega;
    const ResolveReport rep = res.resolveTwist(q, twist, omega);
    ASSERT_EQ(rep.locked_joints, 0);
    const GeometricJacobian J = kin.jacobian(q);
    const Eigen::JacobiSVD<GeometricJacobian> svd(J, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const Vec6& s = svd.singularValues();
    const double smin = s(5);
    ASSERT_NEAR(rep.sigma_min, smin, 1e-9 + 1e-12 / std::max(smin, 1e-6)) << q.transpose();
    const double r = std::min(1.0, smin / cfg.singular_threshold);
    const double lambda2 =
        smin < cfg.singular_threshold ? (1.0 - r * r) * cfg.max_damping * cfg.max_damping : 0.0;
    ASSERT_EQ(rep.damped, lambda2 > 0.0);
    ASSERT_NEAR(rep.damping, std::sqrt(lambda2), 1e-9);
    damped += rep.damped;
    Vec6 g = svd.matrixU().transpose() * twist;
    for (int i = 0; i < 6; ++i) g(i) *= s(i) / (s(i) * s(i) + lambda2);
    const JointVector expected = svd.matrixV() * g;
    ASSERT_NEAR((omega - expected).norm(), 0.0, 1e-9 * std::max(1.0, expected.norm()))
        << "q " << q.transpose() << " sigma_min " << smin;
  }
  EXPECT_GT(damped, testing::testCases(300) / 10);  // the singular cases were reached
}

TEST(VelocityResolver, NonFiniteInputGivesZero) {
  const ArmKinematics kin;
  const VelocityResolver res(kin);
  const JointVector q = workPosture();
  JointVector omega = JointVector::Constant(7.0);
  ResolveReport rep = res.resolveTranslation(q, Vec3(std::nan(""), 0, 0), Mat3::Identity(), omega);
  EXPECT_TRUE(rep.non_finite);
  EXPECT_EQ(omega, JointVector::Zero());
  JointVector bad_q = q;
  bad_q(3) = std::numeric_limits<double>::infinity();
  omega.setConstant(7.0);
  rep = res.resolveTranslation(bad_q, Vec3(0.01, 0, 0), Mat3::Identity(), omega);
  EXPECT_TRUE(rep.non_finite);
  EXPECT_EQ(omega, JointVector::Zero());
  Twist tw = Twist::Zero();
  tw(5) = std::nan("");
  rep = res.resolveTwist(q, tw, omega);
  EXPECT_TRUE(rep.non_finite);
  EXPECT_EQ(omega, JointVector::Zero());
}

TEST(VelocityResolver, LocksAJointThatTheSolutionDrivesIntoItsLimit) {
  const ArmKinematics kin;
  const VelocityResolver res(kin);
  const int j = 2;  // the elbow
  JointVector q = workPosture();
  q(j) = kin.model().q_max(j) - 0.01;
  Twist tw;
  tw << 0.01, -0.02, 0.015, 0.05, 0.0, -0.03;
  JointVector omega;
  res.resolveTwist(q, tw, omega);
  if (omega(j) < 0) tw = -tw;  // drive the elbow towards its upper limit
  res.resolveTwist(q, tw, omega);
  ASSERT_GT(omega(j), 0.0);
  q(j) = kin.model().q_max(j);
  const ResolveReport rep = res.resolveTwist(q, tw, omega);
  EXPECT_EQ(rep.locked_joints, 1);
  EXPECT_EQ(omega(j), 0.0);
  EXPECT_TRUE(omega.allFinite());
  // The other joints still serve the task as well as they can: progress along it.
  EXPECT_GT((kin.jacobian(q) * omega).dot(tw), 0.0);
  // Moving away from the limit is not blocked.
  const ResolveReport back = res.resolveTwist(q, -tw, omega);
  EXPECT_EQ(back.locked_joints, 0);
  EXPECT_LT(omega(j), 0.0);
}

TEST(VelocityResolver, ValidatesItsConfiguration) {
  ResolverConfig cfg;
  cfg.joint_velocity_limits(2) = -1;
  try {
    VelocityResolver res(ArmKinematics{}, cfg);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("joint_velocity_limits"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("joint 3"), std::string::npos);
  }
  cfg = ResolverConfig{};
  cfg.max_damping = 0;
  EXPECT_THROW(VelocityResolver(ArmKinematics{}, cfg), std::invalid_argument);
}

TEST(SimulatedArm, IntegratesAndReportsVelocities) {
  const ArmKinematics kin;
  SimulatedArm arm(kin, workPosture());
  JointVector omega;
  omega << 0.1, -0.05, 0.08, 0.2, -0.1, 0.3;
  const Vec3 x0 = arm.x();
  const double dt = 0.004;
  const auto rep = arm.step(omega, dt);
  EXPECT_FALSE(rep.at_limit || rep.non_finite || rep.speed_limited);
  EXPECT_NEAR((arm.q() - (workPosture() + omega * dt)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((arm.qdot() - omega).norm(), 0.0, 1e-12);
  EXPECT_NEAR((arm.xdot() - (arm.x() - x0) / dt).norm(), 0.0, 1e-12);
  // The mean velocity over a 4 ms tick is J q-dot to first order.
  EXPECT_NEAR((arm.xdot() - kin.positionJacobian(workPosture()) * omega).norm(), 0.0, 2e-4);
  EXPECT_NEAR((arm.x() - kin.position(arm.q())).norm(), 0.0, 1e-15);
}

TEST(SimulatedArm, StopsAtJointLimitsAndRejectsNaN) {
  const ArmKinematics kin;
  JointVector q = workPosture();
  q(1) = kin.model().q_max(1) - 0.001;
  SimulatedArm arm(kin, q);
  JointVector omega = JointVector::Zero();
  omega(1) = 1.0;
  for (int i = 0; i < 10; ++i) arm.step(omega, 0.004);
  EXPECT_DOUBLE_EQ(arm.q()(1), kin.model().q_max(1));
  auto rep = arm.step(omega, 0.004);
  EXPECT_TRUE(rep.at_limit);
  EXPECT_EQ(arm.qdot()(1), 0.0);
  omega(0) = std::nan("");
  rep = arm.step(omega, 0.004);
  EXPECT_TRUE(rep.non_finite);
  EXPECT_TRUE(arm.q().allFinite());
  EXPECT_EQ(arm.qdot(), JointVector::Zero());
  omega.setConstant(100.0);  // beyond the drives
  rep = arm.step(omega, 1e-4);
  EXPECT_TRUE(rep.speed_limited);
  EXPECT_LE((arm.qdot().cwiseAbs() - kin.model().qdot_max).maxCoeff(), 1e-9);
  JointVector outside = workPosture();
  outside(2) = 3.0;
  EXPECT_THROW(SimulatedArm(kin, outside), std::invalid_argument);
}

TEST(CartesianArm, FollowsAConstantVelocityWithTheOrientationHeld) {
  const ArmKinematics kin;
  CartesianArm arm(kin, workPosture());
  const Vec3 x0 = arm.arm().x();
  const Mat3 R0 = arm.arm().toolPose().linear();
  const Vec3 v(0.02, -0.01, 0.015);
  const double dt = 0.004;
  double worst_speed_error = 0.0;
  const bool counting = testing::allocationCountingAvailable();
  long allocations = 0;
  for (int k = 0; k < 500; ++k) {  // 2 s
    testing::AllocationCounter count;
    arm.command(v, dt);
    allocations += count.count();
    worst_speed_error = std::max(worst_speed_error, (arm.arm().xdot() - v).norm());
  }
  EXPECT_NEAR((arm.arm().x() - (x0 + 2.0 * v)).norm(), 0.0, 1e-4);
  EXPECT_LT(worst_speed_error, 1e-3 * v.norm());
  EXPECT_LT(orientationError(R0, arm.arm().toolPose().linear()).norm(), 1e-5);
  if (counting) {
    EXPECT_EQ(allocations, 0);
  }
}

TEST(CartesianArm, JointCommandsAreSaturated) {
  const ArmKinematics kin;
  ResolverConfig cfg;
  cfg.joint_velocity_limits.setConstant(0.1);
  CartesianArm arm(kin, workPosture(), cfg);
  JointVector omega;
  omega << 1, -2, 0.5, 0, 0, 0.05;
  const ResolveReport rep = arm.commandJoints(omega, 0.004);
  EXPECT_TRUE(rep.saturated);
  EXPECT_NEAR((arm.omega() - omega * 0.05).norm(), 0.0, 1e-12);
  omega(2) = std::nan("");
  EXPECT_TRUE(arm.commandJoints(omega, 0.004).non_finite);
  EXPECT_EQ(arm.omega(), JointVector::Zero());
}

TEST(InverseKinematics, ReachesPosesOfRandomConfigurations) {
  DS_SEEDED_RNG(rng);
  ArmModel m = ArmModel::tx60();
  m.flange_T_tool.translation() = Vec3(0, 0, 0.1);
  const ArmKinematics kin(m);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int c = 0; c < testing::testCases(30); ++c) {
    JointVector q_true = workPosture();
    for (int i = 0; i < kArmJoints; ++i) q_true(i) += 0.8 * u(rng);
    q_true = kin.clampToLimits(q_true);
    const Pose target = kin.toolPose(q_true);
    // From the working posture and from the singular candle pose (which needs restarts).
    for (const JointVector& seed : {workPosture(), JointVector::Zero().eval()}) {
      const IkResult r = solveInverseKinematics(kin, target, seed);
      ASSERT_TRUE(r.converged) << q_true.transpose();
      ASSERT_TRUE(kin.withinLimits(r.q));
      const Pose T = kin.toolPose(r.q);
      ASSERT_LT((T.translation() - target.translation()).norm(), 1e-7);
      ASSERT_LT(orientationError(target.linear(), T.linear()).norm(), 1e-6);
    }
  }
}

TEST(InverseKinematics, ReportsAnUnreachablePose) {
  const ArmKinematics kin;
  Pose target = Pose::Identity();
  target.translation() = Vec3(1.5, 0, 0.4);  // beyond the 0.6 m + 0.07 m reach
  IkConfig cfg;
  cfg.restarts = 3;
  const IkResult r = solveInverseKinematics(kin, target, workPosture(), cfg);
  EXPECT_FALSE(r.converged);
  EXPECT_GT(r.position_error, 0.5);
  EXPECT_TRUE(r.q.allFinite());
  EXPECT_TRUE(kin.withinLimits(r.q));
}

}  // namespace
}  // namespace deformservo
