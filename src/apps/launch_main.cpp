// deformservo-launch: starts lcm-logger (with --log) and the four processes for one
// experiment, waits until each is alive (a STATUS heartbeat), and stops them all cleanly on
// Ctrl-C / SIGTERM, when the sim finishes, or when one dies (reporting which one).
//   deformservo-launch [system flags] [--experiment FILE [--set KEY=VALUE]...] [--bin-dir DIR]
//                      [--start-timeout-s S] [--sim-log PATH]
// --experiment and its --set flags are checked here and handed to every process.
// --log PATH: lcm-logger records the run; --sim-log PATH: the sim records it (deformservo-sim
// --record: complete in lockstep even when lcm-logger falls behind on a loaded machine).
// Exit status, as every program's: 0 when the sim finished its run converged (the command's
// last ||dy|| below small_val; a feed-forward run: finished), 1 when the run failed (it
// finished without converging, or a process failed: the messages say which), 2 on bad flags
// or a URL that joins no processes, 130 on Ctrl-C / SIGTERM.

#include <cerrno>
#include <climits>
#include <cmath>
#include <cstring>
#include <map>
#include <set>
#include <sys/wait.h>

#include <deformservo/runner/child_process.hpp>
#include <deformservo/system/components.hpp>

#include "process.hpp"

