// deformservo-estimate: filtered flows and the Jacobian estimator (Estimate) on LCM.
//   deformservo-estimate [system flags] [--experiment FILE [--set KEY=VALUE]...]
// For each tick with both FEATURE_POINTS and ROBOT_STATE it updates the estimator once and
// publishes JACOBIAN.

#include "estimate_process.hpp"

int main(int argc, char** argv) {
  using namespace deformservo;
  apps::ProcessCommandLine cli("deformservo-estimate",
                               "Filtered flows and the Jacobian estimator on LCM: JACOBIAN for "
                               "each tick with FEATURE_POINTS and ROBOT_STATE.");
  return cli.run(argc, argv, apps::runEstimateProcess);
}
