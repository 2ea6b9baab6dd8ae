#pragma once
// The command process's run (deformservo-command, command_main.cpp): the bus wiring, the law's
// steps and the stale-input watchdog.

#include "command_line.hpp"

namespace deformservo::apps {

/// Runs the command law until a stop signal; returns the exit code.
int runCommandProcess(const ProcessArgs& args);

}  // namespace deformservo::apps
