#include <cmath>
#include <stdexcept>
#include <unistd.h>

#include <deformservo/system/recorder.hpp>
#include <deformservo/transport/channels.hpp>

namespace deformservo {

namespace {

constexpr std::int64_t kStatusEveryUs = 100'000;  // the processes' heartbeat: 10 Hz
constexpr const char* kProcesses[] = {"sim", "track", "estimate", "command"};

}  // namespace

Recorder::Recorder(const std::string& path, double period, const ImageLogPolicy& policy)
    : period_us_(static_cast<std::int32_t>(std::llround(period * 1e6))),
      images_(policy),
      memq_("memq://"),
      log_(path),
      bus_(memq_, log_, [this]() { return utime_; }),
      tick_(bus_, std::string(channels::kTick)),
      state_(bus_, std::string(channels::kRobotState)),
      image_(bus_, std::string(channels::kCameraImage)),
      truth_(bus_, std::string(channels::kMarkersTruth)),
      points_(bus_, std::string(channels::kFeaturePoints)),
      jacobian_(bus_, std::string(channels::kJacobian)),
      command_(bus_, std::string(channels::kCommand)),
      deformation_(bus_, std::string(channels::kDeformation)),
      oracle_(bus_, std::string(channels::kOracle)),
      status_(bus_, std::string(channels::kStatus)) {
  status_message_.pid = static_cast<std::int32_t>(::getpid());
}

void Recorder::publish(const ComponentLoop& loop) {
  const Sim& sim = *loop.sim;
  utime_ = sim.state().header.utime;
  std::string error;
  auto check = [&](bool ok) {
    if (!ok) throw std::runtime_error("recorder: " + error);
  };
  if (sim.image() != nullptr) {
    if (const CameraImage* kept = images_.forLog(*sim.image()))
      check(image_.publish(*kept, &error));
  }
  check(truth_.publish(sim.truth(), &error));
  check(state_.publish(sim.state(), &error));
  Tick t;
  t.tick = sim.tick();
  t.sim_utime = utime_;
  t.header.utime = utime_;
  t.period_us = period_us_;
  t.mode = TimingMode::kLockstep;
  check(tick_.publish(t, &error));
  if (const FeaturePoints* p = loop.pointsOrNull()) check(points_.publish(*p, &error));
  if (const JacobianEstimate* J = loop.jacobianOrNull()) check(jacobian_.publish(*J, &error));
  check(command_.publish(loop.command, &error));
  if (loop.status == CommandStatus::kOk) check(deformation_.publish(loop.deformation, &error));
  if (const JacobianEstimate* o = sim.oracle()) check(oracle_.publish(*o, &error));
  last_tick_ = sim.tick();
  if (utime_ >= next_status_utime_) {
    status(ProcessState::kRunning, last_tick_);
    next_status_utime_ = utime_ + kStatusEveryUs;
  }
}

void Recorder::status(ProcessState state, std::int64_t tick) {
  status_message_.header.utime = utime_;
  status_message_.state = state;
  status_message_.tick = tick;
  status_message_.messages_dropped = static_cast<std::int64_t>(bus_.droppedCount());
  for (const char* p : kProcesses) {
    status_message_.process = p;
    std::string error;
    if (!status_.publish(status_message_, &error)) throw std::runtime_error("recorder: " + error);
  }
}

void Recorder::finish() {
  status(ProcessState::kStopping, last_tick_);
  log_.flush();
}

}  // namespace deformservo
