#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <optional>
#include <stdexcept>

#include <deformservo/control/pseudo_inverse.hpp>
#include <deformservo/core/check.hpp>
#include <deformservo/estimation/flow_estimator.hpp>
#include <deformservo/estimation/registry.hpp>
#include <deformservo/experiment/run_summary.hpp>
#include <deformservo/experiment/trace_writer.hpp>
#include <deformservo/model/analytic_scenes.hpp>
#include <deformservo/system/experiment.hpp>
#include <deformservo/transport/bus.hpp>
#include <deformservo/transport/channels.hpp>

namespace deformservo {

namespace fs = std::filesystem;
using runner::ExperimentSpec;

namespace {

/// The deformable object of the experiment and its x(0) (m, scene frame).
std::unique_ptr<DeformableObject> makeObject(const ExperimentSpec& e, Vec3* x0) {
  if (e.plant == runner::PlantKind::kBullet) {
    auto b = std::make_unique<BulletObject>(e.scene, e.hold, e.period, runner::oracleConfig(e));
    *x0 = b->endEffector();
    return b;
  }
  const AnalyticScene scene = makeAnalyticScene(e.scene.name);
  *x0 = scene.x0;
  return std::make_unique<AffineObject>(scene.plant);
}

/// video.avi of a logged run: from the markers of ticks 0..last, over the object and the tool
/// of a copy of the plant driven through the logged x (the plant is a function of its x
/// sequence, so it is the sim's). Returns the frames written.
long writeVideo(const ExperimentSpec& e, const RunChannels& ch, long last, const std::string& path,
                bool gaps) {
  VecX target_pixels;
  runner::computeTarget(e, &target_pixels);
  RunVideo video(e, target_pixels, path);
  Vec3 x0;
  const std::unique_ptr<DeformableObject> object = makeObject(e, &x0);
  Eigen::Matrix3Xd r;
  double t = 0.0;  // summed per tick, as runExperiment sums it
  Vec3 x = x0;
  for (long i = 0; i <= last; ++i, t += e.period) {
    const LoggedTick& lt = ch.ticks[static_cast<std::size_t>(i)];
    if (!gaps && !(lt.have_state && lt.have_truth)) {
      throw std::runtime_error(describe(e.name, ": the run's log has no ",
                                        lt.have_state ? "MARKERS_TRUTH" : "ROBOT_STATE",
                                        " for tick ", i, " (the video)"));
    }
    if (lt.have_state) x = lt.state.x;
    object->step(x, Pose::Identity(), i == 0 ? 0.0 : e.period, r);
    video.add(ch, i, t, *object);
  }
  video.close();
  return video.frames();
}

}  // namespace

// ---------------------------------------------------------------------------------------------
RunVideo::RunVideo(const ExperimentSpec& e, const VecX& target_pixels, const std::string& path)
    : images_(e, runner::makeRig(e), target_pixels, path) {}

void RunVideo::add(const RunChannels& ch, long i, double t, const DeformableObject& object) {
  const LoggedTick& lt = ch.ticks[static_cast<std::size_t>(i)];
  if (lt.have_truth && lt.have_points) seen_ = i;
  const runner::RunImages::Due due = images_.due(t + 1e-9);
  if (!due.any() || seen_ < 0) return;
  const LoggedTick& shown = ch.ticks[static_cast<std::size_t>(seen_)];
  const Eigen::Matrix3Xd& r = shown.truth.r;
  markers_.resize(static_cast<std::size_t>(r.cols()));
  for (Eigen::Index j = 0; j < r.cols(); ++j) markers_[static_cast<std::size_t>(j)] = r.col(j);
  if (images_.needsImage(due)) object.facets(facets_);
  images_.render(due, markers_, &facets_);
  if (due.video) {
    VideoCaption c;
    c.time = t;
    const LoggedTick* before = i >= 2 ? &ch.ticks[static_cast<std::size_t>(i - 2)] : nullptr;
    if (before && before->have_deformation) {
      const bool servo = before->deformation.phase != RunPhase::kInit;
      c.phase = servo ? "servo" : "init";
      if (servo) c.error_norm = before->deformation.dy.norm();
    }
    images_.writeVideo(shown.points.s, shown.points.valid, c);
  }
}

BulletObject::BulletObject(const config::SceneSpec& scene, double hold, double period,
                           plant::OracleConfig oracle)
    : plant_(scene), oracle_(scene, oracle) {
  DS_REQUIRE(std::isfinite(hold) && hold >= 0 && period > 0, "BulletObject",
             describe("needs hold >= 0 and period > 0, got ", hold, " and ", period));
  const Vec3 x = plant_.endEffector();
  const long n = std::lround(hold / period);
  for (long i = 0; i < n; ++i) plant_.step(x);
}

void BulletObject::step(const Vec3& x, const Pose&, double dt, Eigen::Matrix3Xd& r) {
  if (dt > 0) plant_.step(x);
  if (r.cols() != markerCount()) r.resize(3, markerCount());
  for (int i = 0; i < markerCount(); ++i) r.col(i) = plant_.marker(i);
}

bool BulletObject::startOracle() {
  if (!plant_.healthy()) return false;
  oracle_.start(plant_);
  return true;
}

void BulletObject::facets(std::vector<Facet>& out) const { runner::sceneFacets(plant_, out); }

// ---------------------------------------------------------------------------------------------
void requireComponentLaw(const ExperimentSpec& e) {
  switch (e.controller.law) {
    case LawKind::kDynamic:
    case LawKind::kStatic:
    case LawKind::kAdaptive:
    case LawKind::kFeedForward:
      return;
  }
  throw config::ConfigError(e.file, 0, "controller.law",
                            "does not run on the processes (dynamic, static, adaptive and "
                            "feedforward do)");
}

SystemConfig systemConfigFor(const ExperimentSpec& e, SystemConfig c) {
  requireComponentLaw(e);
  // SystemConfig's law and estimator name the analytic flags' choices (flow laws, an
  // estimator); the feed-forward and adaptive runs keep the flags' there, the processes build
  // their law from the experiment.
  const bool flow = e.controller.law == LawKind::kDynamic || e.controller.law == LawKind::kStatic;
  if (flow) c.law = toString(e.controller.law);
  if (e.estimator.type != "none") c.estimator = e.estimator.type;
  c.tracker = toString(e.tracker.type);
  c.arm = e.robot.arm;
  c.period = e.period;
  c.duration = e.duration;
  c.camera_fps = runner::makeRig(e).frame_rate;
  c.pixel_noise = e.tracker.noise;
  c.seed = e.seed;
  c.log_images = e.outputs.log_images;
  c.stop_on_convergence = true;  // Algorithm 1 step 10 always stops an experiment
  return c;
}

long runTicks(const ExperimentSpec& e) {
  const long servo = static_cast<long>(std::llround(e.duration / e.period)) + 1;
  if (e.controller.law == LawKind::kAdaptive) {
    // Step 1 has no fixed length: each of the P samples and the return to x(0) at most
    // approach_timeout; the run's FINAL tick ends it earlier.
    const AdaptiveServoConfig a = runner::adaptiveConfig(e);
    const long approach = static_cast<long>(std::llround(a.approach_timeout / e.period));
    return static_cast<long>(a.sample_offsets.size() + 1) * approach + servo;
  }
  return runner::explorationTicks(e) + servo;
}

std::unique_ptr<Sim> makeSim(const ExperimentSpec& e, const SystemConfig& flags) {
  requireComponentLaw(e);
  const runner::Rig rig = runner::makeRig(e);
  SimConfig sc;
  sc.period = e.period;
  sc.arm = e.robot.arm;
  sc.scene_offset = e.robot.base_offset;
  sc.hold_ticks = flags.hold_ticks;
  sc.velocity_limits = e.robot.velocity_limits;
  sc.joint_velocity_limits = runner::resolverConfig(e).joint_velocity_limits;
  sc.kinematics = runner::armKinematics(e);
  sc.render_images = e.tracker.type == TrackerKind::kKlt;
  sc.camera_fps = rig.frame_rate;
  sc.render.noise_std = e.tracker.image_noise;
  sc.render.noise_seed = e.seed;
  sc.render.frame_rate = rig.frame_rate;
  if (e.outputs.oracle_period > 0) {
    // An oracle starts at each multiple after the first servo tick (the first servo tick's
    // successor is the first candidate). Algorithm 2's servo
    // start is known only when its sampling ends: the law's first SERVO DEFORMATION says it.
    sc.oracle_every = std::max(1L, std::lround(e.outputs.oracle_period / e.period));
    sc.oracle_after_init = e.controller.law == LawKind::kAdaptive;
    sc.oracle_first = sc.oracle_after_init ? 0 : runner::explorationTicks(e) + 1;
  }
  Vec3 x0;
  std::unique_ptr<DeformableObject> object = makeObject(e, &x0);
  return std::make_unique<Sim>(std::move(object), rig.perspective(), rig.pinhole, x0, sc);
}

std::unique_ptr<Track> makeTrack(const ExperimentSpec& e) {
  requireComponentLaw(e);
  const runner::Rig rig = runner::makeRig(e);
  const int k = e.featureStack().markerCount();
  VecX truth0 = VecX::Zero(2 * k);
  if (e.tracker.type == TrackerKind::kKlt) {
    // The KLT tracker starts from the markers' true pixels at the start of the run.
    Vec3 x0;
    std::unique_ptr<DeformableObject> object = makeObject(e, &x0);
    Eigen::Matrix3Xd r;
    object->step(x0, Pose::Identity(), 0.0, r);
    std::vector<Vec3> points(static_cast<std::size_t>(r.cols()));
    for (Eigen::Index i = 0; i < r.cols(); ++i) points[static_cast<std::size_t>(i)] = r.col(i);
    truth0.resize(2 * r.cols());
    runner::projectMarkers(rig, points, truth0);
    DS_REQUIRE(truth0.allFinite(), e.file, "a marker is not in the camera's image at the start");
  }
  return std::make_unique<Track>(runner::trackerSettings(e, rig, truth0));
}

std::unique_ptr<Estimate> makeEstimate(const ExperimentSpec& e) {
  requireComponentLaw(e);
  const FeatureStack features = e.featureStack();
  EstimateConfig ec;
  ec.estimator = e.estimator.type;
  ec.period = e.period;
  ec.flow_gamma = e.controller.flow_gamma;
  ec.sdot_observer = e.controller.sdot_observer;
  if (e.controller.law == LawKind::kAdaptive) {
    // Algorithm 2 has its own model (estimator: none); the estimate process still runs, with
    // the default perspective estimator, and its JACOBIAN is not used by the law.
    ec.estimator = "perspective";
    return std::make_unique<Estimate>(
        features, std::make_unique<FlowEstimator>(features.markerCount(), FlowEstimatorConfig{}),
        ec);
  }
  return std::make_unique<Estimate>(
      features, makeEstimator(e.estimator.type, features.markerCount(), e.estimator.gamma), ec);
}

std::unique_ptr<CommandLaw> makeCommandLaw(const ExperimentSpec& e, const SystemConfig& flags,
                                           const VecX* y_star) {
  requireComponentLaw(e);
  const FeatureStack features = e.featureStack();
  CommandConfig cc;
  cc.flow = runner::flowConfig(e, features);
  cc.law = e.controller.law;
  if (e.controller.law == LawKind::kAdaptive) {
    cc.adaptive = runner::adaptiveConfig(e);
    cc.adaptive_marker = e.features[0].markers[0];
  } else if (e.controller.law == LawKind::kFeedForward) {
    cc.feedforward = runner::feedForwardConfig(e);
  }
  cc.stale_ticks = flags.stale_ticks;
  cc.arm = e.robot.arm;
  cc.kinematics = runner::armKinematics(e);
  cc.resolver = runner::resolverConfig(e);
  return std::make_unique<CommandLaw>(features, y_star ? *y_star : runner::computeTarget(e), cc);
}

ComponentLoop makeLoop(const ExperimentSpec& e) {
  // Braced initialisation: built in this order.
  return ComponentLoop{makeSim(e), makeTrack(e), makeEstimate(e), makeCommandLaw(e)};
}

EmbeddedResult runExperimentEmbedded(const ExperimentSpec& e, const EmbeddedObserver& observer) {
  ComponentLoop loop = makeLoop(e);
  const CommandLaw& law = *loop.law;
  EmbeddedResult result;
  result.ticks = loop.run(
      runTicks(e), [&] { return law.phase() == RunPhase::kFinal; },
      [&](long i) {
        if (observer) observer(observedTick(loop));
        if (law.phase() == RunPhase::kInit) {
          result.init_ticks = i + 1;
        } else {
          result.final_error = law.error();
          result.final_error_norm = law.errorNorm();
        }
      });
  finishResult(loop, result);
  return result;
}

// ---------------------------------------------------------------------------------------------
LoggedTick* RunChannels::slot(std::int64_t tick) {
  constexpr std::int64_t kMaxTicks = 100'000'000;
  if (tick < 0 || tick >= kMaxTicks) return nullptr;
  const auto n = static_cast<std::size_t>(tick);
  if (ticks.size() <= n) ticks.resize(n + 1);
  return &ticks[n];
}

void RunChannels::add(const ComponentLoop& loop) {
  const Sim& sim = *loop.sim;
  keep(sim.state(), &LoggedTick::have_state, &LoggedTick::state);
  keep(sim.truth(), &LoggedTick::have_truth, &LoggedTick::truth);
  if (const FeaturePoints* p = loop.pointsOrNull())
    keep(*p, &LoggedTick::have_points, &LoggedTick::points);
  if (const JacobianEstimate* J = loop.jacobianOrNull())
    keep(*J, &LoggedTick::have_jacobian, &LoggedTick::jacobian);
  keep(loop.command, &LoggedTick::have_command, &LoggedTick::command);
  if (loop.status == CommandStatus::kOk)
    keep(loop.deformation, &LoggedTick::have_deformation, &LoggedTick::deformation);
  if (const JacobianEstimate* o = sim.oracle())
    keep(*o, &LoggedTick::have_oracle, &LoggedTick::oracle);
}

void RunChannels::presize(std::size_t count) {
  if (ticks.empty() || count <= ticks.size()) return;
  LoggedTick shape = ticks.front();
  shape.have_state = shape.have_points = shape.have_jacobian = shape.have_command =
      shape.have_deformation = shape.have_truth = shape.have_oracle = false;
  // An oracle has the point Jacobian's shape.
  shape.oracle = shape.jacobian;
  ticks.resize(count, shape);
}

RunChannels readRunChannels(const std::string& path) {
  LogReplayBus bus(path);
  RunChannels out;
  Subscriber<Tick> ticks(bus, std::string(channels::kTick), [&](const Tick& m) {
    if (m.mode == TimingMode::kRealtime) out.realtime = true;
  });
  auto on = [&](auto have, auto field) {
    return [&out, have, field](const auto& m) { out.keep(m, have, field); };
  };
  Subscriber<RobotState> states(bus, std::string(channels::kRobotState),
                                on(&LoggedTick::have_state, &LoggedTick::state));
  Subscriber<FeaturePoints> points(bus, std::string(channels::kFeaturePoints),
                                   on(&LoggedTick::have_points, &LoggedTick::points));
  Subscriber<JacobianEstimate> jacobians(bus, std::string(channels::kJacobian),
                                         on(&LoggedTick::have_jacobian, &LoggedTick::jacobian));
  Subscriber<Command> commands(bus, std::string(channels::kCommand),
                               on(&LoggedTick::have_command, &LoggedTick::command));
  Subscriber<DeformationState> deformations(
      bus, std::string(channels::kDeformation),
      on(&LoggedTick::have_deformation, &LoggedTick::deformation));
  Subscriber<MarkersTruth> truths(bus, std::string(channels::kMarkersTruth),
                                  on(&LoggedTick::have_truth, &LoggedTick::truth));
  Subscriber<JacobianEstimate> oracles(bus, std::string(channels::kOracle),
                                       on(&LoggedTick::have_oracle, &LoggedTick::oracle));
  Subscriber<ProcessStatus> status(
      bus, std::string(channels::kStatus),
      [&](const ProcessStatus& m) {
        if (m.process == "sim") out.deadline_misses = static_cast<long>(m.deadline_misses);
      },
      {}, Subscriber<ProcessStatus>::Sources::kAny);
  while (bus.handle(std::chrono::milliseconds(0)) >= 0) {
  }
  out.dropped = static_cast<long>(bus.droppedCount());
  return out;
}

runner::RunOutcome outputsFromChannels(const ExperimentSpec& e, const RunChannels& ch,
                                       const runner::RunOptions& o, double wall_time_s,
                                       LogCompleteness completeness) {
  const bool gaps = completeness == LogCompleteness::kGaps;
  requireComponentLaw(e);
  DS_REQUIRE(!o.out_dir.empty(), "outputsFromChannels", "needs an output directory");
  fs::create_directories(o.out_dir);
  runner::RunOutcome out;
  out.dir = o.out_dir;
  const FeatureStack features = e.featureStack();
  const int k = features.markerCount();
  const int h = features.dimension();
  const double dt = e.period;
  const long max_servo = static_cast<long>(std::llround(e.duration / dt));
  const long max_ticks = runTicks(e);
  long init_ticks = -1;  // the first tick whose DEFORMATION is not INIT
  const bool adaptive = e.controller.law == LawKind::kAdaptive;

  RunSummaryAccumulator acc(runner::summaryConfig(e, features));
  std::optional<TraceWriter> trace;
  if (e.outputs.trace) trace.emplace(o.out_dir + "/trace.csv", k, h);
  const DampedPseudoInverse pinv(e.controller.pinv);
  Eigen::Matrix<double, kDof, Eigen::Dynamic> Jplus(kDof, h);

  DeformationJacobian J_oracle = DeformationJacobian::Zero(h, kDof);
  VecX y_oracle(h);
  bool invalid_commands = false;
  long final_tick = 0;
  long skipped = 0;
  const LoggedTick* last_deformation = nullptr;  // kGaps: the end of a log without a FINAL
  long last_deformation_tick = 0;
  for (long t = 0;; ++t) {
    const auto n = static_cast<std::size_t>(t);
    if (n >= ch.ticks.size()) {
      if (gaps && last_deformation != nullptr) {
        const DeformationState& d = last_deformation->deformation;
        const long from = d.phase != RunPhase::kInit && init_ticks >= 0 ? init_ticks : 0;
        acc.addFinalMeasurement(static_cast<double>(last_deformation_tick - from) * dt, d.dy);
        final_tick = last_deformation_tick;
        out.notes.push_back(describe("the log has no FINAL: its last DEFORMATION (tick ",
                                     final_tick, ") is taken as the final measurement"));
        break;
      }
      throw std::runtime_error(describe(e.name, ": the run's log ends at tick ", t,
                                        " before the run did (", max_ticks, " ticks at most)"));
    }
    const LoggedTick& lt = ch.ticks[n];
    if (lt.have_deformation) last_deformation = &lt, last_deformation_tick = t;
    // The servo clock starts at the first servo DEFORMATION, whether its tick is whole or not.
    if (lt.have_deformation && lt.deformation.phase != RunPhase::kInit && init_ticks < 0) {
      init_ticks = t;
    }
    const bool final_phase = lt.have_deformation && lt.deformation.phase == RunPhase::kFinal;
    const char* missing = !lt.have_deformation ? "DEFORMATION"
                          : final_phase        ? nullptr
                          : !lt.have_state     ? "ROBOT_STATE"
                          : !lt.have_points    ? "FEATURE_POINTS"
                          : !lt.have_jacobian  ? "JACOBIAN"
                          : !lt.have_command   ? "COMMAND"
                                               : nullptr;
    if (missing != nullptr) {
      if (gaps) {
        ++skipped;
        continue;
      }
      throw std::runtime_error(
          describe(e.name, ": the run's log has no ", missing, " for tick ", t));
    }
    const DeformationState& d = lt.deformation;
    const bool servo = d.phase != RunPhase::kInit;
    const double t_phase = static_cast<double>(servo ? t - init_ticks : t) * dt;
    if (final_phase || (servo && t - init_ticks == max_servo)) {
      acc.addFinalMeasurement(t_phase, d.dy);  // Algorithm 1 step 10: no command follows
      final_tick = t;
      break;
    }
    if (lt.command.status == CommandStatus::kInvalidInput) invalid_commands = true;
    const Command& c = lt.command;
    const bool saturated =
        std::any_of(c.v_saturated.begin(), c.v_saturated.end(), [](bool b) { return b; });
    // Algorithm 2's J is the command's own, never damped (AdaptiveServoLoop reports none).
    // The law's own J-hat (DEFORMATION): for Algorithm 2 its model's, not the estimate's.
    const DeformationJacobian& J = d.J;
    const bool rank_deficient = servo && !adaptive && pinv.compute(J, Jplus).rank_deficient;
    const TickRecord r{t_phase,     servo ? ServoPhase::kServo : ServoPhase::kInitialisation,
                       lt.state.x,  c.v,
                       lt.points.s, d.y,
                       d.dy,        d.ydot,
                       d.m,         J,
                       saturated,   rank_deficient};
    TickExtras extras;
    if (lt.have_oracle && lt.oracle.point.rows() == 2 * k) {
      features.evaluate(lt.points.s, lt.oracle.point, y_oracle, J_oracle);
      extras.J_oracle = &J_oracle;
    }
    acc.add(r, extras);
    if (trace) trace->add(r);
  }
  if (trace) trace->close();
  acc.addDeadlineMisses(ch.deadline_misses);
  out.summary = acc.summary(wall_time_s);
  saveSummaryJson(out.summary, o.out_dir + "/summary.json");
  out.files.push_back("summary.json");
  if (trace) out.files.push_back("trace.csv");
  if (skipped > 0) {
    out.notes.push_back(describe(skipped,
                                 " ticks of the log lack one of their messages: left out"
                                 " of the summary and the trace"));
  }
  const bool truth = std::any_of(ch.ticks.begin(), ch.ticks.end(),
                                 [](const LoggedTick& lt) { return lt.have_truth; });
  if (e.outputs.video && !truth) {
    out.notes.push_back("the log has no MARKERS_TRUTH: no video");
  } else if (e.outputs.video) {
    if (writeVideo(e, ch, final_tick, o.out_dir + "/video.avi", gaps) == 0)
      out.notes.push_back("the video has no frame");
    out.files.push_back("video.avi");
  }
  if (invalid_commands) out.notes.push_back("invalid inputs gave zero-velocity commands");
  if (ch.dropped > 0) {
    out.notes.push_back(describe(ch.dropped, " events of the run's log did not decode"));
  }
  runner::writePlots(e, o, out);
  // A feed-forward run has no convergence to judge: it is done when its path is.
  out.ok =
      (e.controller.law == LawKind::kFeedForward || out.summary.converged) && !invalid_commands;
  return out;
}

runner::RunOutcome reportFromLog(const std::string& log, const ExperimentSpec& spec,
                                 const runner::RunOptions& o) {
  const RunChannels channels = readRunChannels(log);
  return outputsFromChannels(
      spec, channels, o, std::numeric_limits<double>::quiet_NaN(),
      channels.realtime ? LogCompleteness::kGaps : LogCompleteness::kEveryTick);
}

}  // namespace deformservo
