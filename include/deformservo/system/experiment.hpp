#pragma once
// The four components built from an experiment file (runner/experiment.hpp) instead of the
// flags of SystemConfig: the Bullet soft body or the analytic stand-in, the rig's camera, the
// experiment's tracker, estimator, gains and target. Every law runs as components: the flow
// laws (dynamic, static), the feed-forward path and Algorithm 2 (adaptive).
//
// Per tick the components run the law as the embedded runner (runSingle) does, with one
// convention apart: runSingle senses once more after its last command (the final measurement,
// the loops' break) and commands nothing there, while the components answer every tick
// with a command. A run of the components therefore has one tick more (the last, or the one
// where ||dy|| < small_val): its COMMAND is not applied by runSingle, and outputsFromChannels
// takes that tick as the final measurement only. With the ideal arm the trajectories are
// otherwise the same; with the TX-60 the estimator's x-dot differs (runSingle: the previous
// command, section 4.4; the components: ROBOT_STATE's measured x-dot).

#include <memory>
#include <string>
#include <vector>

#include <deformservo/plant/soft_body_plant.hpp>
#include <deformservo/runner/builders.hpp>
#include <deformservo/runner/experiment.hpp>
#include <deformservo/runner/runner.hpp>
#include <deformservo/system/components.hpp>
#include <deformservo/system/embedded.hpp>

namespace deformservo {

/// The Bullet soft body of a scene as the sim's deformable object.
class BulletObject final : public DeformableObject {
 public:
  /// Builds the plant of `scene` and holds it still for `hold` s (ticks of `period` s), as
  /// the embedded runner does before a run.
  BulletObject(const config::SceneSpec& scene, double hold, double period);
  int markerCount() const override { return plant_.markerCount(); }
  /// The end effector after the hold (m, scene frame): the run's x(0).
  const Vec3& endEffector() const { return plant_.endEffector(); }
  /// dt = 0 (the sim's first observation): no step; else one plant tick with the end
  /// effector at x. tool and dt are the plant's own (the scene's period).
  void step(const Vec3& x, const Pose& tool, double dt, Eigen::Matrix3Xd& r) override;
  /// plant::SoftBodyPlant::oraclePixelJacobian (the plant restored after it); false once the
  /// plant is unstable.
  bool oracle(PointJacobian& Js) override;
  /// runner::sceneFacets of the plant.
  void facets(std::vector<Facet>& out) const override;
  bool healthy() const { return plant_.healthy(); }

 private:
  plant::SoftBodyPlant plant_;
};

/// Throws std::invalid_argument naming the file and controller.law for a law the components do
/// not run (none today: dynamic, static, adaptive and feedforward all run).
void requireComponentLaw(const runner::ExperimentSpec& spec);

/// `flags` with the experiment's period, duration, law, estimator, tracker, arm, camera rate
/// and seed: what the process mains read of a SystemConfig (mode, URL, stale and hold ticks,
/// timeouts stay as given).
SystemConfig systemConfigFor(const runner::ExperimentSpec& spec, SystemConfig flags = {});

/// Ticks the sim runs at most: the exploratory motion (adaptive: P + 1 approach timeouts), then
/// duration / period + 1 servo ticks.
long runTicks(const runner::ExperimentSpec& spec);

/// The components of `spec`; `flags` gives stale_ticks and hold_ticks. The sim computes the
/// oracle when outputs.oracle_period > 0, at the ticks where runSingle does: every
/// oracle_period / period ticks counted from tick 0, after the first servo tick. Throw
/// std::invalid_argument (requireComponentLaw, or a spec the components reject).
std::unique_ptr<Sim> makeSim(const runner::ExperimentSpec& spec, const SystemConfig& flags = {});
std::unique_ptr<Track> makeTrack(const runner::ExperimentSpec& spec);
std::unique_ptr<Estimate> makeEstimate(const runner::ExperimentSpec& spec);
/// y_star: the target when already computed (h), else runner::computeTarget(spec).
std::unique_ptr<CommandLaw> makeCommandLaw(const runner::ExperimentSpec& spec,
                                           const SystemConfig& flags = {},
                                           const VecX* y_star = nullptr);
/// All four of `spec` (default flags) and their values.
ComponentLoop makeLoop(const runner::ExperimentSpec& spec);

/// Runs the components of `spec` in one process in the per-tick order of components.hpp until
/// ||dy|| < small_val in the servo phase or runTicks(spec) ticks (a check of the processes
/// without a network).
EmbeddedResult runExperimentEmbedded(const runner::ExperimentSpec& spec,
                                     const EmbeddedObserver& observer = {});

/// One tick of a run as its channels carried it (the first message of each channel for it).
struct LoggedTick {
  bool have_state = false, have_points = false, have_jacobian = false, have_command = false,
       have_deformation = false, have_truth = false, have_oracle = false;
  RobotState state;
  FeaturePoints points;
  JacobianEstimate jacobian;
  Command command;
  DeformationState deformation;
  MarkersTruth truth;       ///< MARKERS_TRUTH (the video)
  JacobianEstimate oracle;  ///< ORACLE (jacobian_rel_error)
};

/// The channels of an LCM log of a run, by tick.
struct RunChannels {
  std::vector<LoggedTick> ticks;  ///< index = tick
  long deadline_misses = 0;       ///< the sim's last STATUS (0 without one)
  long dropped = 0;               ///< events that did not decode
};

/// Reads ROBOT_STATE, FEATURE_POINTS, JACOBIAN, COMMAND, DEFORMATION, MARKERS_TRUTH, ORACLE and
/// the sim's STATUS of a log. Throws std::runtime_error naming the path when it cannot be read.
RunChannels readRunChannels(const std::string& path);

/// Turns the channels of a run of `spec` into the outputs of an embedded run in options.out_dir:
/// summary.json, trace.csv (outputs.trace) and the plots (outputs.plots), with the ticks before
/// the end of the exploration as the initialisation phase. The run ends at the first servo
/// tick with ||dy|| < small_val, or after duration: that tick is the final measurement (see
/// the convention above). jacobian_rel_error: J-hat against each ORACLE, mapped to the
/// deformation Jacobian at the tick's FEATURE_POINTS, as runSingle does. video.avi
/// (outputs.video): rendered from MARKERS_TRUTH and FEATURE_POINTS at runSingle's frame
/// times with its renderer and overlays (runner::RunImages), the same frames as runSingle's.
/// Throws std::runtime_error when the channels miss a tick of the run (MARKERS_TRUTH for the
/// video) or an output cannot be written.
runner::RunOutcome outputsFromChannels(const runner::ExperimentSpec& spec,
                                       const RunChannels& channels,
                                       const runner::RunOptions& options, double wall_time_s);

}  // namespace deformservo
