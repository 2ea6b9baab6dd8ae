// deformservo-sim: the arm, the deformable object and the camera (Sim) on LCM.
//   deformservo-sim [system flags] [--experiment FILE [--set KEY=VALUE]...] [--wait-peers 0|1]
//                   [--record PATH]
// Publishes CAMERA_IMAGE (when due), MARKERS_TRUTH, ORACLE (when due: the experiment's
// outputs.oracle_period), ROBOT_STATE and TICK for each tick, then
// applies the COMMAND of that tick. Lockstep: waits for it up to --command-timeout-ms;
// real-time: ticks on the wall clock every --period, a command arriving after its tick's
// deadline is a deadline miss (STATUS.deadline_misses). Commands missing for --hold-ticks
// ticks: the arm is held still. --record writes every message on the network, as this
// process receives it, to an LCM log: in lockstep nothing is produced while the sim is not
// reading, so that log is complete even when lcm-logger falls behind on a loaded machine.
// With an experiment the run ends, as the embedded runner's, at the tick whose DEFORMATION is
// FINAL (converged, Algorithm 1 step 10 / Algorithm 2 step 8, or the duration reached): that
// tick's command is not applied.

#include "sim_process.hpp"

int main(int argc, char** argv) {
  using namespace deformservo;
  apps::ProcessCommandLine cli("deformservo-sim",
                               "The arm, the deformable object and the camera on LCM.");
  apps::SimProcessOptions options;
  cli.app.add_option("--wait-peers", options.wait_peers, "0|1: wait for the other three processes");
  cli.app.add_option("--record", options.record, "LCM log of every message this process receives");
  return cli.run(argc, argv,
                 [&](const apps::ProcessArgs& args) { return apps::runSimProcess(args, options); });
}
