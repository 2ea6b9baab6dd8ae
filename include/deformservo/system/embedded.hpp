#pragma once
// The embedded default: the four components in one process, called directly in the per-tick
// order of components.hpp, deterministically; optionally every channel is recorded to an LCM
// log (memq bus + RecordingBus, stamped with simulated time), as the processes would publish.

#include <functional>
#include <vector>

#include <deformservo/system/components.hpp>

namespace deformservo {

struct EmbeddedResult {
  bool converged = false;           ///< ||dy|| < small_val reached in the servo phase
  long servo_ticks = 0;             ///< servo ticks commanded before convergence (or in all)
  long init_ticks = 0;              ///< ticks of the exploratory motion
  long ticks = 0;                   ///< ticks run in all
  double final_error_norm = 0.0;    ///< ||dy|| at the last tick
  VecX final_error;                 ///< dy at the last tick (h)
  Vec3 final_x = Vec3::Zero();      ///< m, scene frame
  bool non_finite_command = false;  ///< a NaN/inf command was replaced by zero
  std::int64_t log_events = 0;      ///< events written to the log (0 without a log)
};

/// Everything of one tick, for tests and plots (valid during the call).
struct EmbeddedTick {
  const RobotState& state;
  const FeaturePoints& points;
  const JacobianEstimate& jacobian;
  const Command& command;
  const DeformationState& deformation;
  const MarkersTruth& truth;
  /// The oracle that finished at this tick (its own tick is an earlier one), or nullptr
  /// (Sim::oracle).
  const JacobianEstimate* oracle;
};
using EmbeddedObserver = std::function<void(const EmbeddedTick&)>;

/// The tick loop has just computed, for an observer.
EmbeddedTick observedTick(const ComponentLoop& loop);
/// Fills what the end of a run gives: converged, servo_ticks (from result.ticks and
/// init_ticks when not converged), final_x and non_finite_command.
void finishResult(const ComponentLoop& loop, EmbeddedResult& result);

/// Runs config (mode is ignored: embedded runs are lockstep by construction). Throws
/// std::invalid_argument on an invalid config, std::runtime_error when the log cannot be
/// written.
EmbeddedResult runEmbedded(const SystemConfig& config, const EmbeddedObserver& observer = {});

}  // namespace deformservo
