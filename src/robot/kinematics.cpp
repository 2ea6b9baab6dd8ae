#include <cmath>

#include <deformservo/core/check.hpp>
#include <deformservo/robot/kinematics.hpp>

namespace deformservo {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double deg(double d) { return d * kPi / 180.0; }

Pose dhTransform(const DhLink& l, double q) {
  const double th = q + l.theta_offset;
  const double ct = std::cos(th), st = std::sin(th);
  const double ca = std::cos(l.alpha), sa = std::sin(l.alpha);
  Pose T = Pose::Identity();
  T.linear() << ct, -st * ca, st * sa, st, ct * ca, -ct * sa, 0.0, sa, ca;
  T.translation() << l.a * ct, l.a * st, l.d;
  return T;
}

}  // namespace

ArmModel ArmModel::tx60() {
  ArmModel m;
  const double h = kPi / 2.0;
  m.dh[0] = {0.375, 0.0, -h, 0.0};
  m.dh[1] = {0.0, 0.290, 0.0, -h};
  m.dh[2] = {0.020, 0.0, h, h};
  m.dh[3] = {0.310, 0.0, -h, 0.0};
  m.dh[4] = {0.0, 0.0, h, 0.0};
  m.dh[5] = {0.070, 0.0, 0.0, 0.0};
  m.q_min << deg(-180), deg(-127.5), deg(-142.5), deg(-270), deg(-122.5), deg(-270);
  m.q_max << deg(180), deg(127.5), deg(142.5), deg(270), deg(132.5), deg(270);
  m.qdot_max << deg(435), deg(410), deg(540), deg(995), deg(1065), deg(1445);
  return m;
}

void ArmModel::validate() const {
  for (int i = 0; i < kArmJoints; ++i) {
    const DhLink& l = dh[static_cast<std::size_t>(i)];
    DS_REQUIRE(std::isfinite(l.d) && std::isfinite(l.a) && std::isfinite(l.alpha) &&
                   std::isfinite(l.theta_offset),
               "ArmModel.dh", describe("link ", i + 1, " has a non-finite parameter"));
    DS_REQUIRE(std::isfinite(q_min(i)) && std::isfinite(q_max(i)) && q_min(i) < q_max(i),
               "ArmModel.q_min/q_max",
               describe("joint ", i + 1, " needs finite q_min < q_max, got [", q_min(i), ", ",
                        q_max(i), "]"));
    DS_REQUIRE(std::isfinite(qdot_max(i)) && qdot_max(i) > 0, "ArmModel.qdot_max",
               describe("joint ", i + 1, " needs a positive finite speed, got ", qdot_max(i)));
  }
  DS_REQUIRE(flange_T_tool.matrix().allFinite(), "ArmModel.flange_T_tool", "non-finite entries");
  const Mat3 R = flange_T_tool.linear();
  DS_REQUIRE((R.transpose() * R - Mat3::Identity()).norm() < 1e-9 && R.determinant() > 0,
             "ArmModel.flange_T_tool", "rotation part is not a proper rotation");
}

ArmKinematics::ArmKinematics(ArmModel model) : model_(std::move(model)) { model_.validate(); }

Pose ArmKinematics::flangePose(const JointVector& q) const {
  Pose T = Pose::Identity();
  for (int i = 0; i < kArmJoints; ++i)
    T = T * dhTransform(model_.dh[static_cast<std::size_t>(i)], q(i));
  return T;
}

Pose ArmKinematics::toolPose(const JointVector& q) const {
  return flangePose(q) * model_.flange_T_tool;
}

GeometricJacobian ArmKinematics::jacobian(const JointVector& q) const {
  // Joint i turns about z_{i-1} through o_{i-1} (standard DH).
  std::array<Vec3, kArmJoints> z, o;
  Pose T = Pose::Identity();
  for (int i = 0; i < kArmJoints; ++i) {
    z[static_cast<std::size_t>(i)] = T.linear().col(2);
    o[static_cast<std::size_t>(i)] = T.translation();
    T = T * dhTransform(model_.dh[static_cast<std::size_t>(i)], q(i));
  }
  const Vec3 p = (T * model_.flange_T_tool).translation();
  GeometricJacobian J;
  for (int i = 0; i < kArmJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    J.block<3, 1>(0, i) = z[k].cross(p - o[k]);
    J.block<3, 1>(3, i) = z[k];
  }
  return J;
}

bool ArmKinematics::withinLimits(const JointVector& q) const {
  return q.allFinite() && (q.array() >= model_.q_min.array()).all() &&
         (q.array() <= model_.q_max.array()).all();
}

JointVector ArmKinematics::clampToLimits(const JointVector& q) const {
  return q.cwiseMax(model_.q_min).cwiseMin(model_.q_max);
}

Vec3 orientationError(const Mat3& R_target, const Mat3& R) {
  const Eigen::AngleAxisd aa(Mat3(R_target * R.transpose()));
  return aa.angle() * aa.axis();
}

}  // namespace deformservo
