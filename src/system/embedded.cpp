#include <memory>
#include <optional>

#include <deformservo/system/embedded.hpp>
#include <deformservo/transport/bus.hpp>
#include <deformservo/transport/channels.hpp>

namespace deformservo {

namespace {

/// Publishers of every channel on a recording bus.
struct Recorder {
  Recorder(const std::string& path, const std::int64_t* utime)
      : memq("memq://"),
        log(path),
        bus(memq, log, [utime]() { return *utime; }),
        tick(bus, std::string(channels::kTick)),
        state(bus, std::string(channels::kRobotState)),
        image(bus, std::string(channels::kCameraImage)),
        truth(bus, std::string(channels::kMarkersTruth)),
        points(bus, std::string(channels::kFeaturePoints)),
        jacobian(bus, std::string(channels::kJacobian)),
        command(bus, std::string(channels::kCommand)),
        deformation(bus, std::string(channels::kDeformation)) {}

  void publish(const Tick& t, const Sim& sim, const FeaturePoints* p, const JacobianEstimate* J,
               const Command& c, const DeformationState* d) {
    std::string error;
    auto check = [&](bool ok) {
      if (!ok) throw std::runtime_error("embedded runner: " + error);
    };
    if (sim.image() != nullptr) check(image.publish(*sim.image(), &error));
    check(truth.publish(sim.truth(), &error));
    check(state.publish(sim.state(), &error));
    check(tick.publish(t, &error));
    if (p != nullptr) check(points.publish(*p, &error));
    if (J != nullptr) check(jacobian.publish(*J, &error));
    check(command.publish(c, &error));
    if (d != nullptr) check(deformation.publish(*d, &error));
  }

  LcmBus memq;
  LogWriter log;
  RecordingBus bus;
  Publisher<Tick> tick;
  Publisher<RobotState> state;
  Publisher<CameraImage> image;
  Publisher<MarkersTruth> truth;
  Publisher<FeaturePoints> points;
  Publisher<JacobianEstimate> jacobian;
  Publisher<Command> command;
  Publisher<DeformationState> deformation;
};

}  // namespace

EmbeddedResult runEmbedded(const SystemConfig& config, const EmbeddedObserver& observer) {
  config.validate();
  std::unique_ptr<Sim> sim = makeSim(config);
  std::unique_ptr<Track> track = makeTrack(config);
  std::unique_ptr<Estimate> estimate = makeEstimate(config);
  std::unique_ptr<CommandLaw> law = makeCommandLaw(config);

  std::int64_t utime = 0;
  std::unique_ptr<Recorder> rec;
  if (!config.log_path.empty()) rec = std::make_unique<Recorder>(config.log_path, &utime);

  const long max_ticks = runTicks(config);
  EmbeddedResult result;
  result.init_ticks = law->explorationTicks();
  FeaturePoints points;
  JacobianEstimate jacobian;
  Command command;
  DeformationState deformation;
  Tick tick;
  tick.period_us = static_cast<std::int32_t>(std::llround(config.period * 1e6));
  tick.mode = TimingMode::kLockstep;
  for (long i = 0; i < max_ticks; ++i) {
    const std::int64_t t = sim->tick();
    utime = sim->state().header.utime;
    const bool have_points = track->step(t, &sim->truth(), sim->image(), points);
    points.header.utime = utime;
    if (have_points) {
      estimate->step(points, sim->state(), jacobian);
      jacobian.header.utime = utime;
    }
    const CommandStatus status = law->step(t, &sim->state(), have_points ? &points : nullptr,
                                           have_points ? &jacobian : nullptr, command, deformation);
    command.header.utime = utime;
    deformation.header.utime = utime;
    const bool have_deformation = status == CommandStatus::kOk;
    if (rec) {
      tick.tick = t;
      tick.sim_utime = utime;
      tick.header.utime = utime;
      rec->publish(tick, *sim, have_points ? &points : nullptr, have_points ? &jacobian : nullptr,
                   command, have_deformation ? &deformation : nullptr);
    }
    if (observer)
      observer({sim->state(), points, jacobian, command, deformation, sim->truth(), sim->oracle()});
    result.ticks = i + 1;
    if (t >= law->explorationTicks()) {
      result.final_error = law->error();
      result.final_error_norm = law->errorNorm();
    }
    if (config.stop_on_convergence && law->converged()) break;
    sim->step(&command);
  }
  result.converged = law->converged();
  result.servo_ticks =
      law->converged() ? law->servoTicksToConvergence() : result.ticks - result.init_ticks - 1;
  result.final_x = sim->state().x;
  result.non_finite_command = law->nonFinite();
  if (rec) {
    rec->log.flush();
    result.log_events = rec->log.eventCount();
  }
  return result;
}

}  // namespace deformservo
