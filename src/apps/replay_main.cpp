// deformservo-replay: an estimator run offline over a recorded log.
//   deformservo-replay --in RUN.lcmlog [--out JACOBIAN.lcmlog] [system flags]
// Reads FEATURE_POINTS and ROBOT_STATE, runs --estimator (with the scene's features and
// --period), writes the estimates on JACOBIAN to --out, and prints a summary.

#include <cstdio>

#include <deformservo/system/replay.hpp>
#include <deformservo/transport/bus.hpp>
#include <deformservo/transport/channels.hpp>

#include "command_line.hpp"

int main(int argc, char** argv) {
  using namespace deformservo;
  apps::ProcessCommandLine cli("deformservo-replay",
                               "An estimator run offline over a recorded log: JACOBIAN from its "
                               "FEATURE_POINTS and ROBOT_STATE.",
                               false);
  std::string in, out_path;
  cli.app.add_option("--in", in, "the run's LCM log")->required();
  cli.app.add_option("--out", out_path, "LCM log of the estimates (JACOBIAN)");
  return cli.run(argc, argv, [&](const apps::ProcessArgs& args) {
    const SystemConfig& cfg = args.config;
    std::unique_ptr<LogWriter> log;
    std::unique_ptr<LcmBus> memq;
    std::unique_ptr<RecordingBus> rec;
    std::unique_ptr<Publisher<JacobianEstimate>> pub;
    std::int64_t utime = 0;
    if (!out_path.empty()) {
      log = std::make_unique<LogWriter>(out_path);
      memq = std::make_unique<LcmBus>("memq://");
      rec = std::make_unique<RecordingBus>(*memq, *log, [&utime]() { return utime; });
      pub = std::make_unique<Publisher<JacobianEstimate>>(*rec, std::string(channels::kJacobian));
    }
    double last_norm = 0.0;
    const ReplayResult r = replayEstimates(in, cfg, [&](const JacobianEstimate& J) {
      last_norm = J.point.norm();
      utime = J.header.utime;
      if (pub) pub->publish(J);
    });
    std::printf(
        "deformservo-replay: %s over %s: %lld updates, %lld unpaired, %lld undecodable; "
        "last ||J_s|| = %.6g px/m\n",
        cfg.estimator.c_str(), in.c_str(), static_cast<long long>(r.updates),
        static_cast<long long>(r.unpaired), static_cast<long long>(r.dropped), last_norm);
    return 0;
  });
}
