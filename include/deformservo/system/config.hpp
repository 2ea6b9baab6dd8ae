#pragma once
// Configuration of one experiment run by the system (embedded runner or the four processes):
// a plain value with defaults from the analytic scenes. The process mains fill it from
// command-line flags (parseSystemFlags), or from an experiment file (systemConfigFor in
// system/experiment.hpp, which also builds the components from the file).

#include <cstdint>
#include <string>
#include <vector>

#include <deformservo/robot/arm.hpp>
#include <deformservo/transport/messages.hpp>

namespace CLI {
class App;
}

namespace deformservo {

struct SystemConfig {
  std::string scene = "foam";             ///< analytic scene: beam | foam | point
  std::string law = "dynamic";            ///< dynamic (eqs 34-36) | static (eq 73)
  std::string estimator = "perspective";  ///< perspective | broyden | affine
  std::string tracker = "ideal";          ///< ideal (truth pixels) | klt (rendered images)
  ArmKind arm = ArmKind::kTx60;           ///< --arm tx60 | ideal (or kinematic)
  TimingMode mode = TimingMode::kLockstep;
  double period = 0.004;   ///< s, control tick (section 6.1)
  double duration = 20.0;  ///< s, longest servo phase after the exploratory motion
  /// Camera frames per second; 0 = one frame per tick. Images are rendered only for klt.
  double camera_fps = 0.0;
  double pixel_noise = 0.0;  ///< px, ideal tracker noise (standard deviation)
  std::uint64_t seed = 1;    ///< of the ideal tracker's noise
  /// Command sends zero velocity when any of its inputs is older than this many ticks.
  int stale_ticks = 2;
  /// Sim holds the arm still when no command arrived for this many ticks.
  int hold_ticks = 2;
  /// Lockstep: how long (ms) the sim waits for the command of a tick before it steps without.
  int command_timeout_ms = 1000;
  /// Embedded runner: stop at ||dy|| < small_val (Algorithm 1 step 10); else run the duration.
  bool stop_on_convergence = true;
  std::string lcm_url;   ///< empty = defaultUdpmUrl()
  std::string log_path;  ///< LCM log of every channel; empty = none
  /// The camera frames in the sim's record and the embedded log (--log-images,
  /// --log-image-every); lcm-logger, a separate program, logs the wire as it is.
  ImageLogPolicy log_images;
  /// header.run_id of the run's messages (BusIdentity); 0: the launcher picks one at random.
  std::int64_t run_id = 0;
  /// Throws std::invalid_argument naming the field and what was expected.
  void validate() const;
};

/// Registers the system flags on a program's command line (CLI11), each writing into *config:
/// names as the fields, '-' for '_' (--scene, --law, --estimator, --tracker, --arm
/// tx60|ideal|kinematic, --mode lockstep|realtime, --period, --duration, --camera-fps,
/// --pixel-noise,
/// --seed, --stale-ticks, --hold-ticks, --command-timeout-ms, --stop-on-convergence 0|1,
/// --lcm-url, --log, --log-images jpeg|png|raw|none, --log-image-every, --run-id). Call
/// config->validate() after parsing.
void addSystemFlags(CLI::App& app, SystemConfig* config);
/// The system flags alone: parses args into *config and validates it. Throws
/// std::invalid_argument naming the flag on an unknown flag, a missing or malformed value.
void parseSystemFlags(const std::vector<std::string>& args, SystemConfig* config);
/// The flags that reproduce config (for the launcher to hand to each process).
std::vector<std::string> toFlags(const SystemConfig& config);

const char* toString(TimingMode mode);

}  // namespace deformservo