namespace {

using namespace deformservo;

/// No heartbeat for this long: the process is named as stalled.
constexpr std::chrono::milliseconds kStallAfter{1000};

struct Child {
  std::string name;
  pid_t pid = -1;
  bool exited = false;
  int status = 0;
};

/// SIGTERM (SIGINT for the logger, which flushes on it), then SIGKILL after 3 s.
void stopAll(std::vector<Child>& children) {
  for (auto it = children.rbegin(); it != children.rend(); ++it)
    if (!it->exited) kill(it->pid, it->name == "lcm-logger" ? SIGINT : SIGTERM);
  const auto give_up = apps::Clock::now() + std::chrono::seconds(3);
  for (Child& c : children) {
    while (!c.exited) {
      const pid_t r = waitpid(c.pid, &c.status, WNOHANG);
      if (r == c.pid || r < 0) {
        c.exited = true;
        break;
      }
      if (apps::Clock::now() > give_up) {
        std::fprintf(stderr, "deformservo-launch: %s did not stop, killing it\n", c.name.c_str());
        kill(c.pid, SIGKILL);
        waitpid(c.pid, &c.status, 0);
        c.exited = true;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  apps::ProcessCommandLine cli("deformservo-launch",
                               "Starts the four processes (and lcm-logger with --log) for one "
                               "run, and stops them all when it ends.");
  std::string bin = runner::executableDir();
  double start_timeout = 10.0;
  std::string sim_log;
  cli.app.add_option("--bin-dir", bin, "where the deformservo-* programs are");
  cli.app.add_option("--start-timeout-s", start_timeout, "s to wait for every heartbeat")
      ->check(CLI::PositiveNumber);
  cli.app.add_option("--sim-log", sim_log, "the sim records the run (deformservo-sim --record)");
  return cli.run(argc, argv, [&](const apps::ProcessArgs& args) {
    SystemConfig cfg = args.config;
    // A run of its own unless told: concurrent runs must not hear each other.
    std::optional<RunUrlLease> lease;
    cfg.lcm_url = cfg.lcm_url.empty() ? lease.emplace().url() : apps::processUrl(cfg.lcm_url);
    // The run's id in every header: the processes drop any other run's messages.
    if (cfg.run_id == 0) cfg.run_id = newRunId();
    const apps::StopSignals signals;
    LcmBus bus(cfg.lcm_url);
    bus.setIdentity({cfg.run_id, static_cast<std::int64_t>(::getpid())});
    // The run's outcome, as deformservo-embedded's: the command's last DEFORMATION against
    // small_val (a feed-forward run has none to judge).
    pid_t command_pid = -1;  // DEFORMATION from the command process this launcher started only
    Subscriber<DeformationState> deformations(bus, std::string(channels::kDeformation), {},
                                              [&](const DeformationState& d, std::string* why) {
                                                if (d.header.source == command_pid) return true;
                                                *why = describe(
                                                    "not from the command process (pid ",
                                                    command_pid, ") but from ", d.header.source);
                                                return false;
                                              });
    const bool judge = !args.experiment || args.experiment->controller.law != LawKind::kFeedForward;
    const double small_val =
        args.experiment ? args.experiment->small_val : flowConfigFor(cfg).small_val;
    std::map<std::string, ProcessStatus> seen;
    std::map<std::string, apps::Clock::time_point> heard;  // last heartbeat of each process
    std::set<std::string> stalled;
    // STATUS of the processes this launcher started only (their pids): what it reports about
    // them is theirs, not a forger's.
    std::map<std::int64_t, std::string> child_pids;
    Subscriber<ProcessStatus> status(
        bus, std::string(channels::kStatus),
        [&](const ProcessStatus& s) {
          seen[s.process] = s;
          heard[s.process] = apps::Clock::now();
          if (stalled.erase(s.process))
            std::fprintf(stderr, "deformservo-launch: %s is back (heartbeat again)\n",
                         s.process.c_str());
        },
        [&](const ProcessStatus& s, std::string* why) {
          const auto it = child_pids.find(s.header.source);
          if (it != child_pids.end() && it->second == s.process) return true;
          *why = describe("STATUS not from a process this launcher started (pid ", s.header.source,
                          ")");
          return false;
        },
        Subscriber<ProcessStatus>::Sources::kAny);

    std::vector<Child> children;
    if (!cfg.log_path.empty()) {
      children.push_back(
          {"lcm-logger", runner::spawnChild("/usr/bin/lcm-logger",
                                            {"--lcm-url=" + cfg.lcm_url, "-f", cfg.log_path})});
    }
    SystemConfig child_cfg = cfg;
    child_cfg.log_path.clear();
    std::vector<std::string> flags = toFlags(child_cfg);
    flags.insert(flags.end(), args.experiment_flags.begin(), args.experiment_flags.end());
    std::vector<std::string> sim_flags = flags;
    if (!sim_log.empty()) {
      sim_flags.push_back("--record");
      sim_flags.push_back(sim_log);
    }
    for (const char* name : {"track", "estimate", "command"})
      children.push_back({name, runner::spawnChild(bin + "/deformservo-" + name, flags)});
    command_pid = children.back().pid;
    children.push_back({"sim", runner::spawnChild(bin + "/deformservo-sim", sim_flags)});
    for (const Child& c : children) child_pids.emplace(c.pid, c.name);
    std::fprintf(stderr, "deformservo-launch: started");
    for (const Child& c : children) std::fprintf(stderr, " %s (%d)", c.name.c_str(), c.pid);
    std::fprintf(stderr, " on %s, run id %lld\n", cfg.lcm_url.c_str(),
                 static_cast<long long>(cfg.run_id));

    const auto start = apps::Clock::now();
    bool alive_reported = false;
    int code = 0;
    while (true) {
      bus.handle(std::chrono::milliseconds(50));
      if (apps::g_stop) {
        std::fprintf(stderr, "deformservo-launch: interrupted, stopping all\n");
        code = 130;
        break;
      }
      bool ended = false;
      for (Child& c : children) {
        if (c.exited || waitpid(c.pid, &c.status, WNOHANG) != c.pid) continue;
        c.exited = true;
        if (c.name == "sim" && WIFEXITED(c.status) && WEXITSTATUS(c.status) == 0) {
          // The command's answer to the last tick may still be on its way.
          for (int i = 0; i < 10; ++i) bus.handle(std::chrono::milliseconds(10));
          const DeformationState* d = deformations.latest();
          const double err = d ? d->dy.norm() : std::nan("");
          const bool converged = !judge || (d != nullptr && err < small_val);
          std::fprintf(stderr, "deformservo-launch: the run finished (%s): %s |dy| = %.4g%s\n",
                       seen.count("sim") ? seen["sim"].detail.c_str() : "",
                       !judge ? "feed-forward," : (converged ? "converged," : "NOT converged,"),
                       err, judge ? describe(" (small_val ", small_val, ")").c_str() : "");
          if (!converged) code = apps::kExitFailed;  // a failed run, as in every program
        } else {
          std::fprintf(stderr, "deformservo-launch: FAILED: %s %s\n", c.name.c_str(),
                       runner::describeExit(c.status).c_str());
          code = 1;
        }
        ended = true;
      }
      if (ended) break;
      // A process that stops beating (SIGSTOP, a hang) is named; it beats at 2-10 Hz.
      for (const auto& [name, at] : heard) {
        if (apps::Clock::now() - at > kStallAfter && stalled.insert(name).second)
          std::fprintf(stderr, "deformservo-launch: %s has sent no heartbeat for %.1f s\n",
                       name.c_str(),
                       std::chrono::duration<double>(apps::Clock::now() - at).count());
      }
      if (!alive_reported) {
        std::vector<std::string> missing;
        for (const char* n : {"sim", "track", "estimate", "command"})
          if (!seen.count(n)) missing.push_back(n);
        if (missing.empty()) {
          std::fprintf(stderr, "deformservo-launch: all four processes alive\n");
          alive_reported = true;
        } else if (apps::Clock::now() - start > std::chrono::duration<double>(start_timeout)) {
          std::string m;
          for (const std::string& n : missing) m += " " + n;
          std::fprintf(stderr, "deformservo-launch: FAILED: no heartbeat within %.1f s from:%s\n",
                       start_timeout, m.c_str());
          code = 1;
          break;
        }
      }
    }
    stopAll(children);
    for (const auto& [name, st] : seen) {
      if (st.messages_dropped > 0)
        std::fprintf(stderr, "deformservo-launch: %s dropped %lld messages (its stderr says why)\n",
                     name.c_str(), static_cast<long long>(st.messages_dropped));
    }
    if (bus.droppedCount() > 0)
      std::fprintf(stderr, "deformservo-launch: dropped: %s\n", bus.dropSummary().c_str());
    return code;
  });
}
