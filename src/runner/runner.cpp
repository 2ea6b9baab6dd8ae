#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string_view>
#include <utility>

#include <opencv2/core/mat.hpp>

#include <deformservo/camera/pinhole_camera.hpp>
#include <deformservo/camera/renderer.hpp>
#include <deformservo/camera/video_recorder.hpp>
#include <deformservo/control/controllers.hpp>
#include <deformservo/core/check.hpp>
#include <deformservo/estimation/affine_estimator.hpp>
#include <deformservo/estimation/broyden.hpp>
#include <deformservo/estimation/filter.hpp>
#include <deformservo/estimation/flow_estimator.hpp>
#include <deformservo/estimation/registry.hpp>
#include <deformservo/experiment/trace_writer.hpp>
#include <deformservo/model/analytic_scenes.hpp>
#include <deformservo/plant/soft_body_plant.hpp>
#include <deformservo/robot/arm.hpp>
#include <deformservo/runner/builders.hpp>
#include <deformservo/runner/child_process.hpp>
#include <deformservo/runner/runner.hpp>
#include <deformservo/servo/loops.hpp>
#include <deformservo/servo/oracle_schedule.hpp>
#include <deformservo/servo/paper_setups.hpp>
#include <deformservo/tracking/factory.hpp>

#include "run_log.hpp"
#include "world.hpp"

namespace deformservo::runner {

namespace fs = std::filesystem;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kPi = 3.14159265358979323846;

// --- The plant the drivers act on ------------------------------------------------------------

/// World + arm + camera + tracker behind core's ServoPlant. Between camera frames the last
/// measurement is held (the tracker's rate is the camera's).
class ExperimentPlant final : public ServoPlant {
 public:
  ExperimentPlant(const ExperimentSpec& e, std::unique_ptr<World> world, Rig rig,
                  const VecX& target_pixels, const std::string& video_path)
      : e_(e),
        world_(std::move(world)),
        rig_(std::move(rig)),
        images_(e, rig_, target_pixels, video_path) {
    const int k = world_->markerCount();
    holdStill(*world_, e.hold, e.period);
    x_ = world_->x();
    if (e.robot.arm == ArmKind::kTx60) {
      arm_.emplace(armKinematics(e), startJoints(e, x_), resolverConfig(e));
      x_ = arm_->arm().x() - e.robot.base_offset;  // the arm's x, within IK's tolerance
    }
    markers_.resize(static_cast<std::size_t>(k));
    truth_ = VecX::Constant(2 * k, kNaN);
    truth_px_.resize(static_cast<std::size_t>(k));
    world_->markers(markers_);
    projectMarkers(rig_, markers_, truth_);
    for (int i = 0; i < k; ++i) {
      if (!truth_.segment<2>(2 * i).allFinite()) {
        throw config::ConfigError(
            e.file, 0, e.plant == PlantKind::kBullet ? "camera" : "scene",
            describe("marker ", i, " is not in the camera's image at the start"));
      }
    }
    tracker_ = makeTracker(trackerSettings(e, rig_, truth_));
    observe();
  }

  int markerCount() const override { return world_->markerCount(); }
  void measure(Vec3& x, VecX& s, MarkerMask& valid) override {
    x = x_;
    // The robot's state at this instant, as the sim's ROBOT_STATE carries it: the loops report
    // a tick after its command has moved the arm.
    measured_.xdot = xdot_;
    if (arm_) {
      const Pose& tool = arm_->arm().toolPose();
      measured_.tool_position = tool.translation();
      measured_.tool_orientation = Eigen::Quaterniond(tool.linear());
      measured_.q = arm_->arm().q();
      measured_.qdot = arm_->arm().qdot();
    } else {
      measured_.tool_position = x_ + e_.robot.base_offset;
    }
    s = meas_.s;
    valid = meas_.valid;
    if (!world_->healthy()) std::fill(valid.begin(), valid.end(), 0);
    // The oracle at the state this measurement (and the J-hat built on it) belongs to.
    if (oracle_requested_ && world_->healthy()) {
      DS_REQUIRE(!oracle_pending_, "ExperimentPlant::measure",
                 "an oracle was started before the last one was collected");
      world_->startOracle();
      oracle_pending_ = oracle_started_ = true;
    }
    oracle_requested_ = false;
  }
  void command(const Vec3& v_in, double dt) override {
    Vec3 v = v_in;
    if (!v.allFinite()) {  // never reaches the arm
      v.setZero();
      ++rejected_;
    }
    // An unstable plant's pixels are frozen: the loops would keep commanding on a stale error.
    if (!world_->healthy()) v.setZero();
    if (arm_) {
      arm_->command(v, dt);
      x_ = arm_->arm().x() - e_.robot.base_offset;
      xdot_ = arm_->arm().xdot();
    } else {
      x_ += v * dt;
      xdot_ = v;
    }
    world_->step(x_);
    t_ += dt;
    observe();
  }

