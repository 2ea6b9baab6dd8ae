#pragma once
// One value of each message type with a distinct number in every field (no field equals its
// default or another field), shared by the translation tests, the log tests and the sample
// log that read_log.py checks. read_log.py repeats these numbers: change both together.

#include <deformservo/transport/messages.hpp>

namespace deformservo::testing {

inline Header sampleHeader(int base) {
  return Header{1'700'000'000'000'000 + base, 100 + base, 5'000'000'000 + base, 300 + base};
}

inline RobotState sampleRobotState() {
  RobotState v;
  v.header = sampleHeader(1);
  v.tick = 11;
  v.q.resize(6);
  v.q << 0.11, 0.12, 0.13, 0.14, 0.15, 0.16;
  v.qdot.resize(6);
  v.qdot << -0.21, -0.22, -0.23, -0.24, -0.25, -0.26;
  v.x = Vec3(0.31, 0.32, 0.33);
  v.xdot = Vec3(-0.41, -0.42, -0.43);
  v.ee_position = Vec3(0.51, 0.52, 0.53);
  v.ee_orientation = Eigen::Quaterniond(0.5, -0.5, 0.5, 0.5);  // (w, x, y, z), unit norm
  return v;
}

inline CameraImage sampleCameraImage() {
  CameraImage v;
  v.header = sampleHeader(2);
  v.tick = 12;
  v.capture_utime = 1'700'000'000'000'222;
  v.width = 5;
  v.height = 3;
  v.encoding = ImageEncoding::kGray8;
  v.data.resize(15);
  for (std::size_t i = 0; i < v.data.size(); ++i) v.data[i] = static_cast<std::uint8_t>(17 * i + 3);
  return v;
}

inline MarkersTruth sampleMarkersTruth() {
  MarkersTruth v;
  v.header = sampleHeader(3);
  v.tick = 13;
  v.r.resize(3, 2);
  v.r << 1.1, 2.1, 1.2, 2.2, 1.3, 2.3;  // columns r_1 = (1.1, 1.2, 1.3), r_2 = (2.1, 2.2, 2.3)
  v.s.resize(4);
  v.s << 301.5, 202.5, 303.5, 204.5;
  v.visible = {1, 0};
  return v;
}

inline FeaturePoints sampleFeaturePoints() {
  FeaturePoints v;
  v.header = sampleHeader(4);
  v.tick = 14;
  v.capture_utime = 1'700'000'000'000'444;
  v.s.resize(6);
  v.s << 10.5, 20.5, 30.5, 40.5, 50.5, 60.5;
  v.valid = {1, 0, 1};
  return v;
}

inline JacobianEstimate sampleJacobian() {
  JacobianEstimate v;
  v.header = sampleHeader(5);
  v.tick = 15;
  v.capture_utime = 1'700'000'000'000'555;
  v.estimator = "broyden";
  v.point.resize(4, 3);
  v.point << 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12;  // row-major: point(r, c) = 3 r + c + 1
  v.deformation.resize(2, 3);
  v.deformation << -1, -2, -3, -4, -5, -6;
  return v;
}

inline Command sampleCommand() {
  Command v;
  v.header = sampleHeader(6);
  v.tick = 16;
  v.v = Vec3(0.061, -0.062, 0.063);
  v.v_saturated = {true, false, true};
  v.omega.resize(6);
  v.omega << 0.71, 0.72, 0.73, 0.74, 0.75, 0.76;
  v.omega_saturated = {0, 1, 0, 0, 1, 1};
  v.status = CommandStatus::kStaleInput;
  return v;
}

inline DeformationState sampleDeformation() {
  DeformationState v;
  v.header = sampleHeader(7);
  v.tick = 17;
  v.y = Vec2(1.1, 1.2);
  v.y_desired = Vec2(2.1, 2.2);
  v.dy = Vec2(-1.0, -1.01);
  v.m = Vec2(3.1, 3.2);
  v.ydot = Vec2(4.1, 4.2);
  v.phase = RunPhase::kServo;
  v.J.resize(2, kDof);
  v.J << 5.1, 5.2, 5.3, 6.1, 6.2, 6.3;
  return v;
}

inline Tick sampleTick() {
  Tick v;
  v.header = sampleHeader(8);
  v.tick = 18;
  v.sim_utime = 72'000;
  v.period_us = 4000;
  v.mode = TimingMode::kRealtime;
  return v;
}

inline ProcessStatus sampleStatus() {
  ProcessStatus v;
  v.header = sampleHeader(9);
  v.process = "estimate";
  v.pid = 4242;
  v.state = ProcessState::kFailed;
  v.tick = 19;
  v.deadline_misses = 3;
  v.messages_dropped = 5;
  v.detail = "inputs stale";
  return v;
}

}  // namespace deformservo::testing
