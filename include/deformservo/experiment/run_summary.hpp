#pragma once
// The result of one servo run in numbers (summary.json), accumulated one control tick at a
// time, and the combined table of a comparison experiment (Markdown and CSV).

#include <iosfwd>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <deformservo/core/types.hpp>
#include <deformservo/servo/loops.hpp>

namespace deformservo {

/// What a run is called and how it is judged.
struct RunSummaryConfig {
  std::string experiment;   ///< experiment (or comparison member) name
  std::string controller;   ///< e.g. "dynamic", "static", "adaptive"
  std::string estimator;    ///< e.g. "perspective", "broyden", "affine", "none"
  int h = 0;                ///< number of deformation features (size of y, dy, ydot, m)
  double dt = 0.004;        ///< s, control period
  double threshold = 1e-3;  ///< small_val: ||dy|| below it counts as converged (feature units)
  /// Per row of y: its name and unit (FeatureStack::coordinateName / unit); h each, or empty.
  std::vector<std::string> feature_names, feature_units;
  /// c_i of eq 2 on v (m/s, 3), or empty when the run has none.
  VecX velocity_limits;
  /// The law's rank-loss bound on sigma_min / sigma_max (PseudoInverseConfig), applied to J-hat
  /// and to the oracle alike at the oracle's samples.
  double singular_threshold = 0.02;
  void validate() const;
};

/// summary.json. Statistics are over the servo phase unless said otherwise; feature
/// quantities are in the features' units (px, rad or dimensionless), rates per second.
struct RunSummary {
  std::string experiment, controller, estimator;
  double threshold = 0.0;                                 ///< small_val used
  double dt = 0.0;                                        ///< s
  std::vector<std::string> feature_names, feature_units;  ///< as RunSummaryConfig
  VecX velocity_limits;                                   ///< m/s, as RunSummaryConfig
  /// Final ||dy|| below the threshold (a run that dips below and rises again has not).
  bool converged = false;
  /// s since the start of the servo phase: first time ||dy|| stays below the threshold until
  /// the end of the run; empty when not converged.
  std::optional<double> settle_time_s;
  VecX initial_error;             ///< h, dy at the first servo tick
  VecX final_error;               ///< h, dy at the last servo measurement
  double initial_error_norm = 0;  ///< ||initial_error||
  double final_error_norm = 0;    ///< ||final_error||
  double sim_time_s = 0;          ///< simulated time of the run, both phases: ticks * dt
  double wall_time_s = 0;         ///< s of wall-clock time, as reported by the runner
  long ticks = 0;                 ///< servo-phase control ticks
  long init_ticks = 0;            ///< initialisation-phase control ticks
  double max_ee_speed = 0;        ///< m/s, max ||v|| of the commands
  /// sqrt(mean over ticks of ||m - ydot||^2), units per s; empty without a finite sample.
  std::optional<double> flow_rms;
  VecX flow_rms_per_feature;  ///< h, per-coordinate RMS of m - ydot (NaN without a sample)
  /// sqrt(mean over consecutive ticks of ||(m_t - m_{t-1}) / dt||^2), units per s^2: how
  /// smooth the reconstructed flow is (Figs 27-29); empty without two finite samples.
  std::optional<double> flow_roughness;
  /// Mean ||J-hat - J_oracle||_F / ||J_oracle||_F over ticks with an oracle; empty without one.
  std::optional<double> jacobian_rel_error;
  /// Rank loss against the oracle, over the servo ticks with an oracle J (the samples):
  long oracle_samples = 0;
  /// min over the samples of the oracle's sigma_min / sigma_max (how near the plant came to a
  /// singular configuration); empty without a sample.
  std::optional<double> oracle_condition_min;
  long rank_loss_samples = 0;  ///< samples where J-hat is below singular_threshold
  /// Of those, the samples where the oracle is below it too (the plant near singular); the rest
  /// are the estimate's drift.
  long rank_loss_plant_singular = 0;
  long deadline_misses = 0;       ///< ticks that missed their period (both phases)
  long saturated_ticks = 0;       ///< ticks whose command was limited by eq 2
  long rank_deficient_ticks = 0;  ///< ticks whose pseudo-inverse was damped
};

/// What a tick may carry beyond core's TickRecord.
struct TickExtras {
  /// h x 3 true deformation Jacobian of the plant at this tick (same units as J); null = none.
  const DeformationJacobian* J_oracle = nullptr;
  bool deadline_missed = false;  ///< the tick overran its period
};

/// Accumulates a RunSummary from the ticks of a run. Construction allocates; add() and
/// addFinalMeasurement() do not.
class RunSummaryAccumulator {
 public:
  /// Throws std::invalid_argument on an invalid config.
  explicit RunSummaryAccumulator(RunSummaryConfig config);

