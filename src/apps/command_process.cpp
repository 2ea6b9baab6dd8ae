#include "command_process.hpp"

#include <array>

#include <deformservo/system/components.hpp>

#include "process.hpp"

namespace deformservo::apps {

int runCommandProcess(const ProcessArgs& args) {
  const SystemConfig& cfg = args.config;
  std::unique_ptr<CommandLaw> law =
      args.experiment ? makeCommandLaw(*args.experiment, cfg) : makeCommandLaw(cfg);
  apps::Process proc("command", cfg);
  Bus& bus = proc.bus();
  Publisher<Command> cmd_pub(bus, std::string(channels::kCommand));
  Publisher<DeformationState> def_pub(bus, std::string(channels::kDeformation));
  Command cmd;
  DeformationState def;
  std::int64_t done = -1, stale_sent = 0;
  std::string error;
  // When each input last arrived: each has its own staleness check.
  enum Input { kState, kPoints, kJacobian, kInputs };
  std::array<Clock::time_point, kInputs> last_input{};
  bool started = false;
  std::unique_ptr<Subscriber<RobotState>> states;
  std::unique_ptr<Subscriber<FeaturePoints>> points;
  std::unique_ptr<Subscriber<JacobianEstimate>> jacobians;
  auto tryStep = [&](Input arrived) {
    if (!started) last_input.fill(Clock::now());
    last_input[arrived] = Clock::now();
    started = true;
    const RobotState* s = states->latest();
    const FeaturePoints* p = points->latest();
    const JacobianEstimate* J = jacobians->latest();
    if (s == nullptr || p == nullptr || J == nullptr) return;
    if (s->tick != p->tick || J->tick != s->tick || s->tick <= done) return;
    const CommandStatus st = law->step(s->tick, s, p, J, cmd, def);
    cmd.header.utime = s->header.utime;
    if (!cmd_pub.publish(cmd, &error)) proc.status().detail = error;
    if (st == CommandStatus::kOk) {
      def.header.utime = s->header.utime;
      def_pub.publish(def, &error);
    }
    done = s->tick;
    proc.status().tick = done;
  };
  // Each input from its own process only; what does not fit this run (another arm, k or
  // Jacobian size) is dropped and counted.
  states = std::make_unique<Subscriber<RobotState>>(
      bus, std::string(channels::kRobotState), [&](const RobotState&) { tryStep(kState); },
      [&](const RobotState& m, std::string* why) {
        return proc.fromPeer("sim", m.header.source, why) && law->accepts(m, why);
      });
  points = std::make_unique<Subscriber<FeaturePoints>>(
      bus, std::string(channels::kFeaturePoints), [&](const FeaturePoints&) { tryStep(kPoints); },
      [&](const FeaturePoints& m, std::string* why) {
        return proc.fromPeer("track", m.header.source, why) && law->accepts(m, why);
      });
  jacobians = std::make_unique<Subscriber<JacobianEstimate>>(
      bus, std::string(channels::kJacobian), [&](const JacobianEstimate&) { tryStep(kJacobian); },
      [&](const JacobianEstimate& m, std::string* why) {
        return proc.fromPeer("estimate", m.header.source, why) && law->accepts(m, why);
      });
  proc.waitForPeers({"sim", "track", "estimate"});
  proc.setState(ProcessState::kRunning,
                std::string("law ") + (args.experiment ? toString(args.experiment->controller.law)
                                                       : cfg.law.c_str()));
  const auto period = std::chrono::microseconds(std::llround(cfg.period * 1e6));
  // Lockstep ticks advance only when the sim steps, so a slow tick is not a stale one: there
  // the watchdog waits as long as the sim waits for a command (else a zero command could
  // pre-empt the real one and the run would depend on the machine's load).
  const auto stale_after =
      cfg.mode == TimingMode::kLockstep
          ? std::max<std::chrono::microseconds>(period * cfg.stale_ticks,
                                                std::chrono::milliseconds(cfg.command_timeout_ms))
          : period * cfg.stale_ticks;
  auto next_stale = Clock::now();
  while (!apps::g_stop) {
    if (proc.handle(std::chrono::milliseconds(std::max<long>(1, period.count() / 1000))) < 0 &&
        !apps::g_stop)
      throw std::runtime_error("LCM failed");
    const auto now = Clock::now();
    const auto oldest = *std::min_element(last_input.begin(), last_input.end());
    if (started && now - oldest > stale_after && now >= next_stale) {
      // An input stopped: zero velocity, so a sim that is still alive holds the arm.
      const std::int64_t t = states->latest() ? states->latest()->tick : done + 1;
      law->stale(t, cmd);
      cmd.header.utime = wallClockUtime();
      cmd_pub.publish(cmd, &error);
      ++stale_sent;
      next_stale = now + period;
      static constexpr const char* kNames[kInputs] = {"ROBOT_STATE", "FEATURE_POINTS", "JACOBIAN"};
      const auto which =
          std::min_element(last_input.begin(), last_input.end()) - last_input.begin();
      proc.status().detail =
          std::string(kNames[which]) + " stale: " + std::to_string(stale_sent) + " zero commands";
    }
  }
  if (started) {  // stopping: a last zero velocity for whatever still listens (the arm)
    law->stale(states->latest() ? states->latest()->tick : done + 1, cmd);
    cmd.header.utime = wallClockUtime();
    cmd_pub.publish(cmd, &error);
  }
  proc.setState(ProcessState::kStopping, "stopped");
  return 0;
}

}  // namespace deformservo::apps
