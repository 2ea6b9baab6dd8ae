#include "run_log.hpp"

#include <cmath>
#include <stdexcept>

#include <deformservo/transport/channels.hpp>

namespace deformservo::runner {

RunLog::RunLog(const std::string& path, int k, int h, const VecX& y_star)
    : path_(path), log_(path) {
  points_.s.resize(2 * k);
  points_.valid.assign(static_cast<std::size_t>(k), 1);
  jacobian_.point.resize(2 * k, kDof);
  jacobian_.deformation.resize(h, kDof);
  deformation_.y_desired = y_star;
}

template <typename T>
void RunLog::put(std::int64_t utime, std::string_view channel, const T& value,
                 LcmType<T>* scratch) {
  std::string error;
  if (!encode(value, scratch, &bytes_, &error)) {
    throw std::runtime_error(path_ + ": cannot encode " + std::string(channel) + ": " + error);
  }
  if (!log_.write(utime, channel, bytes_.data(), bytes_.size())) {
    throw std::runtime_error(path_ + ": cannot write " + std::string(channel));
  }
}

void RunLog::add(long tick, double t, double dt, const TickRecord& r, const PointJacobian& Js,
                 const std::string& estimator, const JointVector* q, const JointVector* qdot,
                 const Vec3& xdot, const Vec3& tool_position,
                 const Eigen::Quaterniond& tool_orientation, const JointVector* omega) {
  const std::int64_t utime = std::llround(t * 1e6);
  const Header header{utime, tick};
  tick_.header = header;
  tick_.tick = tick;
  tick_.sim_utime = utime;
  tick_.period_us = static_cast<std::int32_t>(std::lround(dt * 1e6));
  put(utime, channels::kTick, tick_, &tick_msg_);

  state_.header = header;
  state_.tick = tick;
  if (q && qdot) {
    state_.q = *q;
    state_.qdot = *qdot;
  }
  state_.x = r.x;
  state_.xdot = xdot;
  state_.ee_position = tool_position;
  state_.ee_orientation = tool_orientation;
  put(utime, channels::kRobotState, state_, &state_msg_);

  points_.header = header;
  points_.tick = tick;
  points_.capture_utime = utime;
  // The trace keeps a lost marker's held pixel; so does FEATURE_POINTS (no NaN on the bus).
  for (Eigen::Index i = 0; i < r.s.size(); ++i) {
    points_.s(i) = std::isfinite(r.s(i)) ? r.s(i) : 0.0;
  }
  put(utime, channels::kFeaturePoints, points_, &points_msg_);

  jacobian_.header = header;
  jacobian_.tick = tick;
  jacobian_.capture_utime = utime;
  jacobian_.estimator = estimator;
  jacobian_.point = Js;
  jacobian_.deformation = r.J;
  put(utime, channels::kJacobian, jacobian_, &jacobian_msg_);

  command_.header = header;
  command_.tick = tick;
  command_.v = r.v;
  for (int i = 0; i < kDof; ++i) command_.v_saturated[static_cast<std::size_t>(i)] = r.saturated;
  if (omega) {
    command_.omega = *omega;
    command_.omega_saturated.assign(static_cast<std::size_t>(omega->size()), 0);
  }
  put(utime, channels::kCommand, command_, &command_msg_);

  deformation_.header = header;
  deformation_.tick = tick;
  deformation_.y = r.y;
  deformation_.dy = r.dy;
  deformation_.m = r.m;
  deformation_.ydot = r.ydot;
  deformation_.phase = r.phase == ServoPhase::kServo ? RunPhase::kServo : RunPhase::kInit;
  deformation_.J = r.J;
  put(utime, channels::kDeformation, deformation_, &deformation_msg_);
}

void RunLog::addOracle(long tick, double t, const PointJacobian& Js, double t_published) {
  const std::int64_t utime = std::llround(t * 1e6);
  oracle_.header = Header{utime, oracles_++};  // seq: the channel's own counter
  oracle_.tick = tick;
  oracle_.capture_utime = utime;
  oracle_.estimator = "oracle";
  oracle_.point = Js;
  oracle_.deformation.resize(0, kDof);
  put(std::llround(t_published * 1e6), channels::kOracle, oracle_, &jacobian_msg_);
}

void RunLog::addFinal(long tick, double t, const VecX& dy) {
  const std::int64_t utime = std::llround(t * 1e6);
  deformation_.header = Header{utime, tick};  // the next after the last tick's
  deformation_.tick = tick;
  deformation_.dy = dy;
  deformation_.y = deformation_.y_desired + dy;
  deformation_.m.setZero();
  deformation_.ydot.setZero();
  deformation_.phase = RunPhase::kFinal;
  put(utime, channels::kDeformation, deformation_, &deformation_msg_);
}

void RunLog::close() { log_.flush(); }

}  // namespace deformservo::runner
