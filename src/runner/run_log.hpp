#pragma once
// The LCM log of an embedded run: per control tick the channels the processes would publish
// (docs/channels.md: TICK, ROBOT_STATE, FEATURE_POINTS, JACOBIAN, COMMAND, DEFORMATION, and
// ORACLE for the ticks the run computes it, written when it finishes),
// stamped with simulated time so that two runs of one experiment give identical logs.

#include <cstdint>
#include <string>
#include <vector>

#include <deformservo/robot/kinematics.hpp>
#include <deformservo/servo/loops.hpp>
#include <deformservo/transport/bus.hpp>
#include <deformservo/transport/translation.hpp>

namespace deformservo::runner {

class RunLog {
 public:
  /// k markers, h features, y_star (h). Throws std::runtime_error naming the path.
  RunLog(const std::string& path, int k, int h, const VecX& y_star);
  /// One tick that started at simulated time t (s). Js: the point Jacobian estimate in use
  /// (2k x 3, px/m). The robot at the tick's measurement, as the sim's ROBOT_STATE: q, qdot
  /// the arm's joints (rad, rad/s) or null (no arm); xdot the velocity of the step into x
  /// (m/s); the tool's position (m) and orientation in the robot base frame. omega: the
  /// tick's joint command (rad/s) or null.
  void add(long tick, double t, double dt, const TickRecord& r, const PointJacobian& Js,
           const std::string& estimator, const JointVector* q, const JointVector* qdot,
           const Vec3& xdot, const Vec3& tool_position, const Eigen::Quaterniond& tool_orientation,
           const JointVector* omega);
  /// The plant's true point Jacobian (2k x 3, px/m) at `tick`'s measurement (time t), on
  /// ORACLE, logged at t_published, when it finished (as the sim publishes it).
  void addOracle(long tick, double t, const PointJacobian& Js, double t_published);
  /// The loop's last measurement at `tick` (simulated time t, s): a DEFORMATION with phase
  /// FINAL and no command after it, as the command process ends a run. dy: h; y is y* + dy
  /// and the flows are zero (the loops keep neither).
  void addFinal(long tick, double t, const VecX& dy);
  void close();
  std::int64_t events() const { return log_.eventCount(); }

 private:
  template <typename T>
  void put(std::int64_t utime, std::string_view channel, const T& value, LcmType<T>* scratch);

  std::string path_;
  LogWriter log_;
  std::vector<std::uint8_t> bytes_;
  Tick tick_;
  RobotState state_;
  FeaturePoints points_;
  JacobianEstimate jacobian_, oracle_;
  std::int64_t oracles_ = 0;  ///< ORACLE messages so far (their seq)
  Command command_;
  DeformationState deformation_;
  tick_t tick_msg_;
  robot_state_t state_msg_;
  feature_points_t points_msg_;
  jacobian_t jacobian_msg_;
  command_t command_msg_;
  deformation_t deformation_msg_;
};

}  // namespace deformservo::runner
