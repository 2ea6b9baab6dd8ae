#pragma once
// The four components built from an experiment file (runner/experiment.hpp) instead of the
// flags of SystemConfig: the Bullet soft body or the analytic stand-in, the rig's camera, the
// experiment's tracker, estimator, gains and target. Every law runs as components: the flow
// laws (dynamic, static), the feed-forward path and Algorithm 2 (adaptive).
//
// The components answer every tick with a command, the last too (FINAL, or the one where the
// duration ends); that command is never applied, and outputsFromChannels takes its tick as
// the final measurement (Algorithm 1 step 10). The estimator's x-dot is ROBOT_STATE's measured
// one (section 4.4), the command itself for the ideal arm.

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <deformservo/plant/oracle_worker.hpp>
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
  BulletObject(const config::SceneSpec& scene, double hold, double period,
               plant::OracleConfig oracle = {});
  int markerCount() const override { return plant_.markerCount(); }
  /// The end effector after the hold (m, scene frame): the run's x(0).
  const Vec3& endEffector() const { return plant_.endEffector(); }
  /// dt = 0 (the sim's first observation): no step; else one plant tick with the end
  /// effector at x. tool and dt are the plant's own (the scene's period).
  void step(const Vec3& x, const Pose& tool, double dt, Eigen::Matrix3Xd& r) override;
  /// plant::SoftBodyPlant::oraclePixelJacobian on a second plant of the scene, on a thread
  /// of its own (plant::OracleWorker); false once the plant is unstable.
  bool startOracle() override;
  void collectOracle(PointJacobian& Js) override { Js = oracle_.collect(); }
  /// runner::sceneFacets of the plant.
  void facets(std::vector<Facet>& out) const override;
  bool healthy() const override { return plant_.healthy(); }

 private:
  plant::SoftBodyPlant plant_;
  plant::OracleWorker oracle_;
};

struct RunChannels;

/// video.avi of a run of the components, frame by frame from its ticks, with the renderer,
/// overlays and frame clock of runner::RunImages: written live by runExperiment and from a log
/// by outputsFromChannels, the same frames either way.
class RunVideo {
 public:
  RunVideo(const runner::ExperimentSpec& spec, const VecX& target_pixels, const std::string& path);
  /// Tick i of `channels`, at t = i period (summed), with the object at that tick: takes
  /// the frames due; renders the markers of the last tick so far with MARKERS_TRUTH and
  /// FEATURE_POINTS over the object's surface, and writes a video frame with those points
  /// and a caption (tick i - 2's DEFORMATION, the convention of the earlier runner's videos)
  /// when one is due. Before any such tick the frames due pass unrendered.
  void add(const RunChannels& channels, long i, double t, const DeformableObject& object);
  /// The last frame rendered, or null.
  const cv::Mat* image() const { return images_.image().empty() ? nullptr : &images_.image(); }
  long frames() const { return images_.videoFrames(); }
  void close() { images_.closeVideo(); }

 private:
  runner::RunImages images_;
  std::vector<Vec3> markers_;
  std::vector<Facet> facets_;
  long seen_ = -1;  // the last tick with MARKERS_TRUTH and FEATURE_POINTS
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
/// oracle when outputs.oracle_period > 0: every oracle_period / period ticks counted from
/// tick 0, after the first servo tick (OracleSchedule). Throw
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
  bool realtime = false;          ///< a TICK said TimingMode::kRealtime

  /// The entry of `tick` (grown to it), or null for a tick no run reaches (negative, >= 1e8).
  LoggedTick* slot(std::int64_t tick);
  /// Keeps m as the message of its tick on that channel unless one came first.
  template <class Message>
  void keep(const Message& m, bool LoggedTick::*have, Message LoggedTick::*field) {
    if (LoggedTick* s = slot(m.tick); s && !(s->*have)) {
      s->*field = m;
      s->*have = true;
    }
  }
  /// The computed tick of `loop` (before advance()), as a Recorder logs it.
  void add(const ComponentLoop& loop);
  /// Sizes entries up to `count` ticks like tick 0's messages (after its add()), with nothing
  /// kept in them, so that add() does not allocate for those ticks; trim() ends the entries at
  /// the ticks actually added.
  void presize(std::size_t count);
  void trim(std::size_t count) { ticks.resize(std::min(count, ticks.size())); }
};

