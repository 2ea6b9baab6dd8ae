#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <optional>

#include <opencv2/core/mat.hpp>

#include <deformservo/core/check.hpp>
#include <deformservo/system/experiment.hpp>
#include <deformservo/system/recorder.hpp>
#include <deformservo/system/run.hpp>

namespace deformservo {

namespace fs = std::filesystem;
using runner::ExperimentSpec;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// `spec` without the outputs made during the run (the video) or after it (the plots).
ExperimentSpec summaryAndTraceOnly(ExperimentSpec spec) {
  spec.outputs.video = false;
  spec.outputs.plots = false;
  return spec;
}

}  // namespace

runner::RunOutcome runExperiment(const ExperimentSpec& e, const runner::RunOptions& o) {
  DS_REQUIRE(!e.isComparison(), "runExperiment", "a comparison runs with runComparison");
  DS_REQUIRE(!o.out_dir.empty(), "runExperiment", "needs an output directory");
  const auto wall0 = std::chrono::steady_clock::now();
  auto wallSeconds = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  };
  fs::create_directories(o.out_dir);
  const bool adaptive = e.controller.law == LawKind::kAdaptive;
  const double dt = e.period;
  // Algorithm 2's sampling has no fixed length: its servo start is known when it ends.
  const double init_time = adaptive ? 0.0 : static_cast<double>(runner::explorationTicks(e)) * dt;
  runner::ProgressMeter meter(o.progress, e.name, e.duration, e.small_val,
                              adaptive ? kNaN : init_time);
  meter.report("target", 0.0, kNaN, 0);

  VecX target_pixels;
  const VecX y_star = runner::computeTarget(e, &target_pixels);
  // Braced initialisation: built in this order.
  ComponentLoop loop{makeSim(e), makeTrack(e), makeEstimate(e), makeCommandLaw(e, {}, &y_star)};
  const Sim& sim = *loop.sim;
  const CommandLaw& law = *loop.law;
  const long max_ticks = runTicks(e);

  RunChannels channels;
  channels.ticks.reserve(static_cast<std::size_t>(max_ticks));
  std::optional<Recorder> rec;
  if (e.outputs.log) rec.emplace(o.out_dir + "/run.lcmlog", dt, e.outputs.log_images);
  std::optional<RunVideo> video;
  if (e.outputs.video) video.emplace(e, target_pixels, o.out_dir + "/video.avi");
  const runner::Rig rig = runner::makeRig(e);
  const CameraIntrinsics& K = rig.pinhole.intrinsics();
  cv::Mat camera_frame;  // a view of the sim's GRAY8 frame, for the live view

  double t = 0.0;  // s since the run started, summed per tick as the video's frame clock
  double last_report = -1.0;
  auto tick = [&](long i) {
    if (rec) rec->publish(loop);
    channels.add(loop);
    if (i == 0) channels.presize(static_cast<std::size_t>(max_ticks));  // no allocation after
    const long ticks = i + 1;
    if (video) video->add(channels, i, t, sim.object());
    const bool servo = law.phase() != RunPhase::kInit;
    if (servo && !std::isfinite(meter.servoStart())) meter.setServoStart(t);
    const double error_norm = servo ? law.errorNorm() : kNaN;
    if (o.live) {
      const cv::Mat* image = video ? video->image() : nullptr;
      if (image == nullptr && sim.image() != nullptr &&
          sim.image()->encoding == ImageEncoding::kGray8) {
        const CameraImage& f = *sim.image();
        camera_frame =
            cv::Mat(f.height, f.width, CV_8UC1, const_cast<std::uint8_t*>(f.data.data()));
        image = &camera_frame;
      }
      const double t0 = std::isfinite(meter.servoStart()) ? meter.servoStart() : init_time;
      o.live({t - t0, servo, error_norm, loop.have_points ? &loop.points.s : nullptr,
              &target_pixels, image, K.width, K.height});
    }
    if (o.stop != nullptr && o.stop->load() != 0) {
      // The log, the trace and the summary end with this tick, whole.
      channels.trim(static_cast<std::size_t>(ticks));
      if (rec) rec->finish();
      if (video) video->close();
      outputsFromChannels(summaryAndTraceOnly(e), channels, o, wallSeconds(),
                          LogCompleteness::kGaps);
      throw runner::Interrupted(describe("stopped by ", strsignal(o.stop->load()), " at t = ", t,
                                         " s; ", o.out_dir,
                                         "/run.lcmlog, trace.csv and summary.json hold the "
                                         "ticks until then"));
    }
    if (t + dt - last_report >= 0.25) {
      last_report = t + dt;
      meter.report(servo ? "servo" : "init", t + dt, error_norm, ticks);
    }
    t += dt;
  };
  const long ticks = loop.run(
      max_ticks, [&] { return law.phase() == RunPhase::kFinal; }, tick);
  channels.trim(static_cast<std::size_t>(ticks));
  if (rec) rec->finish();
  if (video) video->close();
  const double wall = wallSeconds();
  meter.report("done", t, law.errorNorm(), ticks);

  runner::RunOutcome out =
      outputsFromChannels(summaryAndTraceOnly(e), channels, o, wall, LogCompleteness::kEveryTick);
  if (rec) out.files.push_back("run.lcmlog");
  if (video) {
    out.files.push_back("video.avi");
    if (video->frames() == 0) out.notes.push_back("the video has no frame");
  }
  const bool healthy = sim.object().healthy();
  if (!healthy) out.notes.push_back("the plant became unstable during the run");
  if (law.nonFinite()) out.notes.push_back("non-finite commands were replaced by zero velocity");
  runner::writePlots(e, o, out);
  out.ok = out.ok && healthy && !law.nonFinite();
  return out;
}

}  // namespace deformservo
