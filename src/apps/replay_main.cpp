// deformservo-replay: an estimator run offline over a recorded log.
//   deformservo-replay --in RUN.lcmlog [--out JACOBIAN.lcmlog] [system flags]
// Reads FEATURE_POINTS and ROBOT_STATE, runs --estimator (with the scene's features and
// --period), writes the estimates on JACOBIAN to --out, and prints a summary.

#include <cstdio>

#include <deformservo/system/replay.hpp>

#include "process_common.hpp"

int main(int argc, char** argv) {
  using namespace deformservo;
  return apps::guarded("deformservo-replay", [&]() {
    SystemConfig cfg;
    std::vector<std::string> rest;
    parseSystemFlags(apps::arguments(argc, argv), &cfg, &rest, {"--in", "--out"});
    std::string in, out_path;
    for (std::size_t i = 0; i + 1 < rest.size(); i += 2) {
      if (rest[i] == "--in") in = rest[i + 1];
      if (rest[i] == "--out") out_path = rest[i + 1];
    }
    if (in.empty()) throw std::invalid_argument("--in: the log to replay is required");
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