/// Reads TICK, ROBOT_STATE, FEATURE_POINTS, JACOBIAN, COMMAND, DEFORMATION, MARKERS_TRUTH,
/// ORACLE and the sim's STATUS of a log. Throws std::runtime_error naming the path when it cannot
/// be read.
RunChannels readRunChannels(const std::string& path);

/// Turns the channels of a run of `spec` into its outputs in options.out_dir, the one rule for
/// every run (embedded, on the processes, reported from a log):
/// summary.json, trace.csv (outputs.trace) and the plots (outputs.plots), with the ticks before
/// the end of the exploration as the initialisation phase. The run ends at the first servo
/// tick with ||dy|| < small_val, or after duration: that tick is the final measurement (see
/// the convention above). jacobian_rel_error: J-hat against each ORACLE, mapped to the
/// deformation Jacobian at the tick's FEATURE_POINTS. video.avi (outputs.video): RunVideo
/// over a replayed plant, the frames runExperiment writes live.
/// A FINAL DEFORMATION is the final measurement whatever else its tick carries.
/// kEveryTick (lockstep logs): throws std::runtime_error when the channels miss a tick of the
/// run (MARKERS_TRUTH for the video). kGaps (real-time logs, where lcm-logger or a late process
/// can miss messages): a tick without all of its messages is left out and counted in a note,
/// the video holds the last frame's markers, and a log without a FINAL ends at its last
/// DEFORMATION. Either way a log without MARKERS_TRUTH gives no video, with a note. Throws
/// std::runtime_error when an output cannot be written.
enum class LogCompleteness { kEveryTick, kGaps };
runner::RunOutcome outputsFromChannels(const runner::ExperimentSpec& spec,
                                       const RunChannels& channels,
                                       const runner::RunOptions& options, double wall_time_s,
                                       LogCompleteness completeness = LogCompleteness::kEveryTick);

/// One estimator replayed over the channels of a run (replayExperiment).
struct EstimatorReplay {
  std::string estimator;
  long updates = 0;  ///< ticks with ROBOT_STATE and FEATURE_POINTS
  /// As summary.json's: mean ||J-hat - J_oracle||_F / ||J_oracle||_F over the ORACLE ticks of
  /// the servo phase; and sqrt(mean ||m - ydot||^2), m = J-hat x-dot of this estimator against
  /// the run's measured flow, over the servo ticks, with its roughness. Empty without a sample.
  std::optional<double> jacobian_rel_error, flow_rms, flow_roughness;
  /// For the estimator the run used (the log's JACOBIAN names it): the largest and the mean
  /// ||Js-hat - Js-hat logged||_F / ||Js-hat logged||_F over the ticks; empty for another one.
  std::optional<double> online_max_difference, online_mean_difference;
};

/// Runs each of `estimators` (registry names; the experiment's gamma for its own estimator,
/// the registry's default for another) over the channels of a run of `spec`, with the
/// experiment's features, period and flow filter, in tick order up to the run's final
/// measurement, as the estimate process would have; `out` receives every estimate. A tick
/// without ROBOT_STATE and FEATURE_POINTS is skipped. Throws std::invalid_argument for an
/// unknown estimator or the adaptive law (whose J is not an estimate of the Jacobian).
std::vector<EstimatorReplay> replayExperiment(
    const RunChannels& channels, const runner::ExperimentSpec& spec,
    const std::vector<std::string>& estimators,
    const std::function<void(const JacobianEstimate&)>& out = {});

/// `deformservo report`: the outputs of a run of `spec` from its LCM log (any kind: an embedded
/// run's, the processes' in lockstep or real time), read with kGaps when its TICKs say real
/// time. wall_time_s is unknown (null). Throws as readRunChannels and outputsFromChannels.
runner::RunOutcome reportFromLog(const std::string& log, const runner::ExperimentSpec& spec,
                                 const runner::RunOptions& options);

}  // namespace deformservo
