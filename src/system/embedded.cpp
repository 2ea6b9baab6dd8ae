#include <optional>

#include <deformservo/system/embedded.hpp>
#include <deformservo/system/recorder.hpp>

namespace deformservo {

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

  std::optional<Recorder> rec;
  if (!config.log_path.empty()) rec.emplace(config.log_path, config.period, config.log_images);

  EmbeddedResult result;
  result.init_ticks = law.explorationTicks();
  result.ticks = loop.run(
      runTicks(config), [&] { return config.stop_on_convergence && law.converged(); },
      [&](long) {
        if (rec) rec->publish(loop);
        if (observer) observer(observedTick(loop));
        if (sim.tick() >= law.explorationTicks()) {
          result.final_error = law.error();
          result.final_error_norm = law.errorNorm();
        }
      });
  finishResult(loop, result);
  if (rec) {
    rec->finish();
    result.log_events = rec->eventCount();
  }
  return result;
}

}  // namespace deformservo