  double time() const { return t_; }
  World& world() { return *world_; }
  /// Asks for the true pixel Jacobian at the next measurement (evaluation only). It is
  /// computed while the run goes on, until collectOracle().
  void requestOracle() { oracle_requested_ = true; }
  /// Whether the last measurement started an oracle (once per start).
  bool takeOracleStarted() { return std::exchange(oracle_started_, false); }
  bool oraclePending() const { return oracle_pending_; }
  /// Waits for the pending oracle: ds/dx (2k x 3, px/m) at the measurement that started it.
  const PointJacobian& collectOracle() {
    DS_REQUIRE(oracle_pending_, "ExperimentPlant::collectOracle", "no oracle was started");
    oracle_pending_ = false;  // collected, also when it throws
    world_->collectOracle(Js_oracle_);
    return Js_oracle_;
  }
  /// The robot at the last measurement: x-dot of the step into it (m/s), the tool's position
  /// (m) and orientation in the TX-60 base frame (x + base_offset, level, for the ideal arm),
  /// and the TX-60's joints (rad, rad/s).
  struct MeasuredState {
    Vec3 xdot = Vec3::Zero();
    Vec3 tool_position = Vec3::Zero();
    Eigen::Quaterniond tool_orientation = Eigen::Quaterniond::Identity();
    JointVector q = JointVector::Zero(), qdot = JointVector::Zero();
  };
  const MeasuredState& measured() const { return measured_; }
  const VecX& truthPixels() const { return truth_; }
  long rejectedCommands() const { return rejected_; }
  long videoFrames() const { return images_.videoFrames(); }
  bool hasArm() const { return arm_.has_value(); }
  /// The joint velocities of the last command (rad/s), or null without an arm.
  const JointVector* jointCommand() const { return arm_ ? &arm_->omega() : nullptr; }
  void closeVideo() { images_.closeVideo(); }
  /// The last camera frame rendered (for the tracker or the video), or null.
  const cv::Mat* lastImage() const { return images_.image().empty() ? nullptr : &images_.image(); }
  const Rig& rig() const { return rig_; }
  /// The phase and ||dy|| of the last tick, for the next video frame's caption.
  void setCaption(const char* phase, double error_norm) {
    caption_.phase = phase;
    caption_.error_norm = error_norm;
  }

 private:
  void observe() {
    const RunImages::Due due = images_.due(t_ + 1e-9);
    if (!due.any()) return;
    world_->markers(markers_);
    projectMarkers(rig_, markers_, truth_);
    if (images_.needsImage(due)) world_->facets(facets_);
    images_.render(due, markers_, &facets_);
    if (due.tracker) {
      for (std::size_t i = 0; i < truth_px_.size(); ++i) {
        truth_px_[i] = truth_.segment<2>(2 * static_cast<Eigen::Index>(i));
      }
      TrackerFrame f;
      f.time = t_;
      f.image = e_.tracker.type == TrackerKind::kKlt ? &images_.image() : nullptr;
      f.truth = &truth_px_;
      tracker_->track(f, meas_);
      if (!meas_.ready) {  // a delayed tracker: nothing measured yet, hold the truth of t = 0
        if (meas_.s.size() == 0) {
          meas_.s = truth_;
          meas_.valid.assign(truth_px_.size(), 1);
        }
      }
    }
    if (due.video) {
      caption_.time = t_;
      images_.writeVideo(meas_.s, meas_.valid, caption_);
    }
  }

