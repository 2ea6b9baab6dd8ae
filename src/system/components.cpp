#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

#include <deformservo/core/check.hpp>
#include <deformservo/estimation/registry.hpp>
#include <deformservo/model/analytic_scenes.hpp>
#include <deformservo/servo/paper_setups.hpp>
#include <deformservo/system/components.hpp>

namespace deformservo {

namespace {

constexpr double kPi = 3.14159265358979323846;

std::int64_t utimeOf(std::int64_t tick, double period) {
  return static_cast<std::int64_t>(std::llround(static_cast<double>(tick) * period * 1e6));
}

/// The TX-60 with a 10 cm gripper on the flange.
ArmKinematics gripperArm() {
  ArmModel m = ArmModel::tx60();
  m.flange_T_tool.translation() = Vec3(0, 0, 0.10);
  return ArmKinematics(m);
}

/// Joint posture with the tool at x_arm (base frame), pointing down.
JointVector startPosture(const ArmKinematics& kin, const Vec3& x_arm) {
  Pose target = Pose::Identity();
  target.linear() = Eigen::AngleAxisd(kPi, Vec3::UnitX()).matrix();
  target.translation() = x_arm;
  JointVector seed;
  seed << 0.2, 0.3, 1.6, 0.0, 1.2, 0.0;
  const IkResult r = solveInverseKinematics(kin, target, seed);
  if (!r.converged) {
    throw std::runtime_error(describe("Sim: the TX-60 cannot reach the start position (",
                                      x_arm.transpose(), ") m, error ", r.position_error, " m"));
  }
  return r.q;
}

bool finiteAll(const Eigen::Ref<const MatX>& m) { return m.allFinite(); }

}  // namespace

// ---------------------------------------------------------------------------------------------
AffineObject::AffineObject(AffineDeformation model) : model_(std::move(model)) {
  model_.validate();
}

AffineObject::AffineObject(AnalyticPlant plant) : model_(plant.model()), plant_(std::move(plant)) {
  model_.validate();
}

void AffineObject::step(const Vec3& x, const Pose&, double, Eigen::Matrix3Xd& r) {
  x_ = x;
  if (r.cols() != markerCount()) r.resize(3, markerCount());
  for (int i = 0; i < markerCount(); ++i) r.col(i) = model_.point(i, x);
}

bool AffineObject::startOracle() {
  if (!plant_) return false;
  Js_oracle_ = plant_->pointJacobian(x_);
  return true;
}

// ---------------------------------------------------------------------------------------------
void SimConfig::validate() const {
  DS_REQUIRE(std::isfinite(period) && period > 0, "SimConfig.period",
             describe("must be positive, got ", period));
  DS_REQUIRE(scene_offset.allFinite(), "SimConfig.scene_offset", "must be finite");
  DS_REQUIRE(hold_ticks >= 1, "SimConfig.hold_ticks", describe("must be >= 1, got ", hold_ticks));
  DS_REQUIRE(std::isfinite(camera_fps) && camera_fps >= 0, "SimConfig.camera_fps",
             describe("must be >= 0, got ", camera_fps));
  DS_REQUIRE(velocity_limits.allFinite() && (velocity_limits.array() > 0).all(),
             "SimConfig.velocity_limits", "must be finite and positive (m/s)");
  DS_REQUIRE(joint_velocity_limits.allFinite() && (joint_velocity_limits.array() > 0).all(),
             "SimConfig.joint_velocity_limits", "must be finite and positive (rad/s)");
  DS_REQUIRE(oracle_every >= 0 && oracle_first >= 0, "SimConfig.oracle_every/oracle_first",
             describe("must be >= 0, got ", oracle_every, " and ", oracle_first));
  render.validate();
}

Sim::Sim(std::unique_ptr<DeformableObject> object, const PerspectiveCamera& camera,
         const PinholeCamera& image_camera, const Vec3& x0, SimConfig config)
    : object_(std::move(object)),
      camera_(camera),
      image_camera_(image_camera),
      config_(std::move(config)),
      x_(x0) {
  DS_REQUIRE(object_ != nullptr, "Sim", "needs a deformable object");
  DS_REQUIRE(x0.allFinite(), "Sim", "x0 must be finite");
  config_.validate();
  oracles_ = OracleSchedule(config_.oracle_every);
  v_limiter_.emplace(config_.velocity_limits);
  omega_limiter_.emplace(config_.joint_velocity_limits);
  xdot_.setZero();
  if (config_.arm == ArmKind::kTx60) {
    const ArmKinematics kin = config_.kinematics ? *config_.kinematics : gripperArm();
    arm_.emplace(kin, startPosture(kin, x0 + config_.scene_offset));
    x_ = arm_->x() - config_.scene_offset;
  }
  const int k = object_->markerCount();
  truth_.r.resize(3, k);
  truth_.s.resize(2 * k);
  truth_.visible.assign(static_cast<std::size_t>(k), 1);
  points_.resize(static_cast<std::size_t>(k));
  if (config_.render_images) {
    const CameraIntrinsics& K = image_camera_.intrinsics();
    renderer_.emplace(image_camera_, config_.render);
    clock_.emplace(config_.camera_fps > 0 ? config_.camera_fps : 1.0 / config_.period);
    image_.width = K.width;
    image_.height = K.height;
    image_.data.resize(static_cast<std::size_t>(K.width * K.height));
  }
  observe();
}

void Sim::observe() {
  const std::int64_t utime = utimeOf(tick_, config_.period);
  state_.header.utime = utime;
  state_.tick = tick_;
  state_.x = x_;
  state_.xdot = xdot_;
  Pose tool = Pose::Identity();
  if (arm_) {
    state_.q = arm_->q();
    state_.qdot = arm_->qdot();
    tool = arm_->toolPose();
  } else {
    tool.translation() = x_ + config_.scene_offset;
  }
  state_.ee_position = tool.translation();
  state_.ee_orientation = Eigen::Quaterniond(tool.linear());

  object_->step(x_, tool, tick_ == 0 ? 0.0 : config_.period, truth_.r);
  truth_.header.utime = utime;
  truth_.tick = tick_;
  for (int i = 0; i < truth_.r.cols(); ++i) {
    const Vec3 r = truth_.r.col(i);
    const bool in_front = camera_.depth(r) > 1e-6;
    truth_.visible[static_cast<std::size_t>(i)] = in_front ? 1 : 0;
    // A point behind the camera has no pixel; keep the message finite.
    truth_.s.segment<2>(2 * i) = in_front ? camera_.project(r) : Vec2::Zero();
    points_[static_cast<std::size_t>(i)] = r;
  }

  // At most one oracle comes out per tick, also at the run's last (finishOracle).
  oracle_due_ = false;
  if ((!config_.oracle_after_init || law_started_) && tick_ >= config_.oracle_first &&
      oracles_.startsAt(tick_) && object_->startOracle()) {
    oracles_.started(tick_);
  }
  if (oracles_.dueAt(tick_)) finishOracle();

  image_due_ = false;
  if (renderer_ && clock_->due(static_cast<double>(tick_) * config_.period + 1e-9)) {
    object_->facets(facets_);
    SceneView view;
    view.markers = &points_;
    view.facets = &facets_;
    renderer_->render(view, frame_);
    image_.header.utime = utime;
    image_.tick = tick_;
    image_.capture_utime = utime;
    for (int row = 0; row < frame_.rows; ++row) {
      const std::uint8_t* p = frame_.ptr<std::uint8_t>(row);
      std::copy(p, p + frame_.cols,
                image_.data.begin() + static_cast<std::ptrdiff_t>(row) * frame_.cols);
    }
    image_due_ = true;
  }
}

bool Sim::finishOracle() {
  const std::int64_t tick = oracles_.take();  // no longer pending, also when it throws
  if (tick < 0) return false;
  object_->collectOracle(oracle_.point);
  const std::int64_t utime = utimeOf(tick, config_.period);
  oracle_.header.utime = utime;
  oracle_.tick = tick;
  oracle_.capture_utime = utime;
  oracle_.estimator = "oracle";
  oracle_.deformation.resize(0, kDof);
  oracle_due_ = true;
  return true;
}

void Sim::lawPhase(RunPhase phase) {
  if (!config_.oracle_after_init || law_started_ || phase == RunPhase::kInit) return;
  law_started_ = true;
  config_.oracle_first = tick_ + 1;
}

SimCommandUse Sim::step(const Command* command) {
  SimCommandUse use = SimCommandUse::kStopped;
  const bool usable = command != nullptr && command->v.allFinite() && command->omega.allFinite() &&
                      (!arm_ || command->omega.size() == kArmJoints);
  if (usable && command->tick > last_command_tick_ && command->tick <= tick_) {
    // Eq 2 where the arm moves, whatever the command says; a command on its bound up to
    // rounding (the command process's own limiter) passes unchanged.
    auto beyond = [](const VecX& c, const auto& u) {
      return (u.cwiseAbs().array() / c.array()).maxCoeff() > 1.0 + 1e-9;
    };
    v_hold_ = command->v;
    if (arm_) omega_hold_ = command->omega;
    if (arm_ ? beyond(omega_limiter_->limits(), omega_hold_)
             : beyond(v_limiter_->limits(), v_hold_)) {
      v_limiter_->apply(v_hold_);
      if (arm_) omega_limiter_->apply(omega_hold_);
      ++limited_;
    }
    last_command_tick_ = command->tick;
  }
  if (last_command_tick_ == tick_) {
    use = SimCommandUse::kFresh;
    missed_ = 0;
  } else {
    ++missed_;
    use = last_command_tick_ >= 0 && tick_ - last_command_tick_ <= config_.hold_ticks
              ? SimCommandUse::kHeld
              : SimCommandUse::kStopped;
  }
  const double dt = config_.period;
  if (arm_) {
    const JointVector omega =
        use == SimCommandUse::kStopped ? JointVector::Zero().eval() : omega_hold_;
    arm_->step(omega, dt);
    x_ = arm_->x() - config_.scene_offset;
    xdot_ = arm_->xdot();
  } else {
    const Vec3 v = use == SimCommandUse::kStopped ? Vec3::Zero().eval() : v_hold_;
    x_ += v * dt;  // a kinematically controlled arm tracks v exactly (AnalyticServoPlant)
    xdot_ = v;
  }
  ++tick_;
  observe();
  return use;
}

bool Sim::accepts(const Command& command, std::string* why) const {
  const Eigen::Index g = arm_ ? kArmJoints : 0;
  if (command.omega.size() == g) return true;
  *why = describe("command has ", command.omega.size(), " joint velocities, this arm ", g);
  return false;
}

// ---------------------------------------------------------------------------------------------
Track::Track(TrackerSettings settings)
    : kind_(settings.kind),
      k_(settings.kind == TrackerKind::kKlt ? static_cast<int>(settings.klt.initial_pixels.size())
                                            : settings.markers),
      tracker_(makeTracker(settings)) {
  if (kind_ == TrackerKind::kIdeal && settings.frame_rate > 0) frames_.emplace(settings.frame_rate);
  truth_px_.resize(static_cast<std::size_t>(k_));
  s_last_ = VecX::Zero(2 * k_);
}

bool Track::step(std::int64_t tick, const MarkersTruth* truth, const CameraImage* image,
                 FeaturePoints& out) {
  bool fresh = false;
  if (kind_ == TrackerKind::kIdeal) {
    DS_REQUIRE(truth != nullptr && truth->s.size() == 2 * k_, "Track::step",
               describe("the ideal tracker needs the truth of ", k_, " markers every tick"));
    const double time = static_cast<double>(truth->header.utime) * 1e-6;
    if (!frames_ || frames_->due(time + 1e-9)) {
      for (int i = 0; i < k_; ++i)
        truth_px_[static_cast<std::size_t>(i)] = truth->s.segment<2>(2 * i);
      TrackerFrame f;
      f.time = time;
      f.truth = &truth_px_;
      f.truth_visible = &truth->visible;
      fresh = tracker_->track(f, meas_);
    }
  } else if (image != nullptr) {
    DS_REQUIRE(image->encoding == ImageEncoding::kGray8, "Track::step",
               "the KLT tracker takes GRAY8 images");
    const cv::Mat view(image->height, image->width, CV_8UC1,
                       const_cast<std::uint8_t*>(image->data.data()));
    TrackerFrame f;
    f.time = static_cast<double>(image->capture_utime) * 1e-6;
    f.image = &view;
    fresh = tracker_->track(f, meas_);
  }
  if (fresh) {
    for (int i = 0; i < k_; ++i)
      if (meas_.valid[static_cast<std::size_t>(i)])
        s_last_.segment<2>(2 * i) = meas_.s.segment<2>(2 * i);
    capture_utime_ = static_cast<std::int64_t>(std::llround(meas_.time * 1e6));
    have_ = true;
  }
  if (!have_) return false;
  out.tick = tick;
  out.capture_utime = capture_utime_;
  out.s = s_last_;
  out.valid = meas_.valid;
  return true;
}

bool Track::accepts(const MarkersTruth& truth, std::string* why) const {
  if (truth.s.size() == 2 * k_ && truth.visible.size() == static_cast<std::size_t>(k_)) return true;
  *why = describe("the truth of ", truth.s.size() / 2, " markers, this run has ", k_);
  return false;
}

bool Track::accepts(const CameraImage& image, std::string* why) {
  if (image.encoding != ImageEncoding::kGray8) {
    *why = "not a GRAY8 image";
    return false;
  }
  if (image_width_ == 0) {
    image_width_ = image.width;
    image_height_ = image.height;
  }
  if (image.width == image_width_ && image.height == image_height_) return true;
  *why = describe("a ", image.width, " x ", image.height, " image, this camera's are ",
                  image_width_, " x ", image_height_);
  return false;
}

// ---------------------------------------------------------------------------------------------
Estimate::Estimate(FeatureStack features, EstimateConfig config)
    : Estimate(features, makeEstimator(config.estimator, features.markerCount()), config) {}

Estimate::Estimate(FeatureStack features, std::unique_ptr<PointJacobianEstimator> estimator,
                   EstimateConfig config)
    : features_(std::move(features)),
      config_(std::move(config)),
      estimator_(std::move(estimator)),
      rates_(features_.markerCount(), config_.flow_gamma, config_.sdot_observer),
      y_(features_.dimension()) {
  DS_REQUIRE(estimator_ != nullptr, "Estimate", "needs an estimator");
  DS_REQUIRE(config_.period > 0, "EstimateConfig.period", "must be positive");
}

void Estimate::step(const FeaturePoints& points, const RobotState& state, JacobianEstimate& out) {
  const int k = features_.markerCount();
  DS_REQUIRE(points.s.size() == 2 * k && points.valid.size() == static_cast<std::size_t>(k),
             "Estimate::step", describe("expected the pixels of ", k, " markers"));
  const double dt = config_.period;
  rates_.update(points.s, state.xdot, dt, &points.valid);  // x-dot: the arm's measured one
  estimator_->update({dt, state.x, rates_.xdot(), points.s, rates_.sdot(), &points.valid});
  out.tick = points.tick;
  out.capture_utime = points.capture_utime;
  out.estimator = config_.estimator;
  out.point = estimator_->pointJacobian();
  if (out.deformation.rows() != features_.dimension()) {
    out.deformation.resize(features_.dimension(), kDof);
  }
  features_.evaluate(points.s, out.point, y_, out.deformation);
}

namespace {
bool pointsFit(const FeaturePoints& p, int k, std::string* why) {
  if (p.s.size() == 2 * k && p.valid.size() == static_cast<std::size_t>(k)) return true;
  *why = describe("the pixels of ", p.s.size() / 2, " markers, the features have ", k);
  return false;
}
}  // namespace

bool Estimate::accepts(const FeaturePoints& points, std::string* why) const {
  return pointsFit(points, features_.markerCount(), why);
}

// ---------------------------------------------------------------------------------------------
CommandLaw::CommandLaw(FeatureStack features, VecX y_star, CommandConfig config)
    : features_(std::move(features)), y_star_(std::move(y_star)), config_(std::move(config)) {
  const int h = features_.dimension();
  DS_REQUIRE(y_star_.size() == h, "CommandLaw",
             describe("y* has ", y_star_.size(), " entries, the features have h = ", h));
  DS_REQUIRE(config_.stale_ticks >= 1, "CommandConfig.stale_ticks", "must be >= 1");
  config_.flow.validate(h);
  J_ = DeformationJacobian::Zero(h, kDof);  // sized once: the tick copies into it
  if (config_.law == LawKind::kFeedForward) {
    flow_.emplace(features_, y_star_, config_.feedforward);
  } else if (config_.law == LawKind::kAdaptive) {
    DS_REQUIRE(h == 2, "CommandLaw",
               describe("the adaptive law servoes one pixel (h = 2), got ", h));
    adaptive_.emplace(config_.adaptive_marker, y_star_.head<2>(), config_.adaptive);
  } else {
    FlowServoConfig flow = config_.flow;
    flow.law = config_.law;
    flow_.emplace(features_, y_star_, flow);
  }
  if (config_.arm == ArmKind::kTx60) resolver_.emplace(config_.kinematics, config_.resolver);
  y_ = VecX::Zero(h);
  dy_ = VecX::Zero(h);
  ydot_ = VecX::Zero(h);
  m_ = VecX::Zero(h);
}

bool CommandLaw::accepts(const RobotState& state, std::string* why) const {
  const Eigen::Index g = resolver_ ? kArmJoints : 0;
  if (state.q.size() == g) return true;
  *why = describe("the state of ", state.q.size(), " joints, this arm has ", g);
  return false;
}

bool CommandLaw::accepts(const FeaturePoints& points, std::string* why) const {
  return pointsFit(points, features_.markerCount(), why);
}

bool CommandLaw::accepts(const JacobianEstimate& jacobian, std::string* why) const {
  const Eigen::Index rows = 2 * features_.markerCount();
  if (jacobian.point.rows() == rows && jacobian.point.cols() == kDof) return true;
  *why = describe("a ", jacobian.point.rows(), " x ", jacobian.point.cols(),
                  " point Jacobian, expected ", rows, " x ", kDof);
  return false;
}

void CommandLaw::zero(std::int64_t tick, CommandStatus status, Command& out) {
  out.tick = tick;
  out.v.setZero();
  out.v_saturated.fill(false);
  const Eigen::Index g = resolver_ ? kArmJoints : 0;
  if (out.omega.size() != g) out.omega.resize(g);
  out.omega.setZero();
  out.omega_saturated.assign(static_cast<std::size_t>(g), 0);
  out.status = status;
}

long CommandLaw::explorationTicks() const { return flow_ ? flow_->explorationTicks() : 0; }

void CommandLaw::stale(std::int64_t tick, Command& out) {
  zero(tick, CommandStatus::kStaleInput, out);
}

CommandStatus CommandLaw::step(std::int64_t tick, const RobotState* state,
                               const FeaturePoints* points, const JacobianEstimate* jacobian,
                               Command& out, DeformationState& deformation) {
  if (state == nullptr || points == nullptr || jacobian == nullptr) {
    stale(tick, out);
    return out.status;
  }
  const std::int64_t oldest = std::min({state->tick, points->tick, jacobian->tick});
  if (tick - oldest > config_.stale_ticks) {
    stale(tick, out);
    return out.status;
  }
  const int k = features_.markerCount();
  const bool sizes = points->s.size() == 2 * k && jacobian->point.rows() == 2 * k &&
                     jacobian->point.cols() == kDof &&
                     (!resolver_ || state->q.size() == kArmJoints);
  if (!sizes || !points->s.allFinite() || !finiteAll(jacobian->point) || !state->x.allFinite() ||
      !state->xdot.allFinite()) {
    zero(tick, CommandStatus::kInvalidInput, out);
    return out.status;
  }
  if (!have_hold_) {
    R_hold_ = state->ee_orientation.toRotationMatrix();
    have_hold_ = true;
  }
  Vec3 v = Vec3::Zero();
  bool saturated = false, non_finite = false;
  // Either stepper's outputs of the tick (the same accessors), for COMMAND and DEFORMATION.
  auto take = [&](const auto& stepper, bool final, ServoPhase phase) {
    v = stepper.velocity();  // after eq 2
    y_ = stepper.y();
    dy_ = stepper.error();
    ydot_ = stepper.flow();
    m_ = stepper.modelFlow();
    J_ = stepper.jacobian();
    phase_ = final ? RunPhase::kFinal
                   : (phase == ServoPhase::kServo ? RunPhase::kServo : RunPhase::kInit);
    if (phase == ServoPhase::kServo) error_norm_ = dy_.norm();
  };
  if (adaptive_) {
    const AdaptiveTick& a = adaptive_->step(state->x, points->s, points->valid);
    take(*adaptive_, a.final, a.phase);
    saturated = a.saturated;
    if (a.final && adaptive_->result().converged && !converged_) {
      converged_ = true;
      converged_ticks_ = adaptive_->result().ticks;
    }
  } else {
    flow_->measure(points->s, state->xdot, &points->valid);
    const FlowStep& st = flow_->step(static_cast<long>(tick), points->s, jacobian->point);
    take(*flow_, st.final, st.phase);
    saturated = st.saturated;
    if (st.converged && !converged_) {
      converged_ = true;
      converged_ticks_ = st.index;
    }
    non_finite = st.non_finite;
  }
  deformation.tick = tick;
  deformation.y = y_;
  deformation.y_desired = y_star_;
  deformation.dy = dy_;
  deformation.m = m_;
  deformation.ydot = ydot_;
  deformation.phase = phase_;
  deformation.J = J_;
  if (non_finite || !v.allFinite()) {  // the steppers zero a non-finite law output
    non_finite_ = true;
    zero(tick, CommandStatus::kInvalidInput, out);
    return out.status;
  }
  out.tick = tick;
  out.v = v;
  for (int i = 0; i < kDof; ++i) {
    const double c = config_.flow.velocity_limits(i);
    out.v_saturated[static_cast<std::size_t>(i)] = saturated && std::abs(v(i)) >= c * (1.0 - 1e-12);
  }
  if (resolver_) {
    const JointVector q = state->q;
    const ResolveReport rep = resolver_->resolveTranslation(q, v, R_hold_, omega_);
    if (rep.non_finite || !omega_.allFinite()) {
      non_finite_ = true;
      zero(tick, CommandStatus::kInvalidInput, out);
      return out.status;
    }
    if (out.omega.size() != kArmJoints) out.omega.resize(kArmJoints);
    out.omega = omega_;
    out.omega_saturated.resize(kArmJoints);
    const JointVector& c = resolver_->config().joint_velocity_limits;
    for (int j = 0; j < kArmJoints; ++j) {
      out.omega_saturated[static_cast<std::size_t>(j)] =
          rep.saturated && std::abs(omega_(j)) >= c(j) * (1.0 - 1e-9) ? 1 : 0;
    }
  } else {
    if (out.omega.size() != 0) out.omega.resize(0);
    out.omega_saturated.clear();
  }
  out.status = CommandStatus::kOk;
  return out.status;
}

// ---------------------------------------------------------------------------------------------
FlowServoConfig flowConfigFor(const SystemConfig& config) {
  const AnalyticScene scene = makeAnalyticScene(config.scene);
  FlowServoConfig f = paperFlowConfig(
      scene.features, config.law == "static" ? LawKind::kStatic : LawKind::kDynamic);
  f.dt = config.period;
  f.duration = config.duration;
  return f;
}

long runTicks(const SystemConfig& config) {
  const FlowServoConfig f = flowConfigFor(config);
  const ExplorationMotion explore(f.v_slow, f.init_period, f.dt);
  return explore.ticks() + static_cast<long>(std::llround(f.duration / f.dt)) + 1;
}

std::unique_ptr<Sim> makeSim(const SystemConfig& config) {
  config.validate();
  const AnalyticScene scene = makeAnalyticScene(config.scene);
  SimConfig sc;
  sc.period = config.period;
  sc.arm = config.arm;
  sc.hold_ticks = config.hold_ticks;
  sc.velocity_limits = flowConfigFor(config).velocity_limits;  // as makeCommandLaw's
  sc.joint_velocity_limits = ResolverConfig{}.joint_velocity_limits;
  sc.render_images = config.tracker == "klt";
  sc.camera_fps = config.camera_fps;
  sc.render.background_level = 190;  // markers on the object, which fills the view
  sc.render.noise_std = 2.0;
  sc.render.noise_seed = config.seed;
  return std::make_unique<Sim>(std::make_unique<AffineObject>(scene.plant.model()),
                               scene.plant.camera(), pinholeCamera(scene.rig), scene.x0, sc);
}

std::unique_ptr<Track> makeTrack(const SystemConfig& config) {
  config.validate();
  const AnalyticScene scene = makeAnalyticScene(config.scene);
  TrackerSettings ts;
  ts.kind = trackerKindFromString(config.tracker);
  ts.markers = scene.plant.markerCount();
  ts.ideal.noise_std = config.pixel_noise;
  ts.ideal.seed = config.seed;
  const VecX s0 = scene.plant.pixels(scene.x0);
  for (int i = 0; i < scene.plant.markerCount(); ++i)
    ts.klt.initial_pixels.emplace_back(s0(2 * i), s0(2 * i + 1));
  return std::make_unique<Track>(ts);
}

std::unique_ptr<Estimate> makeEstimate(const SystemConfig& config) {
  config.validate();
  const AnalyticScene scene = makeAnalyticScene(config.scene);
  const FlowServoConfig f = flowConfigFor(config);
  EstimateConfig ec;
  ec.estimator = config.estimator;
  ec.period = config.period;
  ec.flow_gamma = f.flow_gamma;
  ec.sdot_observer = f.sdot_observer;
  return std::make_unique<Estimate>(scene.features, ec);
}

std::unique_ptr<CommandLaw> makeCommandLaw(const SystemConfig& config) {
  config.validate();
  const AnalyticScene scene = makeAnalyticScene(config.scene);
  CommandConfig cc;
  cc.flow = flowConfigFor(config);
  cc.law = cc.flow.law;
  cc.stale_ticks = config.stale_ticks;
  cc.arm = config.arm;
  cc.kinematics = gripperArm();
  return std::make_unique<CommandLaw>(scene.features, scene.y_star, cc);
}

// ---------------------------------------------------------------------------------------------
CommandStatus ComponentLoop::compute() {
  const std::int64_t t = sim->tick();
  const RobotState& state = sim->state();
  const std::int64_t utime = state.header.utime;
  have_points = track->step(t, &sim->truth(), sim->image(), points);
  points.header.utime = utime;
  if (have_points) {
    estimate->step(points, state, jacobian);
    jacobian.header.utime = utime;
  }
  status = law->step(t, &state, pointsOrNull(), jacobianOrNull(), command, deformation);
  command.header.utime = utime;
  deformation.header.utime = utime;
  return status;
}

ComponentLoop makeLoop(const SystemConfig& config) {
  // Braced initialisation: built in this order.
  return ComponentLoop{makeSim(config), makeTrack(config), makeEstimate(config),
                       makeCommandLaw(config)};
}

}  // namespace deformservo
