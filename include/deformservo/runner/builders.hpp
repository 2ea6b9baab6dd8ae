#pragma once
// The pieces of an experiment that both the embedded runner and the LCM system build from an
// ExperimentSpec: the camera rig, the estimator, Algorithm 1's configuration, the arm and the
// tracker settings, and the plot step of the outputs. One definition, so that the two run the
// same experiment.

#include <memory>
#include <string>

#include <deformservo/camera/pinhole_camera.hpp>
#include <deformservo/estimation/estimator.hpp>
#include <deformservo/robot/resolver.hpp>
#include <deformservo/runner/experiment.hpp>
#include <deformservo/runner/runner.hpp>
#include <deformservo/servo/loops.hpp>
#include <deformservo/tracking/factory.hpp>

namespace deformservo::runner {

/// The camera both as eq 6 (truth pixels) and as the renderer's pinhole model (images).
struct Rig {
  PinholeCamera pinhole;
  double frame_rate = 250.0;  ///< Hz, frames seen by the tracker
  const PerspectiveCamera& perspective() const { return pinhole.perspective(); }
};

/// The scene file's camera (Bullet plant) or the analytic scene's (analytic plant), without
/// distortion: the controllers' measurements and the images agree with eq 6.
Rig makeRig(const ExperimentSpec& e);

/// Truth pixels (2k, px; NaN for a marker behind the camera or outside the image) of the
/// marker world positions r (m).
void projectMarkers(const Rig& rig, const std::vector<Vec3>& r, VecX& s);

/// The estimator of estimator.type with its gains, for k markers. Throws
/// std::invalid_argument for a type without an estimator (e.g. none).
std::unique_ptr<PointJacobianEstimator> makeEstimator(const EstimatorSpec& s, int k);

/// Algorithm 1's configuration: the paper's for the features, with the experiment's law, gains,
/// timing, exploration and eq 2 limits.
FlowServoConfig flowConfig(const ExperimentSpec& e, const FeatureStack& features);

/// The configurations of AdaptiveServoLoop (law adaptive) and FeedForwardLoop (feedforward):
/// the paper's, with the experiment's gains, samples, path, timing and eq 2 limits.
AdaptiveServoConfig adaptiveConfig(const ExperimentSpec& e);
FeedForwardConfig feedForwardConfig(const ExperimentSpec& e);

/// Ticks of Algorithm 1 step 1 (the exploratory motion).
long explorationTicks(const ExperimentSpec& e);

/// The TX-60 model of the runs (no tool offset) and the resolver's joint limits (eq 2 on the
/// joints: the drives' maxima capped by robot.joint_velocity_limit).
ArmKinematics armKinematics(const ExperimentSpec& e);
ResolverConfig resolverConfig(const ExperimentSpec& e);

/// The tracker of tracker.* for the rig. truth0: the markers' truth pixels at the start (2k),
/// the KLT tracker's initial pixels.
TrackerSettings trackerSettings(const ExperimentSpec& e, const Rig& rig, const VecX& truth0);

/// Runs tools/plot_run.py on out.dir when outputs.plots is on, adding the PNGs it wrote to
/// out.files (or a note when it failed or no Python is configured).
void writePlots(const ExperimentSpec& e, const RunOptions& options, RunOutcome& out);

/// A string quoted for /bin/sh.
std::string shellQuote(const std::string& s);

}  // namespace deformservo::runner