  const ExperimentSpec& e_;
  std::unique_ptr<World> world_;
  Rig rig_;
  RunImages images_;
  std::optional<CartesianArm> arm_;
  Vec3 x_ = Vec3::Zero(), xdot_ = Vec3::Zero();
  MeasuredState measured_;
  double t_ = 0.0;
  std::vector<Vec3> markers_;
  std::vector<Facet> facets_;
  VideoCaption caption_;
  VecX truth_;
  std::vector<Vec2> truth_px_;
  std::unique_ptr<MarkerTracker> tracker_;
  MarkerMeasurement meas_;
  long rejected_ = 0;
  bool oracle_requested_ = false, oracle_pending_ = false, oracle_started_ = false;
  PointJacobian Js_oracle_;
};

/// A target the features do not tell from the start "converges" at tick 0 and says nothing:
/// the object did not deform (too stiff, too damped, too light) or the motion does not show in
/// them. (A feed-forward run has no convergence to judge: its y* is only for the record.)
void requireTargetChange(const ExperimentSpec& e, const FeatureStack& f, const VecX& y0,
                         const VecX& y_star, const char* key) {
  VecX dy(y_star.size());
  f.error(y0, y_star, dy);
  if (e.controller.law != LawKind::kFeedForward && dy.allFinite() && dy.norm() < e.small_val) {
    throw config::ConfigError(
        e.file, 0, key,
        describe("the target changes the features by ", dy.norm(), ", less than small_val (",
                 e.small_val, "): the run would end at its first tick. The object did not ",
                 "deform (check the scene's material: young_modulus, damping, density), the ",
                 "motion does not show in the features, or y* is the start"));
  }
}

}  // namespace

JointVector startJoints(const ExperimentSpec& e, const Vec3& x) {
  Pose target = Pose::Identity();
  target.linear() = Eigen::AngleAxisd(kPi, Vec3::UnitX()).matrix();
  target.translation() = x + e.robot.base_offset;
  JointVector seed;
  seed << 0.2, 0.3, 1.6, 0.0, 1.2, 0.0;
  const IkResult ik = solveInverseKinematics(armKinematics(e), target, seed);
  if (!ik.converged) {
    throw config::ConfigError(e.file, 0, "robot.base_offset",
                              describe("the TX-60 cannot reach the start position ",
                                       (x + e.robot.base_offset).transpose(),
                                       " m (base frame), IK error ", ik.position_error, " m"));
  }
  return ik.q;
}

VecX computeTarget(const ExperimentSpec& e, VecX* target_pixels) {
  const FeatureStack f = e.featureStack();
  const Rig rig = makeRig(e);
  std::unique_ptr<World> w = makeWorld(e);
  std::vector<Vec3> r;
  settleAtRest(*w, e);
  VecX s(2 * w->markerCount());
  w->markers(r);
  projectMarkers(rig, r, s);
  const VecX y0 = f.value(s);
  for (int i = 0; i < w->markerCount(); ++i) {
    if (!s.segment<2>(2 * i).allFinite()) {
      throw config::ConfigError(
          e.file, 0, e.plant == PlantKind::kBullet ? "camera" : "scene",
          describe("marker ", i, " is not in the camera's image at the start"));
    }
  }
  if (e.robot.arm == ArmKind::kTx60) startJoints(e, w->x());  // throws when out of reach
  // A given y* is checked against the start as a computed one is.
  const bool given = e.target.y_star.has_value();
  if (given) {
    if (target_pixels) target_pixels->resize(0);
    requireTargetChange(e, f, y0, *e.target.y_star, "target.y_star");
    return *e.target.y_star;
  }
  moveToTarget(*w, e);
  DS_REQUIRE(w->healthy(), e.file, "the plant became unstable while its target was computed");
  w->markers(r);
  projectMarkers(rig, r, s);
  DS_REQUIRE(s.allFinite(), e.file + ": target",
             "a marker leaves the image at the target: choose a smaller displacement");
  if (target_pixels) *target_pixels = s;
  const VecX y_star = f.value(s);
  requireTargetChange(e, f, y0, y_star,
                      e.target.scene_target ? "target.scene_target" : "target.displacement");
  return y_star;
}

const std::vector<std::string>& runOutputNames() {
  static const std::vector<std::string> names = {"summary.json",
                                                 "trace.csv",
                                                 "run.lcmlog",
                                                 "video.avi",
                                                 "experiment.yaml",
                                                 "plots.txt",
                                                 "summary.md",
                                                 "summary.csv",
                                                 "error.png",
                                                 "error_norm.png",
                                                 "image_trajectory.png",
                                                 "ee_position.png",
                                                 "velocity.png",
                                                 "flow.png",
                                                 "error_norm_compare.png",
                                                 "flow_compare.png"};
  return names;
}

