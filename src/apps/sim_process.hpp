#pragma once
// The sim process's run (deformservo-sim, sim_main.cpp): the bus wiring, the wait for the
// peers and the tick loop.

#include <string>

#include "command_line.hpp"

namespace deformservo::apps {

/// deformservo-sim's own flags.
struct SimProcessOptions {
  bool wait_peers = true;  ///< --wait-peers: wait for the other three processes
  std::string record;      ///< --record: LCM log of every message this process receives
};

/// Runs the sim until its last tick (or a stop signal); returns the exit code.
int runSimProcess(const ProcessArgs& args, const SimProcessOptions& options);

}  // namespace deformservo::apps
