#include <cmath>
#include <fstream>
#include <iomanip>
#include <limits>
#include <ostream>
#include <sstream>
#include <stdexcept>

#include <deformservo/core/check.hpp>
#include <deformservo/experiment/json_writer.hpp>
#include <deformservo/experiment/run_summary.hpp>

namespace deformservo {

void RunSummaryConfig::validate() const {
  DS_REQUIRE(h > 0, "RunSummaryConfig.h", describe("must be positive, got ", h));
  DS_REQUIRE(dt > 0 && std::isfinite(dt), "RunSummaryConfig.dt",
             describe("must be positive and finite, got ", dt));
  DS_REQUIRE(threshold > 0 && std::isfinite(threshold), "RunSummaryConfig.threshold",
             describe("must be positive and finite, got ", threshold));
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
  if (extras.J_oracle != nullptr) {
    const DeformationJacobian& Jo = *extras.J_oracle;
    DS_REQUIRE(Jo.rows() == h && tick.J.rows() == h, "RunSummaryAccumulator::add",
               describe("J and J_oracle must be ", h, " x 3, got ", tick.J.rows(), " and ",
                        Jo.rows(), " rows"));
    const double ref = Jo.norm();
    const double rel = (tick.J - Jo).norm() / ref;
    if (ref > 0 && std::isfinite(rel)) {
      jac_rel_sum_ += rel;
      ++jac_samples_;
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
  r.deadline_misses = deadline_misses_;
  r.saturated_ticks = saturated_;
  r.rank_deficient_ticks = rank_deficient_;
  return r;
}

void writeSummaryJson(const RunSummary& s, std::ostream& out) {
  JsonWriter w(out);
  w.beginObject();
  w.member("experiment", s.experiment);
  w.member("controller", s.controller);
  w.member("estimator", s.estimator);
  w.member("threshold", s.threshold);
  w.member("dt", s.dt);
  w.member("converged", s.converged);
  w.member("settle_time_s", s.settle_time_s);
  w.member("initial_error", s.initial_error);
  w.member("final_error", s.final_error);
  w.member("initial_error_norm", s.initial_error_norm);
  w.member("final_error_norm", s.final_error_norm);
  w.member("sim_time_s", s.sim_time_s);
  w.member("wall_time_s", s.wall_time_s);
  w.member("ticks", s.ticks);
  w.member("init_ticks", s.init_ticks);
  w.member("max_ee_speed", s.max_ee_speed);
  w.member("flow_rms", s.flow_rms);
  w.member("flow_rms_per_feature", s.flow_rms_per_feature);
  w.member("flow_roughness", s.flow_roughness);
  w.member("jacobian_rel_error", s.jacobian_rel_error);
  w.member("deadline_misses", s.deadline_misses);
  w.member("saturated_ticks", s.saturated_ticks);
  w.member("rank_deficient_ticks", s.rank_deficient_ticks);
  w.endObject();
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
    if (full) return JsonWriter::number(v);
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
