#pragma once
// What every run of an experiment (experiment.hpp) shares, however it runs (embedded:
// deformservo::runExperiment, system/run.hpp; or on the processes): its options, progress and
// outcome, the output directory's check, its target y*, the TX-60's start joints, and
// comparisons, which run each member by a given runner.

#include <atomic>
#include <chrono>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <deformservo/experiment/run_summary.hpp>
#include <deformservo/runner/experiment.hpp>
#include <deformservo/runner/live.hpp>

namespace deformservo::runner {

/// Progress of a run, reported a few times per simulated second.
struct Progress {
  const std::string& experiment;
  const char* phase;   ///< "target", "init", "servo", then "done" once
  double sim_time;     ///< s since the run started (all phases)
  double total_time;   ///< s, the longest the run can take (all phases)
  double error_norm;   ///< ||dy|| (NaN before the first servo tick)
  double ticks_per_s;  ///< control ticks per wall-clock second, over the last >= 0.2 s
  double threshold = std::numeric_limits<double>::quiet_NaN();  ///< small_val
  /// s at which the servo phase starts (NaN while unknown: the adaptive law's sampling).
  double servo_start = std::numeric_limits<double>::quiet_NaN();
};
using ProgressCallback = std::function<void(const Progress&)>;

/// Turns a run's ticks into Progress reports: ticks/s over the last 0.2-0.4 s of wall time
/// (from the previous window's start), not since the start, as the target phase and the
/// set-up would weigh on it for the whole run.
class ProgressMeter {
 public:
  /// callback may be empty (then report() does nothing). servo_start: s at which the servo
  /// phase starts, NaN while unknown (the adaptive law's sampling).
  ProgressMeter(const ProgressCallback& callback, const std::string& experiment, double duration,
                double small_val, double servo_start);
  /// phase: "target", "init", "servo" or "done"; t: s since the run started; ticks: control
  /// ticks so far (0 in the target phase).
  void report(const char* phase, double t, double error_norm, long ticks);
  /// The servo phase began at t (s), once known.
  void setServoStart(double t) { servo_start_ = t; }
  double servoStart() const { return servo_start_; }

 private:
  struct Anchor {
    double wall = -1.0;
    long ticks = 0;
  };
  const ProgressCallback& callback_;
  const std::string& experiment_;
  double duration_, small_val_, servo_start_;
  std::chrono::steady_clock::time_point wall0_ = std::chrono::steady_clock::now();
  Anchor window_, previous_;
};

struct RunOptions {
  std::string out_dir;  ///< run directory (a comparison's members go in subdirectories)
  ProgressCallback progress;
  /// Python 3 with matplotlib, and tools/ holding plot_run.py and plot_compare.py; the plots
  /// are skipped (with a note) when either is empty.
  std::string python;
  std::string tools_dir;
  /// --multiprocess: the processes' LCM URL (empty: the default udpm URL).
  std::string lcm_url;
  /// --multiprocess: the sim keeps the control period on the wall clock (TimingMode::kRealtime)
  /// instead of waiting for each command (lockstep).
  bool realtime = false;
  /// Each tick for a live view (deformservo run --view), or empty.
  LiveCallback live;
  /// Non-zero (a signal number) asks the run to stop: its log and trace are closed intact and
  /// it throws Interrupted. Null: never.
  const std::atomic<int>* stop = nullptr;
};

/// A run stopped through RunOptions::stop (SIGINT, SIGTERM; the processes stopped first);
/// deformservo run exits 130.
class Interrupted : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// What one run (or member) produced.
struct RunOutcome {
  RunSummary summary;
  std::string dir;
  std::vector<std::string> files;  ///< written, relative to dir
  std::vector<std::string> notes;  ///< e.g. a plot step that failed
  /// For a control law: converged below small_val. For a feed-forward run: it ran its course.
  bool ok = false;
};

/// The file names a run (or a comparison, in its directory) may write.
const std::vector<std::string>& runOutputNames();

/// Decides before a run whether `dir` (created when missing) can take its outputs: a writable
/// directory (a file is created and removed in it), in which no output name is a symlink (a
/// run never writes through one) or something that is not a regular file. Outputs of an
/// earlier run there (any of runOutputNames) are removed when `replace`, else refused, so
/// that no run's files are mixed with another's. Throws std::invalid_argument naming the path
/// and the reason. A comparison checks its members' directories too. Returns the files
/// removed (paths). Files in `keep` (a report's log and experiment) are neither.
std::vector<std::string> checkOutputDirectory(const std::string& dir, const ExperimentSpec& spec,
                                              bool replace,
                                              const std::vector<std::string>& keep = {});

/// How one member of a comparison is run: embedded (deformservo::runExperiment,
/// system/run.hpp) or on the processes.
using MemberRunner = std::function<RunOutcome(const ExperimentSpec&, const RunOptions&)>;

/// Runs a comparison: every member by `run` in out_dir/<member>, then summary.md /
/// summary.csv and the combined plots in out_dir.
std::vector<RunOutcome> runComparison(const ExperimentSpec& spec, const RunOptions& options,
                                      std::vector<std::string>* files, const MemberRunner& run);

/// y* of the experiment's target: given, the analytic scene's, or read on a copy of the plant
/// moved by the displacement. target_pixels: the copy's marker pixels (2k, px), empty when y*
/// was given.
VecX computeTarget(const ExperimentSpec& spec, VecX* target_pixels = nullptr);
/// The TX-60's joints that put its tool at x (m, scene frame) pointing down, as a run starts;
/// throws config::ConfigError at robot.base_offset when the arm cannot reach it.
JointVector startJoints(const ExperimentSpec& spec, const Vec3& x);

}  // namespace deformservo::runner
