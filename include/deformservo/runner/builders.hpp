#pragma once
// The pieces of an experiment that both the embedded runner and the LCM system build from an
// ExperimentSpec: the camera rig, the estimator, Algorithm 1's configuration, the arm and the
// tracker settings, and the plot step of the outputs. One definition, so that the two run the
// same experiment.

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include <deformservo/camera/pinhole_camera.hpp>
#include <deformservo/camera/renderer.hpp>
#include <deformservo/camera/video_recorder.hpp>
#include <deformservo/estimation/estimator.hpp>
#include <deformservo/plant/soft_body_plant.hpp>
#include <deformservo/robot/resolver.hpp>
#include <deformservo/runner/experiment.hpp>
#include <deformservo/runner/runner.hpp>
#include <deformservo/servo/loops.hpp>
#include <deformservo/tracking/factory.hpp>

namespace deformservo::runner {

/// The experiment's camera at run time, built from its one description (CameraRig): as eq 6
/// (truth pixels) and as the renderer's pinhole model (images).
struct Rig {
  PinholeCamera pinhole;
  double frame_rate = 30.0;  ///< Hz, frames seen by the tracker
  const PerspectiveCamera& perspective() const { return pinhole.perspective(); }
};

/// The scene file's camera (Bullet plant) or the analytic scene's (analytic plant), without
/// distortion: the controllers' measurements and the images agree with eq 6.
Rig makeRig(const ExperimentSpec& e);

/// Truth pixels (2k, px; NaN for a marker behind the camera or outside the image) of the
/// marker world positions r (m).
void projectMarkers(const Rig& rig, const std::vector<Vec3>& r, VecX& s);

/// Algorithm 1's configuration: the paper's for the features, with the experiment's law, gains,
/// timing, exploration and eq 2 limits.
FlowServoConfig flowConfig(const ExperimentSpec& e, const FeatureStack& features);

/// What summary.json says of the run before its first tick: names, law, estimator, h, dt,
/// small_val, the features' names and units and the eq 2 limits. One for every runner.
RunSummaryConfig summaryConfig(const ExperimentSpec& e, const FeatureStack& features);

/// The configurations of AdaptiveServoLoop (law adaptive) and FeedForwardLoop (feedforward):
/// the paper's, with the experiment's gains, samples, path, timing and eq 2 limits.
AdaptiveServoConfig adaptiveConfig(const ExperimentSpec& e);
FeedForwardConfig feedForwardConfig(const ExperimentSpec& e);

/// Ticks of Algorithm 1 step 1 (the exploratory motion).
long explorationTicks(const ExperimentSpec& e);
/// The Bullet oracle of outputs.oracle_settle (fixed: OracleConfig{}; settled).
inline plant::OracleConfig oracleConfig(const ExperimentSpec& e) {
  return e.outputs.oracle_settled ? plant::OracleConfig::settled() : plant::OracleConfig{};
}

/// The TX-60 model of the runs (no tool offset) and the resolver's joint limits (eq 2 on the
/// joints: the drives' maxima capped by robot.joint_velocity_limit).
ArmKinematics armKinematics(const ExperimentSpec& e);
ResolverConfig resolverConfig(const ExperimentSpec& e);

/// The tracker of tracker.* for the rig. truth0: the markers' truth pixels at the start (2k),
/// the KLT tracker's initial pixels.
TrackerSettings trackerSettings(const ExperimentSpec& e, const Rig& rig, const VecX& truth0);

/// What the camera sees of a Bullet plant at its current state (world, m): the boundary
/// triangles of its mesh, each with an albedo of its own in [0.95, 1] (a fixed texture that
/// moves with the object, for the tracker to see a surface rather than a flat colour), and the
/// tool at its current position: the rod as an 8-sided prism from its tip along rod_axis, the
/// gripper as two jaws either side of the held box (y) and a palm below it. Replaces `out`.
void sceneFacets(const plant::SoftBodyPlant& plant, std::vector<Facet>& out);

/// The images of a run as the embedded runner renders them: the tracker's frames (KLT only) at
/// the rig's rate and video.avi's at outputs.video_fps, from one renderer (one noise
/// sequence), overlays as in docs/outputs.md (tracked markers and feature lines red, target
/// pixels green). Rendering the same markers at the same times gives the same frames.
class RunImages {
 public:
  /// target_pixels: 2k px or empty (no target marks); video_path: empty for no video.
  RunImages(const ExperimentSpec& e, const Rig& rig, const VecX& target_pixels,
            const std::string& video_path);
  struct Due {
    bool tracker = false;  ///< a camera frame for the tracker
    bool video = false;    ///< a video frame
    bool any() const { return tracker || video; }
  };
  /// Frames due at time t (s) of the run; marks them taken (FrameClock::due).
  Due due(double t);
  /// True when render() draws for `due` (a KLT frame or a video frame).
  bool needsImage(const Due& due) const { return (due.tracker && klt_) || due.video; }
  /// Renders the markers (world frame, m) over the facets (null: none) when `due` needs an
  /// image; image() holds it.
  void render(const Due& due, const std::vector<Vec3>& markers,
              const std::vector<Facet>* facets = nullptr);
  const cv::Mat& image() const { return image_; }
  /// Writes image() with the tracked pixels s (2k px) and their valid flags over it, and the
  /// caption in its corner.
  void writeVideo(const VecX& s, const MarkerMask& valid, const VideoCaption& caption = {});
  long videoFrames() const { return video_ ? video_->frames() : 0; }
  void closeVideo() {
    if (video_) video_->close();
  }

 private:
  bool klt_;
  FrameClock clock_;
  std::optional<MarkerRenderer> renderer_;
  std::optional<VideoRecorder> video_;
  std::optional<FrameClock> video_clock_;
  VecX target_pixels_;
  cv::Mat image_;
};

/// Runs tools/plot_run.py on out.dir when outputs.plots is on, adding the PNGs it wrote to
/// out.files (or a note when it failed or no Python is configured).
void writePlots(const ExperimentSpec& e, const RunOptions& options, RunOutcome& out);

}  // namespace deformservo::runner
