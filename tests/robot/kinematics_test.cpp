// TX-60 kinematics against independent truth: the ROS-Industrial joint chain, central
// differences of the forward kinematics, and the closed-loop behaviour of the resolver.

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include <deformservo/robot/arm.hpp>

#include "support/numerical_gradient.hpp"
#include "support/seeded.hpp"

namespace deformservo {
namespace {

constexpr double kPi = 3.14159265358979323846;

JointVector randomConfiguration(std::mt19937_64& rng, const ArmModel& m, double shrink = 0.9) {
  JointVector q;
  for (int i = 0; i < kArmJoints; ++i) {
    const double lo = std::max(m.q_min(i), -kPi) * shrink;
    const double hi = std::min(m.q_max(i), kPi) * shrink;
    q(i) = std::uniform_real_distribution<double>(lo, hi)(rng);
  }
  return q;
}

/// Pose from a rotation vector and a translation.
Pose makePose(const Vec3& rotvec, const Vec3& t) {
  Pose T = Pose::Identity();
  if (rotvec.norm() > 0)
    T.linear() = Eigen::AngleAxisd(rotvec.norm(), rotvec.normalized()).matrix();
  T.translation() = t;
  return T;
}

/// The TX-60 as the joint chain of ROS-Industrial's tx60_macro.xacro (origins and axes in
/// each parent link's frame), written independently of the DH table.
Pose urdfChain(const JointVector& q) {
  const Vec3 origins[6] = {{0, 0, 0.375},   {0, 0.2175, 0}, {0, 0, 0.290},
                           {0, -0.1975, 0}, {0, 0, 0.310},  {0, 0, 0.070}};
  const Vec3 axes[6] = {Vec3::UnitZ(), Vec3::UnitY(), Vec3::UnitY(),
                        Vec3::UnitZ(), Vec3::UnitY(), Vec3::UnitZ()};
  Pose T = Pose::Identity();
  for (int i = 0; i < 6; ++i)
    T = T * makePose(Vec3::Zero(), origins[i]) * makePose(q(i) * axes[i], Vec3::Zero());
  return T;
}

Pose toolOffset() {
  return makePose(Vec3(0.1, -0.3, 0.2), Vec3(0.01, -0.02, 0.12));  // a rod 12 cm long
}

TEST(Tx60Kinematics, ZeroConfigurationIsStaubliCandlePose) {
  const ArmKinematics kin;
  const Pose T = kin.flangePose(JointVector::Zero());
  EXPECT_NEAR((T.translation() - Vec3(0.0, 0.020, 1.045)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((T.linear() - Mat3::Identity()).norm(), 0.0, 1e-12);
}

TEST(Tx60Kinematics, MatchesTheIndependentJointChain) {
  DS_SEEDED_RNG(rng);
  const ArmKinematics kin;
  for (int c = 0; c < testing::testCases(200); ++c) {
    const JointVector q = randomConfiguration(rng, kin.model(), 1.0);
    const Pose a = kin.flangePose(q), b = urdfChain(q);
    ASSERT_NEAR((a.translation() - b.translation()).norm(), 0.0, 1e-12) << q.transpose();
    ASSERT_NEAR((a.linear() - b.linear()).norm(), 0.0, 1e-12) << q.transpose();
  }
}

TEST(Tx60Kinematics, ReachAndElbowFacts) {
  const ArmKinematics kin;
  // Forearm horizontal (q3 = 90 deg) and wrist down (q5 = 90 deg): the flange is 290 mm above
  // the shoulder, 310 mm in front of it, 70 mm lower, 20 mm to the side.
  JointVector q;
  q << 0, 0, kPi / 2, 0, kPi / 2, 0;
  const Pose T = kin.flangePose(q);
  EXPECT_NEAR((T.translation() - Vec3(0.310, 0.020, 0.375 + 0.290 - 0.070)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(T.linear().col(2).dot(-Vec3::UnitZ()), 1.0, 1e-12);  // flange z points down
}

TEST(Tx60Kinematics, JacobianMatchesCentralDifferences) {
  DS_SEEDED_RNG(rng);
  ArmModel model = ArmModel::tx60();
  model.flange_T_tool = toolOffset();
  for (const ArmModel& m : {ArmModel::tx60(), model}) {
    const ArmKinematics kin(m);
    for (int c = 0; c < testing::testCases(100); ++c) {
      const Eigen::VectorXd q0 = randomConfiguration(rng, m);
      const auto pos = [&](const Eigen::VectorXd& q) -> Eigen::VectorXd {
        return kin.position(JointVector(q));
      };
      const Eigen::MatrixXd Jv = testing::centralDifference(pos, q0);
      // Angular velocity columns: vee(dR/dq_j R^T).
      const Mat3 R0 = kin.toolPose(JointVector(q0)).linear();
      const auto rot = [&](const Eigen::VectorXd& q) -> Eigen::VectorXd {
        const Mat3 R = kin.toolPose(JointVector(q)).linear();
        return Eigen::Map<const Eigen::VectorXd>(R.data(), 9);
      };
      const Eigen::MatrixXd dR = testing::centralDifference(rot, q0);
      Eigen::MatrixXd Jw(3, 6);
      for (int j = 0; j < 6; ++j) {
        const Mat3 W = Eigen::Map<const Mat3>(dR.col(j).data()) * R0.transpose();
        Jw.col(j) = Vec3(W(2, 1), W(0, 2), W(1, 0));
      }
      const GeometricJacobian J = kin.jacobian(JointVector(q0));
      ASSERT_LT(testing::relativeError(J.topRows<3>(), Jv), 1e-8) << q0.transpose();
      ASSERT_LT(testing::relativeError(J.bottomRows<3>(), Jw), 1e-8) << q0.transpose();
      ASSERT_LT(testing::relativeError(kin.positionJacobian(JointVector(q0)), Jv), 1e-8);
    }
  }
}

TEST(Tx60Kinematics, JointLimitsAreTheDataSheetRanges) {
  const ArmModel m = ArmModel::tx60();
  const double deg = kPi / 180.0;
  EXPECT_NEAR(m.q_max(1), 127.5 * deg, 1e-12);
  EXPECT_NEAR(m.q_min(4), -122.5 * deg, 1e-12);
  EXPECT_NEAR(m.q_max(5), 270 * deg, 1e-12);
  const ArmKinematics kin(m);
  JointVector q = JointVector::Zero();
  EXPECT_TRUE(kin.withinLimits(q));
  q(2) = 143 * deg;
  EXPECT_FALSE(kin.withinLimits(q));
  EXPECT_NEAR(kin.clampToLimits(q)(2), 142.5 * deg, 1e-12);
  q(2) = std::nan("");
  EXPECT_FALSE(kin.withinLimits(q));
}

TEST(Tx60Kinematics, InvalidModelsAreRejectedByName) {
  ArmModel m = ArmModel::tx60();
  m.q_min(3) = m.q_max(3);
  try {
    ArmKinematics kin(m);
    FAIL() << "expected a throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("q_min/q_max"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("joint 4"), std::string::npos) << e.what();
  }
  m = ArmModel::tx60();
  m.qdot_max(0) = 0;
  EXPECT_THROW(ArmKinematics{m}, std::invalid_argument);
  m = ArmModel::tx60();
  m.flange_T_tool.linear() *= 2.0;
  EXPECT_THROW(ArmKinematics{m}, std::invalid_argument);
}

TEST(OrientationError, RotatesTheCurrentFrameOntoTheTarget) {
  DS_SEEDED_RNG(rng);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int c = 0; c < testing::testCases(50); ++c) {
    const Mat3 R = makePose(Vec3(n(rng), n(rng), n(rng)), Vec3::Zero()).linear();
    Vec3 e(n(rng), n(rng), n(rng));
    e *= 0.9 * kPi / std::max(1.0, e.norm());
    const Mat3 Rt = Eigen::AngleAxisd(e.norm(), e.normalized()).matrix() * R;
    ASSERT_NEAR((orientationError(Rt, R) - e).norm(), 0.0, 1e-9);
  }
}

}  // namespace
}  // namespace deformservo
