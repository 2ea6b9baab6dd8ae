#pragma once
// The track process's run (deformservo-track, track_main.cpp): the bus wiring and the loop.

#include "command_line.hpp"

namespace deformservo::apps {

/// Runs the tracker until a stop signal; returns the exit code.
int runTrackProcess(const ProcessArgs& args);

}  // namespace deformservo::apps