namespace {

void checkOneOutputDirectory(const std::string& dir, const std::vector<std::string>& keep,
                             std::vector<std::string>& earlier) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    throw std::invalid_argument(describe(dir, ": cannot create the output directory (",
                                         ec ? ec.message() : std::string("not a directory"), ")"));
  }
  for (const std::string& name : runOutputNames()) {
    const fs::path p = fs::path(dir) / name;
    const fs::file_status st = fs::symlink_status(p, ec);
    if (ec || st.type() == fs::file_type::not_found) continue;
    if (std::any_of(keep.begin(), keep.end(),
                    [&](const std::string& k) { return fs::equivalent(k, p, ec); })) {
      continue;
    }
    if (st.type() == fs::file_type::symlink) {
      throw std::invalid_argument(
          describe(p.string(), ": is a symlink; a run does not write through one"));
    }
    if (st.type() != fs::file_type::regular) {
      throw std::invalid_argument(describe(p.string(), ": exists and is not a regular file"));
    }
    std::ofstream probe(p, std::ios::app);  // opening to append changes nothing
    if (!probe) throw std::invalid_argument(describe(p.string(), ": cannot be written"));
    earlier.push_back(p.string());
  }
  const fs::path probe_path = fs::path(dir) / ".deformservo-write-test";
  {
    std::ofstream probe(probe_path);
    if (!probe) {
      throw std::invalid_argument(describe(dir, ": the output directory is not writable"));
    }
  }
  fs::remove(probe_path, ec);
}

}  // namespace

std::vector<std::string> checkOutputDirectory(const std::string& dir, const ExperimentSpec& spec,
                                              bool replace, const std::vector<std::string>& keep) {
  std::vector<std::string> earlier;
  checkOneOutputDirectory(dir, keep, earlier);
  for (const MemberSpec& m : spec.members)
    checkOneOutputDirectory(dir + "/" + m.name, keep, earlier);
  if (!earlier.empty() && !replace) {
    std::string names;
    for (const std::string& f : earlier)
      names += " " + fs::path(f).lexically_relative(dir).string();
    throw std::invalid_argument(describe(dir, ": holds the outputs of an earlier run (",
                                         names.substr(1),
                                         "); --force replaces them, or give another --out"));
  }
  for (const std::string& f : earlier) fs::remove(f);  // only once every directory passed
  return earlier;
}

