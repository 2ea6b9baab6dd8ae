#include <memory>
#include <optional>

#include <deformservo/system/embedded.hpp>
#include <deformservo/system/image_log.hpp>
#include <deformservo/transport/bus.hpp>
#include <deformservo/transport/channels.hpp>

namespace deformservo {

namespace {

/// Publishers of every channel on a recording bus.
struct Recorder {
  Recorder(const std::string& path, const std::int64_t* utime, const ImageLogPolicy& policy)
      : images(policy),
        memq("memq://"),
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
    if (sim.image() != nullptr) {
      if (const CameraImage* kept = images.forLog(*sim.image()))
        check(image.publish(*kept, &error));
    }
    check(truth.publish(sim.truth(), &error));
    check(state.publish(sim.state(), &error));
    check(tick.publish(t, &error));
    if (p != nullptr) check(points.publish(*p, &error));
    if (J != nullptr) check(jacobian.publish(*J, &error));
    check(command.publish(c, &error));
    if (d != nullptr) check(deformation.publish(*d, &error));
  }

  ImageLogFilter images;  // the frames thinned and compressed for the log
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

EmbeddedTick observedTick(const ComponentLoop& loop) {
  const Sim& sim = *loop.sim;
  return {sim.state(),      loop.points, loop.jacobian, loop.command,
          loop.deformation, sim.truth(), sim.oracle()};
}

void finishResult(const ComponentLoop& loop, EmbeddedResult& result) {
  const CommandLaw& law = *loop.law;
  result.converged = law.converged();
  result.servo_ticks =
      law.converged() ? law.servoTicksToConvergence() : result.ticks - result.init_ticks - 1;
  result.final_x = loop.sim->state().x;
  result.non_finite_command = law.nonFinite();
}

EmbeddedResult runEmbedded(const SystemConfig& config, const EmbeddedObserver& observer) {
  config.validate();
  ComponentLoop loop = makeLoop(config);
  const Sim& sim = *loop.sim;
  const CommandLaw& law = *loop.law;

  std::int64_t utime = 0;
  std::unique_ptr<Recorder> rec;
  if (!config.log_path.empty())
    rec = std::make_unique<Recorder>(config.log_path, &utime, config.log_images);

  const long max_ticks = runTicks(config);
  EmbeddedResult result;
  result.init_ticks = law.explorationTicks();
  Tick tick;
  tick.period_us = static_cast<std::int32_t>(std::llround(config.period * 1e6));
  tick.mode = TimingMode::kLockstep;
  for (long i = 0; i < max_ticks; ++i) {
    const std::int64_t t = sim.tick();
    utime = sim.state().header.utime;
    loop.compute();
    // The run's last tick: the oracle still being computed comes out with it.
    if (i + 1 == max_ticks || (config.stop_on_convergence && law.converged()))
      loop.sim->finishOracle();
    if (rec) {
      tick.tick = t;
      tick.sim_utime = utime;
      tick.header.utime = utime;
      rec->publish(tick, sim, loop.pointsOrNull(), loop.jacobianOrNull(), loop.command,
                   loop.status == CommandStatus::kOk ? &loop.deformation : nullptr);
    }
    if (observer) observer(observedTick(loop));
    result.ticks = i + 1;
    if (t >= law.explorationTicks()) {
      result.final_error = law.error();
      result.final_error_norm = law.errorNorm();
    }
    if (config.stop_on_convergence && law.converged()) break;
    loop.advance();
  }
  finishResult(loop, result);
  if (rec) {
    rec->log.flush();
    result.log_events = rec->log.eventCount();
  }
  return result;
}

}  // namespace deformservo