  /// One control tick (usable as a TickObserver body). Throws std::invalid_argument when a
  /// vector's size differs from h.
  void add(const TickRecord& tick, const TickExtras& extras = {});
  /// One oracle sample: J-hat (h x 3) of a servo tick against the plant's true dy/dx there
  /// (same units), whenever the oracle finished (add() with TickExtras::J_oracle is the same
  /// for an oracle of the tick itself). Throws std::invalid_argument on other sizes.
  void addOracle(const DeformationJacobian& J, const DeformationJacobian& J_oracle);
  /// The servo loop's last measurement, taken at t (s since the servo phase started) and not
  /// followed by a command (FlowServoLoop and AdaptiveServoLoop stop there): it decides the
  /// final error and convergence. dy: h.
  void addFinalMeasurement(double t, const VecX& dy);
  /// addFinalMeasurement(result.settle_time, result.final_error), for the core's loops.
  void addFinalMeasurement(const ServoResult& result);
  /// Counts deadline misses reported apart from ticks (e.g. by the process runner).
  void addDeadlineMisses(long n) { deadline_misses_ += n; }

  /// The summary so far; wall_time_s as measured by the caller.
  RunSummary summary(double wall_time_s) const;

  const RunSummaryConfig& config() const { return config_; }

 private:
  void observeError(double t, const VecX& dy);

  RunSummaryConfig config_;
  long ticks_ = 0, init_ticks_ = 0;
  bool have_error_ = false;
  VecX initial_error_, final_error_;
  double below_since_ = 0.0;  ///< start of the current stretch below the threshold
  bool below_ = false;
  double max_speed_ = 0.0;
  VecX flow_sq_;  ///< per coordinate, sum of (m - ydot)^2
  long flow_samples_ = 0;
  VecX m_prev_;  ///< m of the previous servo tick (empty: none finite yet)
  double rough_sq_ = 0.0;
  long rough_samples_ = 0;
  double jac_rel_sum_ = 0.0;
  long jac_samples_ = 0;
  long oracle_samples_ = 0, rank_loss_ = 0, rank_loss_singular_ = 0;
  double oracle_condition_min_ = std::numeric_limits<double>::infinity();
  long deadline_misses_ = 0, saturated_ = 0, rank_deficient_ = 0;
};

/// Writes summary.json (one object, members in the order of RunSummary).
void writeSummaryJson(const RunSummary& summary, std::ostream& out);
/// Writes summary.json to `path`; throws std::runtime_error naming the path on failure.
void saveSummaryJson(const RunSummary& summary, const std::string& path);

/// Columns of the combined table, in order.
const std::vector<std::string>& summaryTableColumns();
/// One row per summary: a Markdown table (numbers to 4 significant digits, "-" for none).
void writeSummaryTableMarkdown(const std::vector<RunSummary>& summaries, std::ostream& out);
/// The same table as CSV (RFC 4180 quoting, full precision, empty cell for none).
void writeSummaryTableCsv(const std::vector<RunSummary>& summaries, std::ostream& out);
/// Writes `<stem>.md` and `<stem>.csv`; throws std::runtime_error naming the path on failure.
void saveSummaryTables(const std::vector<RunSummary>& summaries, const std::string& stem);
/// Writes `text` to `path`; throws std::runtime_error naming the path on failure.
void saveTextFile(const std::string& path, const std::string& text);

}  // namespace deformservo
