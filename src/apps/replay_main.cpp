// deformservo-replay: estimators run offline over a recorded log.
//   deformservo-replay --in RUN.lcmlog [--out JACOBIAN.lcmlog] [system flags]
//   deformservo-replay --in RUN.lcmlog --experiment FILE [--set KEY=VALUE]...
//                      [--estimators perspective,broyden,affine] [--json FILE] [--out ...]
// Reads FEATURE_POINTS and ROBOT_STATE and writes the estimates on JACOBIAN to --out. With an
// experiment, each of --estimators (default: the experiment's) runs with its features and
// filters, and a table gives each one's J-hat error against ORACLE and flow RMS side by side,
// with a warning when the run's own estimator does not give the logged J-hat.

#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include <deformservo/core/check.hpp>
#include <deformservo/system/experiment.hpp>
#include <deformservo/system/replay.hpp>
#include <deformservo/transport/bus.hpp>
#include <deformservo/transport/channels.hpp>

#include "command_line.hpp"

namespace {

using namespace deformservo;

/// The estimates, written to an LCM log stamped with their own time.
class JacobianLog {
 public:
  explicit JacobianLog(const std::string& path)
      : log_(path),
        memq_("memq://"),
        rec_(memq_, log_, [this] { return utime_; }),
        pub_(rec_, std::string(channels::kJacobian)) {}
  void add(const JacobianEstimate& J) {
    utime_ = J.header.utime;
    pub_.publish(J);
  }

 private:
  std::int64_t utime_ = 0;
  LogWriter log_;
  LcmBus memq_;
  RecordingBus rec_;
  Publisher<JacobianEstimate> pub_;
};

std::string cell(const std::optional<double>& v) {
  if (!v || !std::isfinite(*v)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.4g", *v);
  return b;
}

nlohmann::ordered_json value(const std::optional<double>& v) {
  return v && std::isfinite(*v) ? nlohmann::ordered_json(*v) : nlohmann::ordered_json(nullptr);
}

int replayWithExperiment(const runner::ExperimentSpec& spec, const std::string& in,
                         std::vector<std::string> estimators, const std::string& out_path,
                         const std::string& json_path) {
  if (estimators.empty()) estimators.push_back(spec.estimator.type);
  if (!out_path.empty() && estimators.size() > 1) {  // one log, one estimator's time line
    throw std::invalid_argument(describe("--out takes the estimates of one estimator, got ",
                                         estimators.size(), ": replay each into its own log"));
  }
  const RunChannels channels = readRunChannels(in);
  std::unique_ptr<JacobianLog> log;
  if (!out_path.empty()) log = std::make_unique<JacobianLog>(out_path);
  const std::vector<EstimatorReplay> results =
      replayExperiment(channels, spec, estimators, [&](const JacobianEstimate& J) {
        if (log) log->add(J);
      });
  std::printf("deformservo-replay: %s over %s\n%-12s %8s %12s %10s %12s %14s\n", spec.name.c_str(),
              in.c_str(), "estimator", "updates", "J rel error", "flow rms", "flow rough",
              "vs online max");
  nlohmann::ordered_json j = nlohmann::ordered_json::array();
  for (const EstimatorReplay& r : results) {
    std::printf("%-12s %8ld %12s %10s %12s %14s\n", r.estimator.c_str(), r.updates,
                cell(r.jacobian_rel_error).c_str(), cell(r.flow_rms).c_str(),
                cell(r.flow_roughness).c_str(), cell(r.online_max_difference).c_str());
    j.push_back({{"estimator", r.estimator},
                 {"updates", r.updates},
                 {"jacobian_rel_error", value(r.jacobian_rel_error)},
                 {"flow_rms", value(r.flow_rms)},
                 {"flow_roughness", value(r.flow_roughness)},
                 {"online_max_difference", value(r.online_max_difference)},
                 {"online_mean_difference", value(r.online_mean_difference)}});
    // The run's own estimator on its own data gives its J-hat, to rounding: anything more
    // means the log is not of this experiment, or the run estimated from other inputs.
    if (r.online_max_difference && *r.online_max_difference > 1e-6) {
      std::fprintf(stderr,
                   "deformservo-replay: warning: %s replayed differs from the log's J-hat by up "
                   "to %.3g %% (mean %.3g %%): the log is not of this experiment as given, or "
                   "the run estimated with other inputs (the embedded runner takes x-dot from "
                   "the previous command, the processes from ROBOT_STATE)\n",
                   r.estimator.c_str(), 100 * *r.online_max_difference,
                   100 * *r.online_mean_difference);
    }
  }
  if (!json_path.empty()) {
    std::ofstream f(json_path);
    f << j.dump(2) << '\n';
    if (!f) throw std::runtime_error(json_path + ": cannot be written");
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  apps::ProcessCommandLine cli("deformservo-replay",
                               "Estimators run offline over a recorded log: JACOBIAN from its "
                               "FEATURE_POINTS and ROBOT_STATE; with --experiment, each one's "
                               "J-hat error and flow RMS side by side.");
  std::string in, out_path, json_path;
  std::vector<std::string> estimators;
  cli.app.add_option("--in", in, "the run's LCM log")->required()->check(CLI::ExistingFile);
  cli.app.add_option("--out", out_path, "LCM log of the estimates (JACOBIAN)");
  cli.app
      .add_option("--estimators", estimators,
                  "with --experiment: the estimators to replay (default: the experiment's)")
      ->delimiter(',')
      ->needs("--experiment");
  cli.app.add_option("--json", json_path, "with --experiment: the table as JSON to FILE")
      ->needs("--experiment");
  return cli.run(argc, argv, [&](const apps::ProcessArgs& args) {
    if (args.experiment) {
      return replayWithExperiment(*args.experiment, in, estimators, out_path, json_path);
    }
    const SystemConfig& cfg = args.config;
    std::unique_ptr<JacobianLog> log;
    if (!out_path.empty()) log = std::make_unique<JacobianLog>(out_path);
    double last_norm = 0.0;
    const ReplayResult r = replayEstimates(in, cfg, [&](const JacobianEstimate& J) {
      last_norm = J.point.norm();
      if (log) log->add(J);
    });
    std::printf(
        "deformservo-replay: %s over %s: %lld updates, %lld unpaired, %lld undecodable; "
        "last ||J_s|| = %.6g px/m\n",
        cfg.estimator.c_str(), in.c_str(), static_cast<long long>(r.updates),
        static_cast<long long>(r.unpaired), static_cast<long long>(r.dropped), last_norm);
    return 0;
  });
}
