#pragma once
// The estimate process's run (deformservo-estimate, estimate_main.cpp): the bus wiring and the
// loop.

#include "command_line.hpp"

namespace deformservo::apps {

/// Runs the estimator until a stop signal; returns the exit code.
int runEstimateProcess(const ProcessArgs& args);

}  // namespace deformservo::apps
