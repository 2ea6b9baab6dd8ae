#pragma once
// Child programs without a shell: argv-based posix_spawn, output redirection, waiting.
// Used for the plot tools, the four processes of a multi-process run and lcm-logger.

#include <functional>
#include <string>
#include <sys/types.h>
#include <vector>

namespace deformservo::runner {

struct SpawnOptions {
  /// The child's stdout and stderr both go to this file (created or truncated); empty: the
  /// parent's.
  std::string output_file;
};

/// Starts exe (a path, or a name looked up on PATH) with arguments args (argv[1..], passed as
/// they are: no shell, no quoting). Throws std::runtime_error naming exe if it cannot start.
pid_t spawnChild(const std::string& exe, const std::vector<std::string>& args,
                 const SpawnOptions& options = {});

/// Waits for pid to end and returns its wait status; poll (if any) is called about every
/// 100 ms meanwhile (it may block that long). Throws std::runtime_error naming what.
int waitChild(pid_t pid, const std::string& what, const std::function<void()>& poll = {});

/// spawnChild, then waitChild; true when the child exited with status 0.
bool runChild(const std::string& exe, const std::vector<std::string>& args,
              const SpawnOptions& options = {});

/// "exited with status N", "killed by signal NAME" or "stopped", for a wait status.
std::string describeExit(int status);

/// The directory of this process's executable ("." if /proc/self/exe cannot be read).
std::string executableDir();

}  // namespace deformservo::runner
