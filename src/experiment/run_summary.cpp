#include <charconv>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <limits>
#include <nlohmann/json.hpp>
#include <ostream>
#include <sstream>
#include <stdexcept>

#include <deformservo/control/pseudo_inverse.hpp>
#include <deformservo/core/check.hpp>
#include <deformservo/experiment/run_summary.hpp>

namespace deformservo {

void RunSummaryConfig::validate() const {
  DS_REQUIRE(h > 0, "RunSummaryConfig.h", describe("must be positive, got ", h));
  DS_REQUIRE(dt > 0 && std::isfinite(dt), "RunSummaryConfig.dt",
             describe("must be positive and finite, got ", dt));
  DS_REQUIRE(threshold > 0 && std::isfinite(threshold), "RunSummaryConfig.threshold",
             describe("must be positive and finite, got ", threshold));
  const auto named = [this](std::size_t n) { return n == 0 || n == static_cast<std::size_t>(h); };
  DS_REQUIRE(named(feature_names.size()) && feature_units.size() == feature_names.size(),
             "RunSummaryConfig.feature_names",
             describe("needs h = ", h, " names and units or none, got ", feature_names.size(),
                      " names and ", feature_units.size(), " units"));
  DS_REQUIRE(velocity_limits.size() == 0 || velocity_limits.size() == kDof,
             "RunSummaryConfig.velocity_limits",
             describe("needs ", kDof, " limits or none, got ", velocity_limits.size()));
  DS_REQUIRE(singular_threshold > 0 && singular_threshold < 1,
             "RunSummaryConfig.singular_threshold",
             describe("must be in (0, 1), got ", singular_threshold));
}

RunSummaryAccumulator::RunSummaryAccumulator(RunSummaryConfig config) : config_(std::move(config)) {
  config_.validate();
  initial_error_ = VecX::Constant(config_.h, std::numeric_limits<double>::quiet_NaN());
  final_error_ = initial_error_;
  flow_sq_ = VecX::Zero(config_.h);
}

void RunSummaryAccumulator::observeError(double t, const VecX& dy) {
  if (!have_error_) {
    initial_error_ = dy;
    have_error_ = true;
  }
  final_error_ = dy;
  const double err = dy.norm();
  if (err < config_.threshold) {  // NaN is never below
    if (!below_) below_since_ = t;
    below_ = true;
  } else {
    below_ = false;
  }
}

void RunSummaryAccumulator::add(const TickRecord& tick, const TickExtras& extras) {
  const Eigen::Index h = config_.h;
  DS_REQUIRE(tick.dy.size() == h && tick.ydot.size() == h && tick.m.size() == h,
             "RunSummaryAccumulator::add",
             describe("dy, ydot and m must have h = ", h, " entries, got ", tick.dy.size(), ", ",
                      tick.ydot.size(), ", ", tick.m.size()));
  if (extras.deadline_missed) ++deadline_misses_;
  if (tick.phase == ServoPhase::kInitialisation) {
    ++init_ticks_;
    return;
  }
  ++ticks_;
  observeError(tick.t, tick.dy);
  const double speed = tick.v.norm();
  if (std::isfinite(speed) && speed > max_speed_) max_speed_ = speed;
  if (tick.saturated) ++saturated_;
  if (tick.rank_deficient) ++rank_deficient_;
  // Only finite samples count: the flow filters start from zero and a lost marker may leave
  // a gap, neither of which says anything about the estimate.
  if ((tick.m - tick.ydot).allFinite()) {
    flow_sq_ += (tick.m - tick.ydot).cwiseAbs2();
    ++flow_samples_;
  }
  if (tick.m.allFinite()) {
    if (m_prev_.size() == h) {
      rough_sq_ += (tick.m - m_prev_).squaredNorm() / (config_.dt * config_.dt);
      ++rough_samples_;
      m_prev_ = tick.m;  // same size: no allocation
    } else {
      m_prev_ = tick.m;  // the first finite sample (allocates once)
    }
  }
  if (extras.J_oracle != nullptr) addOracle(tick.J, *extras.J_oracle);
}

void RunSummaryAccumulator::addOracle(const DeformationJacobian& J,
                                      const DeformationJacobian& J_oracle) {
  const int h = config_.h;
  const DeformationJacobian& Jo = J_oracle;
  DS_REQUIRE(
      Jo.rows() == h && J.rows() == h, "RunSummaryAccumulator::addOracle",
      describe("J and J_oracle must be ", h, " x 3, got ", J.rows(), " and ", Jo.rows(), " rows"));
  const double ref = Jo.norm();
  const double rel = (J - Jo).norm() / ref;
  if (ref > 0 && std::isfinite(rel)) {
    jac_rel_sum_ += rel;
    ++jac_samples_;
  }
  if (Jo.allFinite() && J.allFinite()) {
    const PseudoInverseReport plant = singularReport(Jo, config_.singular_threshold);
    const PseudoInverseReport est = singularReport(J, config_.singular_threshold);
    ++oracle_samples_;
    if (plant.sigma_max > 0) {
      oracle_condition_min_ = std::min(oracle_condition_min_, plant.sigma_min / plant.sigma_max);
    }
    if (est.rank_deficient) {
      ++rank_loss_;
      if (plant.rank_deficient) ++rank_loss_singular_;
    }
  }
}

void RunSummaryAccumulator::addFinalMeasurement(double t, const VecX& dy) {
  DS_REQUIRE(dy.size() == config_.h, "RunSummaryAccumulator::addFinalMeasurement",
             describe("dy must have h = ", config_.h, " entries, got ", dy.size()));
  observeError(t, dy);
}

void RunSummaryAccumulator::addFinalMeasurement(const ServoResult& result) {
  addFinalMeasurement(result.settle_time, result.final_error);
}

RunSummary RunSummaryAccumulator::summary(double wall_time_s) const {
  RunSummary r;
  r.experiment = config_.experiment;
  r.controller = config_.controller;
  r.estimator = config_.estimator;
  r.threshold = config_.threshold;
  r.dt = config_.dt;
  r.feature_names = config_.feature_names;
  r.feature_units = config_.feature_units;
  r.velocity_limits = config_.velocity_limits;
  r.converged = have_error_ && below_;
  if (r.converged) r.settle_time_s = below_since_;
  r.initial_error = initial_error_;
  r.final_error = final_error_;
  r.initial_error_norm = have_error_ ? initial_error_.norm() : std::nan("");
  r.final_error_norm = have_error_ ? final_error_.norm() : std::nan("");
  r.ticks = ticks_;
  r.init_ticks = init_ticks_;
  r.sim_time_s = static_cast<double>(ticks_ + init_ticks_) * config_.dt;
  r.wall_time_s = wall_time_s;
  r.max_ee_speed = max_speed_;
  if (flow_samples_ > 0) {
    const double n = static_cast<double>(flow_samples_);
    r.flow_rms = std::sqrt(flow_sq_.sum() / n);
    r.flow_rms_per_feature = (flow_sq_ / n).cwiseSqrt();
  } else {
    r.flow_rms_per_feature = VecX::Constant(config_.h, std::nan(""));
  }
  if (rough_samples_ > 0) {
    r.flow_roughness = std::sqrt(rough_sq_ / static_cast<double>(rough_samples_));
  }
  if (jac_samples_ > 0) r.jacobian_rel_error = jac_rel_sum_ / static_cast<double>(jac_samples_);
  r.oracle_samples = oracle_samples_;
  if (std::isfinite(oracle_condition_min_)) r.oracle_condition_min = oracle_condition_min_;
  r.rank_loss_samples = rank_loss_;
  r.rank_loss_plant_singular = rank_loss_singular_;
  r.deadline_misses = deadline_misses_;
  r.saturated_ticks = saturated_;
  r.rank_deficient_ticks = rank_deficient_;
  return r;
}

namespace {

/// JSON has no NaN or infinity: those are null, as an empty optional is.
nlohmann::ordered_json number(double v) {
  return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(nullptr);
}
nlohmann::ordered_json number(const std::optional<double>& v) {
  return v ? number(*v) : nlohmann::ordered_json(nullptr);
}
nlohmann::ordered_json numbers(const VecX& v) {
  nlohmann::ordered_json a = nlohmann::ordered_json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(number(v(i)));
  return a;
}

}  // namespace

void writeSummaryJson(const RunSummary& s, std::ostream& out) {
  nlohmann::ordered_json j;
  j["experiment"] = s.experiment;
  j["controller"] = s.controller;
  j["estimator"] = s.estimator;
  j["threshold"] = number(s.threshold);
  j["dt"] = number(s.dt);
  j["features"] = nlohmann::ordered_json::array();
  for (std::size_t i = 0; i < s.feature_names.size() && i < s.feature_units.size(); ++i) {
    j["features"].push_back({{"name", s.feature_names[i]}, {"unit", s.feature_units[i]}});
  }
  j["velocity_limits"] = numbers(s.velocity_limits);
  j["converged"] = s.converged;
  j["settle_time_s"] = number(s.settle_time_s);
  j["initial_error"] = numbers(s.initial_error);
  j["final_error"] = numbers(s.final_error);
  j["initial_error_norm"] = number(s.initial_error_norm);
  j["final_error_norm"] = number(s.final_error_norm);
  j["sim_time_s"] = number(s.sim_time_s);
  j["wall_time_s"] = number(s.wall_time_s);
  j["ticks"] = s.ticks;
  j["init_ticks"] = s.init_ticks;
  j["max_ee_speed"] = number(s.max_ee_speed);
  j["flow_rms"] = number(s.flow_rms);
  j["flow_rms_per_feature"] = numbers(s.flow_rms_per_feature);
  j["flow_roughness"] = number(s.flow_roughness);
  j["jacobian_rel_error"] = number(s.jacobian_rel_error);
  j["oracle_samples"] = s.oracle_samples;
  j["oracle_condition_min"] = number(s.oracle_condition_min);
  j["rank_loss_samples"] = s.rank_loss_samples;
  j["rank_loss_plant_singular"] = s.rank_loss_plant_singular;
  j["deadline_misses"] = s.deadline_misses;
  j["saturated_ticks"] = s.saturated_ticks;
  j["rank_deficient_ticks"] = s.rank_deficient_ticks;
  // Invalid UTF-8 in a name (from a file) is replaced, not thrown.
  out << j.dump(2, ' ', false, nlohmann::ordered_json::error_handler_t::replace) << '\n';
}

namespace {

std::ofstream openForWriting(const std::string& path) {
  std::ofstream f(path);
  if (!f) throw std::runtime_error(describe(path, ": cannot open for writing"));
  return f;
}

void closeChecked(std::ofstream& f, const std::string& path) {
  f.close();
  if (!f) throw std::runtime_error(describe(path, ": write failed"));
}

/// Cells of one table row; `full` selects CSV (full precision, empty for none).
std::vector<std::string> rowCells(const RunSummary& s, bool full) {
  const std::string none = full ? "" : "-";
  auto num = [&](double v) -> std::string {
    if (!std::isfinite(v)) return none;
    if (full) {  // the shortest text that reads back as v
      char buf[32];
      const auto r = std::to_chars(buf, buf + sizeof buf, v);
      return std::string(buf, r.ptr);
    }
    std::ostringstream os;
    os << std::setprecision(4) << v;
    return os.str();
  };
  auto opt = [&](const std::optional<double>& v) { return v ? num(*v) : none; };
  return {s.experiment,
          s.controller,
          s.estimator,
          s.converged ? "yes" : "no",
          opt(s.settle_time_s),
          num(s.initial_error_norm),
          num(s.final_error_norm),
          num(s.max_ee_speed),
          opt(s.flow_rms),
          opt(s.flow_roughness),
          opt(s.jacobian_rel_error),
          std::to_string(s.ticks),
          num(s.sim_time_s),
          num(s.wall_time_s),
          std::to_string(s.deadline_misses)};
}

std::string csvCell(const std::string& cell) {
  if (cell.find_first_of(",\"\n\r") == std::string::npos) return cell;
  std::string q = "\"";
  for (const char c : cell) {
    if (c == '"') q += '"';
    q += c;
  }
  return q + '"';
}

std::string markdownCell(const std::string& cell) {
  std::string q;
  for (const char c : cell) {
    if (c == '|') q += '\\';
    q += (c == '\n' || c == '\r') ? ' ' : c;
  }
  return q;
}

}  // namespace

const std::vector<std::string>& summaryTableColumns() {
  static const std::vector<std::string> columns{
      "experiment",    "controller",         "estimator",          "converged",
      "settle_time_s", "initial_error_norm", "final_error_norm",   "max_ee_speed",
      "flow_rms",      "flow_roughness",     "jacobian_rel_error", "ticks",
      "sim_time_s",    "wall_time_s",        "deadline_misses"};
  return columns;
}

void writeSummaryTableMarkdown(const std::vector<RunSummary>& summaries, std::ostream& out) {
  const auto& cols = summaryTableColumns();
  out << '|';
  for (const auto& c : cols) out << ' ' << c << " |";
  out << "\n|";
  for (std::size_t i = 0; i < cols.size(); ++i) out << (i < 4 ? " --- |" : " ---: |");
  out << '\n';
  for (const auto& s : summaries) {
    out << '|';
    for (const auto& cell : rowCells(s, false)) out << ' ' << markdownCell(cell) << " |";
    out << '\n';
  }
}

void writeSummaryTableCsv(const std::vector<RunSummary>& summaries, std::ostream& out) {
  const auto& cols = summaryTableColumns();
  for (std::size_t i = 0; i < cols.size(); ++i) out << (i ? "," : "") << cols[i];
  out << "\r\n";
  for (const auto& s : summaries) {
    const auto cells = rowCells(s, true);
    for (std::size_t i = 0; i < cells.size(); ++i) out << (i ? "," : "") << csvCell(cells[i]);
    out << "\r\n";
  }
}

void saveSummaryJson(const RunSummary& summary, const std::string& path) {
  auto f = openForWriting(path);
  writeSummaryJson(summary, f);
  closeChecked(f, path);
}

void saveTextFile(const std::string& path, const std::string& text) {
  auto f = openForWriting(path);
  f << text;
  closeChecked(f, path);
}

void saveSummaryTables(const std::vector<RunSummary>& summaries, const std::string& stem) {
  const std::string md = stem + ".md", csv = stem + ".csv";
  auto f = openForWriting(md);
  writeSummaryTableMarkdown(summaries, f);
  closeChecked(f, md);
  auto g = openForWriting(csv);
  writeSummaryTableCsv(summaries, g);
  closeChecked(g, csv);
}

}  // namespace deformservo
