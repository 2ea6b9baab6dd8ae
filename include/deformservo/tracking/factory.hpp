#pragma once
// Chooses the tracker named in the experiment config.

#include <memory>
#include <string>

#include <deformservo/tracking/klt_tracker.hpp>
#include <deformservo/tracking/tracker.hpp>

namespace deformservo {

enum class TrackerKind {
  kIdeal,  ///< analytic pixels + noise, dropouts, delay ("ideal")
  kKlt,    ///< pyramidal Lucas-Kanade on the images ("klt")
};

/// "ideal" or "klt"; throws std::invalid_argument naming `key` and the accepted values.
TrackerKind trackerKindFromString(const std::string& value, const std::string& key = "tracker");
const char* toString(TrackerKind kind);

struct TrackerSettings {
  TrackerKind kind = TrackerKind::kKlt;
  int markers = 0;  ///< k (the KLT tracker takes it from klt.initial_pixels)
  /// Hz, the camera's frames: a component given the truth every tick measures only when a
  /// frame is due and holds the last measurement between (0 = every tick). The KLT tracker
  /// sees only the frames it is given.
  double frame_rate = 0.0;
  IdealTrackerConfig ideal;
  KltTrackerConfig klt;
};

/// Throws std::invalid_argument on inconsistent settings (e.g. a marker count that differs
/// from the number of initial pixels of the KLT tracker).
std::unique_ptr<MarkerTracker> makeTracker(const TrackerSettings& settings);

}  // namespace deformservo
