#pragma once
// Replay: an estimator run offline over a recorded LCM log (FEATURE_POINTS and ROBOT_STATE
// in, JACOBIAN estimates out), so estimators can be compared on identical data.

#include <cstdint>
#include <functional>
#include <string>

#include <deformservo/system/config.hpp>
#include <deformservo/transport/messages.hpp>

namespace deformservo {

struct ReplayResult {
  std::int64_t updates = 0;   ///< estimator updates (ticks with both inputs)
  std::int64_t unpaired = 0;  ///< FEATURE_POINTS without the ROBOT_STATE of their tick
  std::int64_t dropped = 0;   ///< events that did not decode
};

/// Runs makeEstimate(config) (config.estimator, scene, period) over the log at `path`, in log
/// order, and calls `out` with each estimate. Throws std::runtime_error naming the path when
/// the log cannot be read.
ReplayResult replayEstimates(const std::string& path, const SystemConfig& config,
                             const std::function<void(const JacobianEstimate&)>& out);

}  // namespace deformservo
