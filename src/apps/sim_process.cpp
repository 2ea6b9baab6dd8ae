#include "sim_process.hpp"

#include <set>
#include <thread>

#include <deformservo/system/components.hpp>
#include <deformservo/system/image_log.hpp>

#include "process.hpp"

namespace deformservo::apps {

int runSimProcess(const ProcessArgs& args, const SimProcessOptions& options) {
  const bool wait_peers = options.wait_peers;
  const std::string& record = options.record;
  const SystemConfig& cfg = args.config;

  std::unique_ptr<Sim> sim = args.experiment ? makeSim(*args.experiment, cfg) : makeSim(cfg);
  apps::Process proc("sim", cfg);
  Bus& bus = proc.bus();
  Publisher<Tick> tick_pub(bus, std::string(channels::kTick));
  Publisher<RobotState> state_pub(bus, std::string(channels::kRobotState));
  Publisher<CameraImage> image_pub(bus, std::string(channels::kCameraImage));
  Publisher<MarkersTruth> truth_pub(bus, std::string(channels::kMarkersTruth));
  Publisher<JacobianEstimate> oracle_pub(bus, std::string(channels::kOracle));
  // COMMAND and DEFORMATION only from the command process (the pid of its STATUS): no
  // other publisher moves the arm or ends the run.
  auto fromCommand = [&](std::int64_t source, std::string* why) {
    return proc.fromPeer("command", source, why);
  };
  Subscriber<Command> commands(bus, std::string(channels::kCommand), {},
                               [&](const Command& c, std::string* why) {
                                 return fromCommand(c.header.source, why) && sim->accepts(c, why);
                               });
  Subscriber<DeformationState> deformations(bus, std::string(channels::kDeformation), {},
                                            [&](const DeformationState& d, std::string* why) {
                                              return fromCommand(d.header.source, why);
                                            });
  std::unique_ptr<LogWriter> log;
  ImageLogFilter images(cfg.log_images);  // the frames thinned and compressed for the record
  std::vector<std::uint8_t> image_bytes;
  if (!record.empty()) {
    log = std::make_unique<LogWriter>(record);
    bus.subscribe(".*", [&](const ReceivedMessage& m) {
      if (m.channel == "LCM_SELF_TEST") return;
      if (m.channel != channels::kCameraImage) {
        log->write(m.recv_utime, m.channel, m.data, m.size);
      } else if (images.forLog(m.data, m.size, image_bytes)) {
        log->write(m.recv_utime, m.channel, image_bytes.data(), image_bytes.size());
      }
    });
  }
  proc.bus().setQueueCapacity(1000);  // one handle() may come after a whole tick's messages
  std::set<std::string> running;
  Subscriber<ProcessStatus> peers(
      bus, std::string(channels::kStatus),
      [&](const ProcessStatus& s) {
        if (s.state == ProcessState::kRunning) running.insert(s.process);
      },
      {}, Subscriber<ProcessStatus>::Sources::kAny);

  // Lockstep needs every peer subscribed before tick 0, or its first messages are lost.
  proc.setState(ProcessState::kStarting, "waiting for track, estimate, command");
  while (wait_peers && !apps::g_stop &&
         !(running.count("track") && running.count("estimate") && running.count("command"))) {
    bus.handle(std::chrono::milliseconds(20));
    proc.heartbeat();
  }
  proc.setState(ProcessState::kRunning, std::string("ticking, ") + toString(cfg.mode));

  const long ticks = args.experiment ? runTicks(*args.experiment) : runTicks(cfg);
  // Algorithm 1 step 10 / Algorithm 2 step 8 (experiments only): the command law says FINAL.
  const bool stops = args.experiment.has_value();
  bool final_tick = false;  // the law ended the run (FINAL)
  const auto period = std::chrono::microseconds(std::llround(cfg.period * 1e6));
  Tick tick;
  tick.period_us = static_cast<std::int32_t>(period.count());
  tick.mode = cfg.mode;
  std::int64_t misses = 0, holds = 0;
  std::string error;
  const auto start = Clock::now();
  for (long i = 0; i < ticks && !apps::g_stop; ++i) {
    const std::int64_t t = sim->tick();
    const std::int64_t utime = sim->state().header.utime;
    if (i + 1 == ticks) sim->finishOracle();  // the last tick: nothing comes out later
    if (sim->image() != nullptr && !image_pub.publish(*sim->image(), &error))
      throw std::runtime_error(error);
    if (!truth_pub.publish(sim->truth(), &error) || !state_pub.publish(sim->state(), &error))
      throw std::runtime_error(error);
    if (sim->oracle() != nullptr && !oracle_pub.publish(*sim->oracle(), &error))
      throw std::runtime_error(error);
    tick.header.utime = utime;
    tick.tick = t;
    tick.sim_utime = utime;
    if (!tick_pub.publish(tick, &error)) throw std::runtime_error(error);

    const auto deadline = cfg.mode == TimingMode::kLockstep
                              ? Clock::now() + std::chrono::milliseconds(cfg.command_timeout_ms)
                              : start + period * (i + 1);
    auto fresh = [&]() { return commands.latest() != nullptr && commands.latest()->tick == t; };
    while (!fresh() && !apps::g_stop) {
      const auto left =
          std::chrono::duration_cast<std::chrono::microseconds>(deadline - Clock::now());
      if (left.count() <= 0) break;
      bus.handle(std::chrono::milliseconds(left.count() >= 1000 ? left.count() / 1000 : 0));
    }
    if (!fresh()) ++misses;
    if (stops && fresh() && commands.latest()->status == CommandStatus::kOk) {
      // The command process publishes the tick's DEFORMATION right after its COMMAND.
      auto answered = [&]() {
        return deformations.latest() != nullptr && deformations.latest()->tick == t;
      };
      while (!answered() && !apps::g_stop && Clock::now() < deadline)
        bus.handle(std::chrono::milliseconds(1));
      if (answered()) sim->lawPhase(deformations.latest()->phase);
      if (answered() && deformations.latest()->phase == RunPhase::kFinal) {
        final_tick = true;
        proc.status().tick = t;
        break;
      }
    }
    if (cfg.mode == TimingMode::kRealtime) {
      // Wait out the period: the tick starts on the clock, not when the command came.
      std::this_thread::sleep_until(deadline);
    }
    if (sim->step(commands.latest()) == SimCommandUse::kStopped) ++holds;
    proc.status().tick = t;
    proc.status().deadline_misses = misses;
    proc.status().detail = "held still " + std::to_string(holds) + " ticks, " +
                           std::to_string(sim->limitedCommands()) + " commands beyond eq 2";
    proc.heartbeat();
  }
  // Ended by the law's FINAL: the oracle still being computed, for the record (after the last
  // tick's step, or when stopped, one may be running for a tick never published: left out).
  if (final_tick && sim->finishOracle() && !oracle_pub.publish(*sim->oracle(), &error))
    throw std::runtime_error(error);
  proc.heartbeat(true);  // the final deadline_misses, into the record too
  // The last tick's answers (COMMAND, DEFORMATION, JACOBIAN) for the record.
  const auto drain = Clock::now() + std::chrono::milliseconds(100);
  while (log && Clock::now() < drain) bus.handle(std::chrono::milliseconds(10));
  if (log) log->flush();
  proc.setState(ProcessState::kStopping, "done: " + std::to_string(misses) + " deadline misses, " +
                                             "held still " + std::to_string(holds) + " ticks");
  std::fprintf(stderr,
               "deformservo-sim: %ld ticks, %lld deadline misses, held still %lld ticks, %lld "
               "commands beyond eq 2 scaled into it%s\n",
               static_cast<long>(sim->tick()), static_cast<long long>(misses),
               static_cast<long long>(holds), static_cast<long long>(sim->limitedCommands()),
               final_tick ? ", ended at the law's final tick" : "");
  return 0;
}

}  // namespace deformservo::apps
