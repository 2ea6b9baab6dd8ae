// deformservo-command: the control law and the resolver (CommandLaw) on LCM.
//   deformservo-command [system flags] [--experiment FILE [--set KEY=VALUE]...]
// For each tick with ROBOT_STATE, FEATURE_POINTS and JACOBIAN it publishes COMMAND and
// DEFORMATION. Safety: when any one of the three inputs has not arrived for --stale-ticks
// periods of wall time it publishes zero velocity (status STALE_INPUT) once per period,
// answering the newest tick seen (lockstep: after --command-timeout-ms if that is longer).
// COMMAND and DEFORMATION go out with this process's id; the sim takes no other's.

#include "command_process.hpp"

int main(int argc, char** argv) {
  using namespace deformservo;
  apps::ProcessCommandLine cli("deformservo-command",
                               "The control law and the resolver on LCM: COMMAND and DEFORMATION "
                               "for each tick with ROBOT_STATE, FEATURE_POINTS and JACOBIAN.");
  return cli.run(argc, argv, apps::runCommandProcess);
}