RunOutcome runSingle(const ExperimentSpec& e, const RunOptions& o) {
  DS_REQUIRE(!e.isComparison(), "runSingle", "a comparison runs with runComparison");
  DS_REQUIRE(!o.out_dir.empty(), "runSingle", "needs an output directory");
  const auto wall0 = std::chrono::steady_clock::now();
  auto wallSeconds = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  };
  fs::create_directories(o.out_dir);
  RunOutcome out;
  out.dir = o.out_dir;

  const FeatureStack features = e.featureStack();
  const int k = features.markerCount();
  const int h = features.dimension();
  const double dt = e.period;
  const bool adaptive = e.controller.law == LawKind::kAdaptive;
  const bool feedforward = e.controller.law == LawKind::kFeedForward;
  const double init_time =
      adaptive ? 0.0
               : static_cast<double>(ExplorationMotion(e.controller.exploration_speed,
                                                       e.controller.exploration_period, dt)
                                         .ticks()) *
                     dt;
  // The adaptive law's sampling phase has no fixed length: its total is known once it ends.
  double servo_start = adaptive ? kNaN : init_time;
  // ticks/s over the last 0.2-0.4 s of wall time (from the previous window's start), not since
  // the start: the target phase and the set-up would weigh on it for the whole run.
  struct Anchor {
    double wall = -1.0;
    long ticks = 0;
  };
  Anchor window, previous;
  auto report = [&](const char* phase, double t, double err, long ticks) {
    if (!o.progress) return;
    const double wall = wallSeconds();
    // No ticks yet (the target phase): nothing to measure; a new count restarts the windows.
    if (ticks > 0 && (window.wall < 0 || ticks < window.ticks)) window = previous = {wall, ticks};
    if (ticks > 0 && wall - window.wall >= 0.2) {
      previous = window;
      window = {wall, ticks};
    }
    const Anchor& from = previous.wall < window.wall ? previous : window;
    const double rate = ticks > 0 && wall > from.wall && ticks > from.ticks
                            ? static_cast<double>(ticks - from.ticks) / (wall - from.wall)
                            : 0.0;
    const double total = (std::isfinite(servo_start) ? servo_start : t) + e.duration;
    o.progress({e.name, phase, t, total, err, rate, e.small_val, servo_start});
  };
  report("target", 0.0, kNaN, 0);

  VecX target_pixels;
  const VecX y_star = computeTarget(e, &target_pixels);

  const std::string video_path = e.outputs.video ? o.out_dir + "/video.avi" : std::string();
  ExperimentPlant plant(e, makeWorld(e), makeRig(e), target_pixels, video_path);

  RunSummaryAccumulator acc(summaryConfig(e, features));
  std::optional<TraceWriter> trace;
  if (e.outputs.trace) trace.emplace(o.out_dir + "/trace.csv", k, h);
  std::optional<RunLog> log;
  if (e.outputs.log) log.emplace(o.out_dir + "/run.lcmlog", k, h, y_star);

  std::unique_ptr<PointJacobianEstimator> estimator;
  if (!adaptive) estimator = makeEstimator(e.estimator.type, k, e.estimator.gamma);

  // Oracle, in the servo phase: for the adaptive law its model's J (T-hat / z-hat) is judged.
  const bool use_oracle = e.outputs.oracle_period > 0;
  OracleSchedule oracles(use_oracle ? std::max(1L, ticksFor(e.outputs.oracle_period, dt)) : 0);
  DeformationJacobian J_oracle = DeformationJacobian::Zero(h, kDof);
  const std::string estimator_name = estimator ? e.estimator.type : std::string("none");
  VecX y_tmp(h);
  PointJacobian Js_adaptive = PointJacobian::Zero(2 * k, kDof);

  long tick = 0;
  double last_report = -1.0;
  const int adaptive_marker = adaptive ? e.features[0].markers[0] : 0;
  // An oracle is judged against the J-hat of the tick that started it; it comes out as the
  // sim publishes it (OracleSchedule).
  VecX oracle_s(2 * k);
  DeformationJacobian oracle_J_hat = DeformationJacobian::Zero(h, kDof);
  auto addOracle = [&](const PointJacobian& Js) {
    const long oracle_tick = oracles.take();
    features.evaluate(oracle_s, Js, y_tmp, J_oracle);
    acc.addOracle(oracle_J_hat, J_oracle);
    if (log) {
      log->addOracle(oracle_tick, static_cast<double>(oracle_tick) * dt, Js,
                     static_cast<double>(tick) * dt);
    }
  };
  auto observer = [&](const TickRecord& r) {
    if (plant.takeOracleStarted()) {
      oracle_s = r.s;
      oracle_J_hat = r.J;
      oracles.started(tick);
    }
    if (oracles.dueAt(tick)) addOracle(plant.collectOracle());
    if (r.phase == ServoPhase::kServo && !std::isfinite(servo_start))
      servo_start = plant.time() - dt;
    acc.add(r);
    if (trace) trace->add(r);
    const bool servo = r.phase == ServoPhase::kServo;
    plant.setCaption(servo ? "servo" : "init", servo ? r.dy.norm() : kNaN);
    if (o.live) {
      const CameraIntrinsics& K = plant.rig().pinhole.intrinsics();
      o.live({servo ? r.t : r.t - init_time, servo, servo ? r.dy.norm() : kNaN, &r.s,
              &target_pixels, plant.lastImage(), K.width, K.height});
    }
    if (log) {
      const PointJacobian* Js = estimator ? &estimator->pointJacobian() : nullptr;
      if (!Js) {
        Js_adaptive.middleRows<2>(2 * adaptive_marker) = r.J;
        Js = &Js_adaptive;
      }
      // Stamped with the tick's start, when x and s were measured (the sim's convention).
      const ExperimentPlant::MeasuredState& m = plant.measured();
      log->add(tick, static_cast<double>(tick) * dt, dt, r, *Js, estimator_name,
               plant.hasArm() ? &m.q : nullptr, plant.hasArm() ? &m.qdot : nullptr, m.xdot,
               m.tool_position, m.tool_orientation, plant.jointCommand());
    }
    if (o.stop != nullptr && o.stop->load() != 0) {
      // The log and the trace end with this tick, whole; the outputs are not written.
      if (log) log->close();
      if (trace) trace->close();
      plant.closeVideo();
      throw Interrupted(describe("stopped by ", strsignal(o.stop->load()), " at t = ", plant.time(),
                                 " s; ", o.out_dir,
                                 "/run.lcmlog and trace.csv "
                                 "hold the ticks until then"));
    }
    ++tick;
    if (r.phase == ServoPhase::kServo && oracles.startsAt(tick)) plant.requestOracle();
    if (plant.time() - last_report >= 0.25) {
      last_report = plant.time();
      report(r.phase == ServoPhase::kServo ? "servo" : "init", plant.time(),
             r.phase == ServoPhase::kServo ? r.dy.norm() : kNaN, tick);
    }
  };

  ServoResult res;
  if (adaptive) {
    AdaptiveServoLoop loop(adaptive_marker, y_star.head<2>(), adaptiveConfig(e));
    res = loop.run(plant, observer);
  } else if (feedforward) {
    FeedForwardLoop loop(features, y_star, *estimator, feedForwardConfig(e));
    res = loop.run(plant, observer);
  } else {
    FlowServoLoop loop(features, y_star, *estimator, flowConfig(e, features));
    res = loop.run(plant, observer);
  }
  // One started at the final measurement (which no tick observes) has no J-hat to judge.
  const bool unobserved = plant.takeOracleStarted();
  if (plant.oraclePending()) {
    const PointJacobian& Js = plant.collectOracle();
    if (!unobserved) addOracle(Js);
  }
  acc.addFinalMeasurement(res);
  plant.closeVideo();
  if (trace) trace->close();
  if (log) {
    if (res.final_error.size() == h)
      log->addFinal(tick, static_cast<double>(tick) * dt, res.final_error);
    log->close();
  }
  report("done", plant.time(), res.final_error_norm, tick);

  out.summary = acc.summary(wallSeconds());
  saveSummaryJson(out.summary, o.out_dir + "/summary.json");
  out.files.push_back("summary.json");
  if (trace) out.files.push_back("trace.csv");
  if (log) out.files.push_back("run.lcmlog");
  if (e.outputs.video) {
    out.files.push_back("video.avi");
    if (plant.videoFrames() == 0) out.notes.push_back("the video has no frame");
  }
  if (!plant.world().healthy()) out.notes.push_back("the plant became unstable during the run");
  if (plant.rejectedCommands() > 0 || res.non_finite_command) {
    out.notes.push_back("non-finite commands were replaced by zero velocity");
  }
  writePlots(e, o, out);
  out.ok = plant.world().healthy() && !res.non_finite_command &&
           (feedforward ? res.ticks == ticksFor(e.duration, dt) : out.summary.converged);
  return out;
}

