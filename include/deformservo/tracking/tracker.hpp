#pragma once
// Marker trackers (issue 5): camera frames in, marker pixels s_i(t) with validity flags and the
// frame's capture time out. Two implementations behind one interface: the ideal tracker (the
// analytic projection plus noise, dropouts and delay) and the KLT tracker on images.

#include <cstdint>
#include <random>
#include <vector>

#include <opencv2/core/mat.hpp>

#include <deformservo/core/types.hpp>

namespace deformservo {

/// One camera frame as the trackers receive it.
struct TrackerFrame {
  double time = 0.0;                          ///< s, capture time
  const cv::Mat* image = nullptr;             ///< CV_8UC1; needed by image trackers
  const std::vector<Vec2>* truth = nullptr;   ///< analytic pixels (px), NaN = not visible;
                                              ///< needed by the ideal tracker only
  const MarkerMask* truth_visible = nullptr;  ///< 0 = not drawn (occluded); null = all drawn
};

/// What the controllers receive.
struct MarkerMeasurement {
  VecX s;              ///< 2k px, marker i in rows 2i, 2i+1; entries of invalid markers are NaN
  MarkerMask valid;    ///< k flags, 1 = measured in this frame
  double time = 0.0;   ///< s, capture time of the frame the pixels come from
  long frame = -1;     ///< index of that frame (count of frames given to the tracker, from 0)
  bool ready = false;  ///< false while the tracker has no output yet
};

class MarkerTracker {
 public:
  virtual ~MarkerTracker() = default;
  virtual int markerCount() const = 0;
  /// Processes one frame; `out` is resized on the first call only. Returns out.ready.
  virtual bool track(const TrackerFrame& frame, MarkerMeasurement& out) = 0;
  /// Forgets all state (the next frame initialises again).
  virtual void reset() = 0;
};

/// One marker hidden from the tracker over [start, start + duration) of frame time (s).
struct MarkerOcclusion {
  int marker = -1;  ///< -1 = none
  double start = 0.0, duration = 0.0;
  bool covers(int i, double t) const { return i == marker && t >= start && t < start + duration; }
};

struct IdealTrackerConfig {
  double noise_std = 0.0;  ///< px, Gaussian, independent per coordinate and frame
  /// Probability in [0, 1) that a visible marker is not reported; not on frame 0, the frame the
  /// tracker is initialised on (as the KLT, which must find every marker there).
  double dropout_rate = 0.0;
  /// Output at frame n is the measurement of frame n - delay; before that, of frame 0 (the
  /// initialisation, the latest measurement the controller has).
  int delay_frames = 0;
  MarkerOcclusion occlusion;  ///< a marker not reported for a while (frame time, s; not frame 0)
  std::uint64_t seed = 1;
  /// Markers whose truth lies outside [0, width) x [0, height) are invalid (0 = no check).
  int width = 0, height = 0;
  void validate() const;
};

/// The analytic projection plus configurable noise, dropouts and delay: for fast batch runs
/// and tests that must not depend on image processing. Deterministic for a seed.
class IdealTracker final : public MarkerTracker {
 public:
  IdealTracker(int markers, IdealTrackerConfig config);
  int markerCount() const override { return k_; }
  bool track(const TrackerFrame& frame, MarkerMeasurement& out) override;
  void reset() override;

 private:
  int k_;
  IdealTrackerConfig config_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_;
  std::uniform_real_distribution<double> uniform_;
  std::vector<MarkerMeasurement> ring_;  ///< delay_frames + 1 slots, frame n in n % size
  long frames_ = 0;
};

}  // namespace deformservo
