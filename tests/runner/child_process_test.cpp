// Child programs: arguments reach the child verbatim (no shell), output goes to the file,
// exit statuses and start failures are reported.

#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <deformservo/runner/child_process.hpp>

namespace deformservo::runner {
namespace {

std::string readFile(const std::string& path) {
  std::ifstream f(path);
  std::ostringstream os;
  os << f.rdbuf();
  return os.str();
}

TEST(ChildProcess, PassesArgumentsVerbatimAndRedirectsBothStreams) {
  const std::string out = ::testing::TempDir() + "child_process_out.txt";
  {
    std::ofstream stale(out);
    stale << "an earlier run's text, longer than what the child writes\n";
  }
  // A shell would split, expand or unquote each of these.
  const std::vector<std::string> args = {
      "-c",      R"(printf '%s|' "$@"; echo err >&2)", "sh", "a b", "it's", "$HOME", "*", "\"q\"",
      "; exit 3"};
  EXPECT_TRUE(runChild("/bin/sh", args, {out}));
  EXPECT_EQ(readFile(out), "a b|it's|$HOME|*|\"q\"|; exit 3|err\n");
}

TEST(ChildProcess, ReportsExitStatusSignalsAndStartFailures) {
  EXPECT_FALSE(runChild("/bin/sh", {"-c", "exit 3"}));
  const int status = waitChild(spawnChild("/bin/sh", {"-c", "exit 3"}), "sh");
  EXPECT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 3);
  EXPECT_EQ(describeExit(status), "exited with status 3");
  const int killed = waitChild(spawnChild("/bin/sh", {"-c", "kill -9 $$"}), "sh");
  EXPECT_EQ(describeExit(killed).rfind("killed by signal", 0), 0u) << describeExit(killed);
  // A name without a slash is looked up on PATH.
  EXPECT_TRUE(runChild("true", {}));
  try {
    spawnChild("/nonexistent/program", {});
    FAIL() << "a missing program must throw";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/program"), std::string::npos) << e.what();
  }
  EXPECT_THROW(runChild("/bin/true", {}, {"/nonexistent/dir/out.txt"}), std::runtime_error);
}

TEST(ChildProcess, PollRunsWhileTheChildRuns) {
  int polls = 0;
  const int status = waitChild(spawnChild("/bin/sh", {"-c", "sleep 0.3"}), "sh", [&]() {
    ++polls;
    usleep(20000);
  });
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  EXPECT_GE(polls, 5);
}

TEST(ChildProcess, ExecutableDirIsThisTestsDirectory) {
  const std::string dir = executableDir();
  ASSERT_FALSE(dir.empty());
  EXPECT_EQ(dir.front(), '/');
  std::ifstream self(dir + "/test_runner");
  EXPECT_TRUE(self.good()) << dir;
}

}  // namespace
}  // namespace deformservo::runner