std::vector<RunOutcome> runComparison(const ExperimentSpec& e, const RunOptions& o,
                                      std::vector<std::string>* files, const MemberRunner& run) {
  DS_REQUIRE(e.isComparison(), "runComparison", "the experiment has no compare section");
  fs::create_directories(o.out_dir);
  std::vector<RunOutcome> outs;
  std::vector<RunSummary> summaries;
  std::vector<std::string> dirs;
  for (const MemberSpec& m : e.members) {
    const ExperimentSpec member = loadMember(e, m);
    RunOptions mo = o;
    mo.out_dir = o.out_dir + "/" + m.name;
    outs.push_back(run ? run(member, mo) : runSingle(member, mo));
    summaries.push_back(outs.back().summary);
    dirs.push_back(mo.out_dir);
  }
  saveSummaryTables(summaries, o.out_dir + "/summary");
  if (files) {
    files->push_back("summary.md");
    files->push_back("summary.csv");
  }
  if (e.outputs.plots && !o.python.empty() && !o.tools_dir.empty()) {
    std::vector<std::string> args = {o.tools_dir + "/plot_compare.py",
                                     "--by",
                                     e.compare_by,
                                     "--title",
                                     e.name,
                                     "--out",
                                     o.out_dir};
    args.insert(args.end(), dirs.begin(), dirs.end());
    if (!runChild(o.python, args, {o.out_dir + "/plots.txt"})) {
      outs.front().notes.push_back("tools/plot_compare.py failed; see " + o.out_dir + "/plots.txt");
    } else if (files) {
      for (const auto& entry : fs::directory_iterator(o.out_dir)) {
        if (entry.path().extension() == ".png") files->push_back(entry.path().filename().string());
      }
    }
  }
  return outs;
}

}  // namespace deformservo::runner
