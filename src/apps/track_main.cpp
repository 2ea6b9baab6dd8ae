// deformservo-track: the marker tracker (Track) on LCM.
//   deformservo-track [system flags] [--experiment FILE [--set KEY=VALUE]...]
// On each ROBOT_STATE (the sim publishes it after the tick's image and truth) it tracks the
// tick's CAMERA_IMAGE (klt) or MARKERS_TRUTH (ideal) and publishes FEATURE_POINTS.

#include "track_process.hpp"

int main(int argc, char** argv) {
  using namespace deformservo;
  apps::ProcessCommandLine cli("deformservo-track",
                               "The marker tracker on LCM: FEATURE_POINTS from each tick's "
                               "CAMERA_IMAGE (klt) or MARKERS_TRUTH (ideal).");
  return cli.run(argc, argv, apps::runTrackProcess);
}
