#include "multiprocess.hpp"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>
#include <optional>
#include <stdexcept>
#include <sys/wait.h>
#include <unistd.h>
#include <utility>
#include <vector>

#include <deformservo/core/check.hpp>
#include <deformservo/runner/child_process.hpp>
#include <deformservo/system/experiment.hpp>
#include <deformservo/transport/bus.hpp>
#include <deformservo/transport/channels.hpp>

namespace deformservo::runner {

namespace fs = std::filesystem;

namespace {}  // namespace

namespace {

/// s of Algorithm 1 step 1 (ExplorationMotion: 3 x period).
double explorationTime(const ExperimentSpec& spec) {
  // The adaptive law's sampling phase has no fixed length: known only once it has run.
  if (spec.controller.law == LawKind::kAdaptive) return 0.0;
  return static_cast<double>(ExplorationMotion(spec.controller.exploration_speed,
                                               spec.controller.exploration_period, spec.period)
                                 .ticks()) *
         spec.period;
}
}  // namespace

RunOutcome runMultiprocess(const ExperimentSpec& spec, const RunOptions& o,
                           const std::string& bin_dir) {
  DS_REQUIRE(!spec.isComparison(), spec.file,
             "--multiprocess runs one experiment, not a comparison (run it embedded)");
  requireComponentLaw(spec);
  DS_REQUIRE(!o.out_dir.empty(), "runMultiprocess", "needs an output directory");
  const auto wall0 = std::chrono::steady_clock::now();
  fs::create_directories(o.out_dir);
  const std::string log = o.out_dir + "/run.lcmlog";
  fs::remove(log);
  // The servo phase starts after the exploration (the adaptive law's: once its samples are in).
  const bool adaptive = spec.controller.law == LawKind::kAdaptive;
  double servo_start = adaptive ? std::numeric_limits<double>::quiet_NaN() : explorationTime(spec);
  if (o.progress) {
    o.progress({spec.name, "init", 0.0, spec.duration + explorationTime(spec),
                std::numeric_limits<double>::quiet_NaN(), 0.0, spec.small_val, servo_start});
  }

  // Lockstep: every tick waits for its command, so the run is the embedded one, whatever the
  // load of the machine; the sim records the log (complete in lockstep; in real time a tick
  // may lack a message, which the outputs count).
  // A URL of the run's own unless one is given: concurrent runs must not hear each other.
  std::optional<RunUrlLease> lease;
  const std::string url = o.lcm_url.empty() ? lease.emplace().url() : o.lcm_url;
  const std::int64_t run_id = newRunId();
  // Lockstep: a 10 s command timeout, so that a tick slowed by a loaded machine does not meet
  // the stale-input watchdog (lockstep runs are the embedded one whatever the load). Real time
  // does not wait for commands: a late one is what it measures.
  std::vector<std::string> args = {"--command-timeout-ms",
                                   "10000",
                                   "--mode",
                                   o.realtime ? "realtime" : "lockstep",
                                   "--lcm-url",
                                   url,
                                   "--run-id",
                                   std::to_string(run_id),
                                   "--sim-log",
                                   log,
                                   "--bin-dir",
                                   bin_dir,
                                   "--start-timeout-s",
                                   "60",
                                   "--experiment",
                                   fs::absolute(spec.file).string()};
  for (const std::string& s : spec.overrides) {
    args.push_back("--set");
    args.push_back(s);
  }
  // Progress from the command's DEFORMATION messages, listened to on the run's own bus (the
  // lockstep sim waits for COMMAND only, so a listener does not change the run).
  std::optional<LcmBus> listen;
  std::optional<Subscriber<DeformationState>> deformation;
  // --view: the markers and frames of the run as the processes send them.
  std::optional<Subscriber<FeaturePoints>> points;
  std::optional<Subscriber<CameraImage>> image;
  VecX target_pixels;
  CameraIntrinsics camera;
  if (o.live) {
    computeTarget(spec, &target_pixels);
    camera = makeRig(spec).pinhole.intrinsics();
  }
  if (o.progress || o.live) {
    listen.emplace(url);
    listen->setIdentity({run_id, static_cast<std::int64_t>(::getpid())});
    deformation.emplace(*listen, std::string(channels::kDeformation));
  }
  if (o.live) {
    points.emplace(*listen, std::string(channels::kFeaturePoints));
    image.emplace(*listen, std::string(channels::kCameraImage));
  }
  cv::Mat frame;
  std::int64_t shown_image = -1;
  const long init_ticks = std::lround(explorationTime(spec) / spec.period);
  std::int64_t reported = -1;
  std::pair<double, std::int64_t> rate_from{0.0, 0};  // wall s and tick of the last report
  const double total = spec.duration + explorationTime(spec);
  // Ctrl-C or SIGTERM (deformservo run's StopSignals): the launcher is told to stop (it stops
  // the four processes, the sim first, and closes the log), and the run ends once it has.
  const auto stopped = [&o]() -> int { return o.stop != nullptr ? o.stop->load() : 0; };
  pid_t launcher_pid = -1;
  bool forwarded = false;
  auto poll = [&] {
    if (stopped() != 0 && !forwarded && launcher_pid > 0) {
      kill(launcher_pid, SIGTERM);
      forwarded = true;
    }
    if (!listen) {
      usleep(100000);
      return;
    }
    listen->handle(std::chrono::milliseconds(o.live ? 20 : 100));
    const DeformationState* d = deformation->latest();
    if (o.live && d != nullptr && points->latest() != nullptr) {
      const CameraImage* im = image->latest();
      if (im != nullptr && im->tick != shown_image && im->encoding == ImageEncoding::kGray8 &&
          static_cast<std::size_t>(im->width) * static_cast<std::size_t>(im->height) ==
              im->data.size()) {
        cv::Mat(im->height, im->width, CV_8UC1, const_cast<std::uint8_t*>(im->data.data()))
            .copyTo(frame);
        shown_image = im->tick;
      }
      const bool servo = d->phase != RunPhase::kInit;
      o.live({static_cast<double>(d->tick - init_ticks) * spec.period, servo,
              servo ? d->dy.norm() : std::numeric_limits<double>::quiet_NaN(), &points->latest()->s,
              &target_pixels, frame.empty() ? nullptr : &frame, camera.width, camera.height});
    }
    if (!o.progress || d == nullptr || d->tick - reported < std::lround(0.25 / spec.period)) return;
    reported = d->tick;
    const double t = static_cast<double>(d->tick) * spec.period;
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    const bool init = d->phase == RunPhase::kInit;
    if (!init && !std::isfinite(servo_start)) servo_start = t;  // the adaptive law's: now known
    // ticks/s since the last report (>= 0.25 s of run apart), not since the start: the
    // processes' start-up would weigh on it for the whole run.
    const double rate = wall > rate_from.first ? static_cast<double>(d->tick - rate_from.second) /
                                                     (wall - rate_from.first)
                                               : 0.0;
    rate_from = {wall, d->tick};
    o.progress({spec.name, init ? "init" : "servo", t,
                std::isfinite(servo_start) ? servo_start + spec.duration : std::max(total, t),
                init ? std::numeric_limits<double>::quiet_NaN() : d->dy.norm(), rate,
                spec.small_val, servo_start});
  };
  const std::string launcher = bin_dir + "/deformservo-launch";
  launcher_pid = spawnChild(launcher, args);
  int status = 0;
  try {
    status = waitChild(launcher_pid, launcher, poll);
  } catch (...) {  // the view or the progress failed: the processes must not run on
    kill(launcher_pid, SIGTERM);
    waitChild(launcher_pid, launcher, [] { usleep(100000); });
    throw;
  }
  if (stopped() != 0) {
    throw Interrupted(describe("stopped by ", strsignal(stopped()), ": ", launcher, " ",
                               describeExit(status), " after stopping the processes"));
  }
  // 1 is a failed run: it ended without converging (the outputs say so) or a process failed
  // (then the log is cut short, and the launcher's messages above say which).
  const auto failed = [&](const std::string& why) {
    return std::runtime_error(WIFEXITED(status)
                                  ? describe(launcher, " exited with status ", WEXITSTATUS(status),
                                             " (its messages above say which process failed)", why)
                                  : describe(launcher, " was killed by signal ", WTERMSIG(status)));
  };
  if (!WIFEXITED(status) || (WEXITSTATUS(status) != 0 && WEXITSTATUS(status) != 1)) {
    throw failed("");
  }
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  RunOutcome out;
  const RunChannels channels = readRunChannels(log);
  // A run that ended did so at the command's FINAL: without one (a real-time log is read
  // with its gaps) a process failed, whatever the log still gives.
  const bool ended = std::any_of(channels.ticks.begin(), channels.ticks.end(), [](const auto& t) {
    return t.have_deformation && t.deformation.phase == RunPhase::kFinal;
  });
  if (WEXITSTATUS(status) != 0 && !ended)
    throw failed("; the log has no FINAL: the run did not end");
  try {
    out = outputsFromChannels(spec, channels, o, wall,
                              o.realtime ? LogCompleteness::kGaps : LogCompleteness::kEveryTick);
  } catch (const std::runtime_error& e) {
    if (WEXITSTATUS(status) == 0) throw;
    throw failed(describe("; ", e.what()));
  }
  if (spec.outputs.log) {
    out.files.push_back("run.lcmlog");
  } else {
    fs::remove(log);
  }
  if (o.progress) {
    o.progress(
        {spec.name, "done", out.summary.sim_time_s,
         std::max(out.summary.sim_time_s, spec.duration + explorationTime(spec)),
         out.summary.final_error_norm,
         wall > 0 ? static_cast<double>(out.summary.ticks + out.summary.init_ticks) / wall : 0.0,
         spec.small_val, servo_start});
  }
  return out;
}

RunOutcome runMemberMultiprocess(const ExperimentSpec& member, const RunOptions& o,
                                 const std::string& bin_dir) {
  std::string plain = member.name;
  std::replace(plain.begin(), plain.end(), '/', '.');
  fs::create_directories(o.out_dir);
  const std::string path = o.out_dir + "/experiment.yaml";
  writeExperimentFile(member.file, member.overrides, plain, path);
  ExperimentSpec spec = loadExperiment(path);
  spec.name = member.name;  // the summary names the comparison and the member
  RunOutcome out = runMultiprocess(spec, o, bin_dir);
  out.files.push_back("experiment.yaml");
  return out;
}

}  // namespace deformservo::runner
