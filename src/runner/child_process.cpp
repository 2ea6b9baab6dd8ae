#include <cerrno>
#include <climits>
#include <cstring>
#include <fcntl.h>
#include <spawn.h>
#include <stdexcept>
#include <sys/wait.h>
#include <unistd.h>

#include <deformservo/runner/child_process.hpp>

extern char** environ;

namespace deformservo::runner {

namespace {

/// posix_spawn_file_actions_t, destroyed on every path.
class FileActions {
 public:
  FileActions() { posix_spawn_file_actions_init(&fa_); }
  ~FileActions() { posix_spawn_file_actions_destroy(&fa_); }
  FileActions(const FileActions&) = delete;
  FileActions& operator=(const FileActions&) = delete;
  posix_spawn_file_actions_t* get() { return &fa_; }

 private:
  posix_spawn_file_actions_t fa_;
};

}  // namespace

pid_t spawnChild(const std::string& exe, const std::vector<std::string>& args,
                 const SpawnOptions& options) {
  std::vector<char*> argv;
  argv.push_back(const_cast<char*>(exe.c_str()));
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  FileActions fa;
  if (!options.output_file.empty()) {
    int rc = posix_spawn_file_actions_addopen(fa.get(), STDOUT_FILENO, options.output_file.c_str(),
                                              O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (rc == 0) rc = posix_spawn_file_actions_adddup2(fa.get(), STDOUT_FILENO, STDERR_FILENO);
    if (rc != 0) {
      throw std::runtime_error("cannot start " + exe + ": " + std::strerror(rc));
    }
  }
  pid_t pid = -1;
  const int rc = posix_spawnp(&pid, exe.c_str(), fa.get(), nullptr, argv.data(), environ);
  if (rc != 0) throw std::runtime_error("cannot start " + exe + ": " + std::strerror(rc));
  return pid;
}

int waitChild(pid_t pid, const std::string& what, const std::function<void()>& poll) {
  int status = 0;
  for (;;) {
    const pid_t r = waitpid(pid, &status, poll ? WNOHANG : 0);
    if (r == pid) return status;
    if (r < 0 && errno != EINTR) {
      throw std::runtime_error("waiting for " + what + ": " + std::strerror(errno));
    }
    if (r == 0) poll();
  }
}

bool runChild(const std::string& exe, const std::vector<std::string>& args,
              const SpawnOptions& options) {
  const int status = waitChild(spawnChild(exe, args, options), exe);
  return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

std::string describeExit(int status) {
  if (WIFEXITED(status)) return "exited with status " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return std::string("killed by signal ") + strsignal(WTERMSIG(status));
  return "stopped";
}

std::string executableDir() {
  char buf[PATH_MAX];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n <= 0) return ".";
  const std::string p(buf, static_cast<std::size_t>(n));
  return p.substr(0, p.find_last_of('/'));
}

}  // namespace deformservo::runner
