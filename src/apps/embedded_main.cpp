// deformservo-embedded: the four components in one process, lockstep, deterministic.
//   deformservo-embedded [system flags]     (--log PATH records every channel)
// Prints the outcome; exit status 0 when ||dy|| < small_val was reached, 1 otherwise.

#include <cstdio>

#include <deformservo/system/embedded.hpp>

#include "command_line.hpp"

int main(int argc, char** argv) {
  using namespace deformservo;
  apps::ProcessCommandLine cli("deformservo-embedded",
                               "The four components in one process, lockstep, deterministic. "
                               "Exit status 0 when ||dy|| < small_val was reached, 1 otherwise.",
                               false);
  return cli.run(argc, argv, [&](const apps::ProcessArgs& args) {
    const SystemConfig& cfg = args.config;
    const EmbeddedResult r = runEmbedded(cfg);
    std::printf(
        "deformservo-embedded: %s scene, %s arm, %s tracker: converged %d after %ld "
        "exploration + %ld servo ticks, |dy| = %.6g, x = (%.6f, %.6f, %.6f) m",
        cfg.scene.c_str(), toString(cfg.arm), cfg.tracker.c_str(), r.converged, r.init_ticks,
        r.servo_ticks, r.final_error_norm, r.final_x(0), r.final_x(1), r.final_x(2));
    if (!cfg.log_path.empty()) {
      std::printf(", %lld events in %s", static_cast<long long>(r.log_events),
                  cfg.log_path.c_str());
    }
    std::printf("\n");
    return r.converged ? 0 : apps::kExitFailed;
  });
}
