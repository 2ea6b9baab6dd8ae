#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/Eigenvalues>

#include <deformservo/core/check.hpp>
#include <deformservo/model/parameters.hpp>
#include <deformservo/servo/loops.hpp>

namespace deformservo {

namespace {
constexpr double kTwoPi = 6.28318530717958647692;

long tickCount(double duration, double dt) {
  return static_cast<long>(std::llround(duration / dt));
}

// Error bookkeeping of one servo tick; true once ||dy|| < small_val (Algorithm 1 step 10,
// Algorithm 2 step 8).
bool reachedTarget(ServoResult& r, long tick, double t, const VecX& dy, double small_val) {
  if (tick == 0) r.initial_error = dy;
  r.final_error = dy;
  r.final_error_norm = dy.norm();
  r.settle_time = t;
  r.converged = r.final_error_norm < small_val;
  return r.converged;
}

// A marker the plant did not see (valid = 0, or a non-finite pixel) keeps its last seen pixel
// and is flagged invalid, so that neither the flow filter nor the features see a NaN; before it
// was ever seen it stays NaN and the commands built on it are zeroed downstream.
void holdLostMarkers(VecX& s, MarkerMask& valid, VecX& held) {
  const auto k = static_cast<int>(held.size() / 2);
  if (valid.size() != static_cast<std::size_t>(k)) valid.assign(static_cast<std::size_t>(k), 1);
  for (int i = 0; i < k; ++i) {
    auto si = s.segment<2>(2 * i);
    auto hi = held.segment<2>(2 * i);
    if (valid[static_cast<std::size_t>(i)] != 0 && si.allFinite()) {
      hi = si;
    } else {
      valid[static_cast<std::size_t>(i)] = 0;
      si = hi;
    }
  }
}

}  // namespace

const char* toString(LawKind law) {
  switch (law) {
    case LawKind::kDynamic:
      return "dynamic";
    case LawKind::kStatic:
      return "static";
    case LawKind::kAdaptive:
      return "adaptive";
    case LawKind::kFeedForward:
      return "feedforward";
  }
  return "?";
}

ExplorationMotion::ExplorationMotion(const Vec3& v_slow, double period, double dt)
    : v_slow_(v_slow), n_(period > 0 ? std::max(1L, tickCount(kDof * period, dt)) : 0) {
  DS_REQUIRE(v_slow.allFinite() && (v_slow.array() >= 0).all(), "ExplorationMotion",
             "v_slow must be finite and non-negative");
  DS_REQUIRE(period >= 0 && dt > 0, "ExplorationMotion", "needs period >= 0 and dt > 0");
}

Vec3 ExplorationMotion::velocity(long i) const {
  Vec3 v = Vec3::Zero();
  if (i < 0 || i >= n_) return v;
  const double phase = kTwoPi * (static_cast<double>(i) + 0.5) / static_cast<double>(n_);
  for (int axis = 0; axis < kDof; ++axis) v(axis) = v_slow_(axis) * std::sin((axis + 1) * phase);
  return v;
}

const char* toString(ReexcitationConfig::Shape shape) {
  return shape == ReexcitationConfig::Shape::kExploration ? "explore" : "weak";
}

const char* toString(ReexcitationConfig::Trigger trigger) {
  return trigger == ReexcitationConfig::Trigger::kExcitation ? "excitation" : "damped";
}

void ReexcitationConfig::validate() const {
  DS_REQUIRE(std::isfinite(after) && after >= 0, "ReexcitationConfig.after",
             describe("must be >= 0 s (0 = off), got ", after));
  DS_REQUIRE(std::isfinite(speed) && speed > 0, "ReexcitationConfig.speed",
             describe("must be positive (m/s), got ", speed));
  DS_REQUIRE(std::isfinite(period) && period > 0, "ReexcitationConfig.period",
             describe("must be positive (s), got ", period));
  DS_REQUIRE(std::isfinite(window) && window > 0, "ReexcitationConfig.window",
             describe("must be positive (s), got ", window));
  DS_REQUIRE(std::isfinite(min_excitation) && min_excitation > 0 && min_excitation <= 1,
             "ReexcitationConfig.min_excitation",
             describe("must lie in (0, 1], got ", min_excitation));
}

void FlowServoConfig::validate(int h) const {
  DS_REQUIRE(dt > 0 && std::isfinite(dt), "FlowServoConfig.dt",
             describe("must be positive, got ", dt));
  DS_REQUIRE(duration > 0, "FlowServoConfig.duration",
             describe("must be positive, got ", duration));
  DS_REQUIRE(small_val > 0, "FlowServoConfig.small_val",
             describe("must be positive, got ", small_val));
  DS_REQUIRE(init_period >= 0, "FlowServoConfig.init_period", "must be >= 0");
  DS_REQUIRE(v_slow.allFinite() && (v_slow.array() >= 0).all(), "FlowServoConfig.v_slow",
             "must be finite and non-negative");
  DS_REQUIRE(flow_gamma > 0, "FlowServoConfig.flow_gamma", "must be positive");
  sdot_observer.validate();
  DS_REQUIRE(law == LawKind::kDynamic || law == LawKind::kStatic, "FlowServoConfig.law",
             describe("Algorithm 1 runs the dynamic or the static law, got ", toString(law)));
  if (law == LawKind::kDynamic) {
    dynamic.validate(h);
  } else {
    stat.validate();
  }
  reexcite.validate();
  VelocityLimiter check(velocity_limits, saturation);
  (void)check;
}

FlowServoLoop::FlowServoLoop(FeatureStack features, VecX y_star, PointJacobianEstimator& estimator,
                             FlowServoConfig config)
    : features_(std::move(features)),
      y_star_(std::move(y_star)),
      estimator_(estimator),
      config_(std::move(config)) {
  DS_REQUIRE(y_star_.size() == features_.dimension(), "FlowServoLoop",
             describe("y* has ", y_star_.size(),
                      " entries, the features have h = ", features_.dimension()));
  DS_REQUIRE(estimator_.markerCount() == features_.markerCount(), "FlowServoLoop",
             describe("estimator has ", estimator_.markerCount(), " markers, features ",
                      features_.markerCount()));
  config_.validate(features_.dimension());
}

namespace {

/// Algorithm 1 on a plant: measure, hold lost markers, the stepper's rates, the estimator
/// (x-dot: the previous command, section 4.4), the stepper's decision, the command.
ServoResult driveFlow(FlowServoStepper& stepper, PointJacobianEstimator& estimator,
                      ServoPlant& plant, const TickObserver& observer) {
  const int k = plant.markerCount();
  const double dt = stepper.dt();
  Vec3 x = Vec3::Zero(), v_prev = Vec3::Zero();
  VecX s = VecX::Zero(2 * k);
  VecX held = VecX::Constant(2 * k, std::numeric_limits<double>::quiet_NaN());
  MarkerMask valid(static_cast<std::size_t>(k), 1);
  for (long tick = 0;; ++tick) {
    plant.measure(x, s, valid);
    holdLostMarkers(s, valid, held);
    stepper.measure(s, v_prev, &valid);
    const FlowRates& r = stepper.rates();
    estimator.update({dt, x, r.xdot(), s, r.sdot(), &valid});
    const FlowStep& st = stepper.step(tick, s, estimator.pointJacobian());
    if (st.final) break;
    const Vec3& v = stepper.velocity();
    plant.command(v, dt);
    v_prev = v;
    if (observer) {
      observer({st.t, st.phase, x, v, s, stepper.y(), stepper.error(), stepper.flow(),
                stepper.modelFlow(), stepper.jacobian(), st.saturated, st.rank_deficient});
    }
  }
  return stepper.result();
}

}  // namespace

ServoResult FlowServoLoop::run(ServoPlant& plant, const TickObserver& observer) {
  const int k = features_.markerCount();
  DS_REQUIRE(plant.markerCount() == k, "FlowServoLoop::run",
             describe("plant has ", plant.markerCount(), " markers, features expect ", k));
  FlowServoStepper stepper(features_, y_star_, config_);
  return driveFlow(stepper, estimator_, plant, observer);
}

void FeedForwardConfig::validate() const {
  DS_REQUIRE(dt > 0 && std::isfinite(dt), "FeedForwardConfig.dt",
             describe("must be > 0, got ", dt));
  DS_REQUIRE(duration > 0 && std::isfinite(duration), "FeedForwardConfig.duration", "must be > 0");
  DS_REQUIRE(flow_gamma > 0, "FeedForwardConfig.flow_gamma", "must be > 0");
  sdot_observer.validate();
  DS_REQUIRE(amplitude.allFinite() && (amplitude.array() >= 0).all(), "FeedForwardConfig.amplitude",
             "must be finite and >= 0");
  DS_REQUIRE(period.allFinite() && (period.array() > 0).all(), "FeedForwardConfig.period",
             "must be > 0");
  VelocityLimiter check(velocity_limits, saturation);
  (void)check;
  ExplorationMotion explore(v_slow, init_period, dt);
  (void)explore;
}

FeedForwardPath::FeedForwardPath(const FeedForwardConfig& config)
    : explore_(config.v_slow, config.init_period, config.dt),
      dt_(config.dt),
      n_(tickCount(config.duration, config.dt)),
      amplitude_(config.amplitude),
      w_(kTwoPi * config.period.cwiseInverse()) {
  config.validate();
}

Vec3 FeedForwardPath::velocity(long tick) const {
  if (tick < explore_.ticks()) return explore_.velocity(tick);
  const long i = tick - explore_.ticks();
  if (i >= n_) return Vec3::Zero();
  const double t = static_cast<double>(i) * dt_;
  // The exact increment of the path over this tick.
  const Vec3 a = (w_ * t).array().sin().matrix();
  const Vec3 b = (w_ * (t + dt_)).array().sin().matrix();
  return amplitude_.cwiseProduct(b - a) / dt_;
}

FeedForwardLoop::FeedForwardLoop(FeatureStack features, VecX y_star,
                                 PointJacobianEstimator& estimator, FeedForwardConfig config)
    : features_(std::move(features)),
      y_star_(std::move(y_star)),
      estimator_(estimator),
      config_(std::move(config)) {
  DS_REQUIRE(
      y_star_.size() == features_.dimension(), "FeedForwardLoop",
      describe("y_star has ", y_star_.size(), " entries, the features ", features_.dimension()));
  config_.validate();
}

ServoResult FeedForwardLoop::run(ServoPlant& plant, const TickObserver& observer) {
  const int k = features_.markerCount();
  DS_REQUIRE(plant.markerCount() == k, "FeedForwardLoop::run",
             describe("plant has ", plant.markerCount(), " markers, features expect ", k));
  // The same tick as FlowServoLoop's, so that m and ydot compare across the two.
  FlowServoStepper stepper(features_, y_star_, config_);
  return driveFlow(stepper, estimator_, plant, observer);
}

// ---------------------------------------------------------------------------------------------
FlowRates::FlowRates(int k, double flow_gamma, const RateObserverConfig& sdot_observer)
    : sdiff_(2 * k, flow_gamma, sdot_observer),
      s_gaps_(VecX::Zero(2 * k)),
      xdot_filter_(kDof, flow_gamma) {}

void FlowRates::update(const VecX& s, const Vec3& xdot_in, double dt, const MarkerMask* valid) {
  DS_REQUIRE(s.size() == s_gaps_.size(), "FlowRates::update",
             describe("s has ", s.size(), " entries, expected ", s_gaps_.size()));
  DS_REQUIRE(
      valid == nullptr || valid->empty() || 2 * valid->size() == static_cast<std::size_t>(s.size()),
      "FlowRates::update", describe("the valid mask needs k = ", s.size() / 2, " entries"));
  s_gaps_ = s;
  for (Eigen::Index i = 0; 2 * i < s.size(); ++i) {
    if (!markerValid(valid, static_cast<int>(i))) {
      s_gaps_.segment<2>(2 * i).setConstant(std::numeric_limits<double>::quiet_NaN());
    }
  }
  sdiff_.update(s_gaps_, dt);
  xdot_ = xdot_filter_.update(xdot_in, dt);
}

FlowServoStepper::FlowServoStepper(FeatureStack features, VecX y_star, double dt, double flow_gamma,
                                   const RateObserverConfig& sdot_observer, const Vec3& limits,
                                   SaturationMode saturation, const ExplorationMotion& explore)
    : features_(std::move(features)),
      y_star_(std::move(y_star)),
      dt_(dt),
      rates_(features_.markerCount(), flow_gamma, sdot_observer),
      limiter_(limits, saturation),
      explore_(explore),
      y_(VecX::Zero(features_.dimension())),
      dy_(VecX::Zero(features_.dimension())),
      ydot_(VecX::Zero(features_.dimension())),
      m_(VecX::Zero(features_.dimension())),
      J_(DeformationJacobian::Zero(features_.dimension(), kDof)) {
  DS_REQUIRE(y_star_.size() == features_.dimension(), "FlowServoStepper",
             describe("y* has ", y_star_.size(),
                      " entries, the features have h = ", features_.dimension()));
}

FlowServoStepper::FlowServoStepper(FeatureStack features, VecX y_star,
                                   const FlowServoConfig& config)
    : FlowServoStepper(std::move(features), std::move(y_star), config.dt, config.flow_gamma,
                       config.sdot_observer, config.velocity_limits, config.saturation,
                       ExplorationMotion(config.v_slow, config.init_period, config.dt)) {
  const int h = features_.dimension();
  config.validate(h);
  small_val_ = config.small_val;
  max_servo_ = tickCount(config.duration, config.dt);
  if (config.law == LawKind::kDynamic) {
    dynamic_.emplace(h, config.dynamic);
  } else {
    static_.emplace(h, config.stat);
  }
  reexcite_ = config.reexcite;
  if (reexcite_.enabled()) {
    reexcite_after_ = std::max(1L, tickCount(reexcite_.after, dt_));
    if (reexcite_.shape == ReexcitationConfig::Shape::kExploration) {
      burst_explore_.emplace(Vec3::Constant(reexcite_.speed), reexcite_.period, dt_);
      burst_ticks_ = burst_explore_->ticks();
    } else {
      burst_ticks_ = std::max(1L, tickCount(reexcite_.period, dt_));
    }
  }
}

Vec3 FlowServoStepper::reexcitation(const PseudoInverseReport& pinv, bool converged) {
  if (reexcite_after_ == 0) return Vec3::Zero();
  if (burst_tick_ < 0) {
    bool poor = pinv.rank_deficient;
    Vec3 weak = pinv.weak_direction;
    if (reexcite_.trigger == ReexcitationConfig::Trigger::kExcitation) {
      Eigen::SelfAdjointEigenSolver<Mat3> es;  // fixed size: no allocation
      es.computeDirect(excitation_);
      poor =
          es.eigenvalues()(0) < reexcite_.min_excitation * 0.5 * reexcite_.speed * reexcite_.speed;
      weak = es.eigenvectors().col(0);
    }
    poor_run_ = poor && !converged ? poor_run_ + 1 : 0;
    if (poor_run_ <= reexcite_after_) return Vec3::Zero();  // this tick follows `after` s of them
    burst_tick_ = 0;
    burst_direction_ = weak;  // held: the estimate moves during the burst
    ++result_.reexcitations;
  }
  const long i = burst_tick_;
  Vec3 v;
  if (burst_explore_) {
    v = burst_explore_->velocity(i);
  } else {
    const double phase =
        kTwoPi * (static_cast<double>(i) + 0.5) / static_cast<double>(burst_ticks_);
    v = reexcite_.speed * std::sin(phase) * burst_direction_;
  }
  if (++burst_tick_ >= burst_ticks_) {  // x is back where the burst began, up to the law's motion
    burst_tick_ = -1;
    poor_run_ = 0;
  }
  return v;
}

FlowServoStepper::FlowServoStepper(FeatureStack features, VecX y_star,
                                   const FeedForwardConfig& config)
    : FlowServoStepper(std::move(features), std::move(y_star), config.dt, config.flow_gamma,
                       config.sdot_observer, config.velocity_limits, config.saturation,
                       ExplorationMotion(config.v_slow, config.init_period, config.dt)) {
  config.validate();
  path_.emplace(config);
  max_servo_ = path_->ticks() - path_->explorationTicks();
}

const FlowStep& FlowServoStepper::step(long tick, const VecX& s, const PointJacobian& Js) {
  features_.evaluate(s, Js, y_, J_);
  features_.error(y_, y_star_, dy_);
  features_.flow(s, rates_.sdot(), ydot_);
  m_.noalias() = J_.lazyProduct(rates_.xdot());  // eq 71
  FlowStep& st = step_;
  const long n0 = explore_.ticks();
  st.final = st.converged = st.rank_deficient = st.reexciting = false;
  if (tick < n0) {  // step 1
    st.phase = ServoPhase::kInitialisation;
    st.index = tick;
    v_ = path_ ? path_->velocity(tick) : explore_.velocity(tick);
  } else {
    st.phase = ServoPhase::kServo;
    st.index = tick - n0;
  }
  st.t = static_cast<double>(st.index) * dt_;
  if (st.phase == ServoPhase::kServo) {
    // The result is the run's up to its first convergence (where FlowServoLoop stops); the
    // path never converges.
    const double small_val = path_ ? 0.0 : small_val_;
    st.converged = result_.converged ? dy_.norm() < small_val
                                     : reachedTarget(result_, st.index, st.t, dy_, small_val);
    if (path_) {
      v_ = path_->velocity(tick);  // section 6.6: no feedback
    } else {
      const ControlOutput o = dynamic_ ? dynamic_->step(dy_, J_, dt_) : static_->step(dy_, J_);
      v_ = o.v;
      st.rank_deficient = o.pinv.rank_deficient;
      if (reexcite_after_ > 0) {  // off: v is the law's, bit for bit
        const Vec3 burst = reexcitation(o.pinv, st.converged);
        st.reexciting = burst_tick_ >= 0 || burst.squaredNorm() > 0;
        v_ += burst;
      }
    }
    st.final = st.converged || st.index >= max_servo_;
  }
  const VelocityLimiter::Result lim = limiter_.apply(v_);  // eq 2
  st.saturated = lim.saturated;
  st.non_finite = lim.non_finite;
  // v_ is finite here: the limiter zeroes a non-finite command.
  if (reexcite_after_ > 0 && reexcite_.trigger == ReexcitationConfig::Trigger::kExcitation) {
    const double a = std::min(1.0, dt_ / reexcite_.window);  // the motion the estimator sees
    excitation_ = (1.0 - a) * excitation_ + a * (v_ * v_.transpose());
  }
  if (!st.final) {
    if (st.phase == ServoPhase::kInitialisation) {
      ++result_.init_ticks;
    } else if (!result_.converged) {
      ++result_.ticks;
      result_.max_speed = std::max(result_.max_speed, v_.norm());
    }
    if (st.non_finite) result_.non_finite_command = true;
  }
  return st;
}

void AdaptiveServoConfig::validate() const {
  DS_REQUIRE(dt > 0 && std::isfinite(dt), "AdaptiveServoConfig.dt",
             describe("must be positive, got ", dt));
  DS_REQUIRE(duration > 0, "AdaptiveServoConfig.duration", "must be positive");
  DS_REQUIRE(small_val > 0, "AdaptiveServoConfig.small_val", "must be positive");
  DS_REQUIRE(
      sample_offsets.size() >= 6, "AdaptiveServoConfig.sample_offsets",
      describe("needs P >= 6 offline samples (Assumption 5.1), got ", sample_offsets.size()));
  DS_REQUIRE(approach_gain > 0 && approach_tolerance > 0 && approach_timeout > 0,
             "AdaptiveServoConfig.approach", "gain, tolerance and timeout must be positive");
  DS_REQUIRE(waypoints >= 1, "AdaptiveServoConfig.waypoints",
             describe("must be >= 1, got ", waypoints));
  controller.validate();
  VelocityLimiter check(velocity_limits, saturation);
  (void)check;
}

AdaptiveServoLoop::AdaptiveServoLoop(int marker, Vec2 s_star, AdaptiveServoConfig config)
    : marker_(marker), s_star_(std::move(s_star)), config_(std::move(config)) {
  AdaptiveServoStepper check(marker_, s_star_, config_);  // validates marker, s* and config
  (void)check;
}

AdaptiveServoStepper::AdaptiveServoStepper(int marker, Vec2 s_star, AdaptiveServoConfig config)
    : marker_(marker),
      s_star_(std::move(s_star)),
      config_(std::move(config)),
      limiter_(config_.velocity_limits, config_.saturation),
      ydiff_(2, 30.0),
      y_(VecX::Zero(2)),
      dy_(VecX::Zero(2)),
      m_(VecX::Zero(2)),
      J_(DeformationJacobian::Zero(2, kDof)) {
  DS_REQUIRE(marker >= 0, "AdaptiveServoLoop", describe("marker id must be >= 0, got ", marker));
  DS_REQUIRE(s_star_.allFinite(), "AdaptiveServoLoop", "target s* must be finite");
  config_.validate();
  max_approach_ = tickCount(config_.approach_timeout, config_.dt);
  max_servo_ = tickCount(config_.duration, config_.dt);
  samples_.reserve(config_.sample_offsets.size());
}

void AdaptiveServoStepper::sense(const VecX& s) {
  y_ = s.segment<2>(2 * marker_);
  dy_ = y_ - s_star_;
  ydiff_.update(y_, config_.dt);
}

bool AdaptiveServoStepper::servoEnds(double t) {
  tick_.phase = ServoPhase::kServo;
  tick_.t = t;
  tick_.saturated = false;
  tick_.final = false;
  const long i = servo_tick_;
  if (reachedTarget(result_, i, t, dy_, config_.small_val) || i == max_servo_) {
    v_.setZero();
    tick_.final = true;
    stage_ = Stage::kDone;
    return true;
  }
  return false;
}

void AdaptiveServoStepper::limit() {
  const auto lim = limiter_.apply(v_);
  if (lim.non_finite) result_.non_finite_command = true;
  tick_.saturated = lim.saturated;
  m_.noalias() = J_.lazyProduct(v_);
}

void AdaptiveServoStepper::startSampling(const Vec3& x) {
  x0_ = x;
  samples_.clear();
  sample_ = 0;
  approach_ticks_ = 0;
  stage_ = Stage::kSampling;
}

Vec2 AdaptiveServoStepper::waypointAt(int segment) const {
  return s_begin_ + (static_cast<double>(segment) / config_.waypoints) * (s_star_ - s_begin_);
}

void AdaptiveServoStepper::servoCommand() {
  limit();
  result_.max_speed = std::max(result_.max_speed, v_.norm());
  ++result_.ticks;
  ++servo_tick_;
}

const AdaptiveTick& AdaptiveServoStepper::step(const Vec3& x, const VecX& s,
                                               const MarkerMask& valid) {
  DS_REQUIRE(s.size() >= 2 * (marker_ + 1), "AdaptiveServoLoop::run",
             describe("marker ", marker_, " but the plant has ", s.size() / 2, " markers"));
  const double dt = config_.dt;
  v_.setZero();
  if (stage_ == Stage::kDone) return tick_;
  sense(s);
  if (stage_ == Stage::kStart) {
    // Algorithm 2 step 1: collect the P offline samples around x(0), then return to x(0).
    startSampling(x);
    sense(s);  // each approach starts with its own measurement (same x, same s)
  }
  if (stage_ == Stage::kServo && segment_ < config_.waypoints && markerValid(&valid, marker_) &&
      (y_ - waypoint_).norm() < config_.small_val) {
    // A waypoint of the partition: step 1 again around here, then on to the next one.
    waypoint_ = waypointAt(++segment_);
    startSampling(x);
    resampling_ = true;
  }
  while (stage_ == Stage::kSampling || stage_ == Stage::kReturning) {
    const bool sampling = stage_ == Stage::kSampling;
    const Vec3 target = sampling ? Vec3(x0_ + config_.sample_offsets[sample_]) : x0_;
    // A waypoint's sample waits where it is for a lost marker (the timeout abandons it).
    const bool seen = !resampling_ || !sampling || markerValid(&valid, marker_);
    if ((target - x).norm() < config_.approach_tolerance && seen) {
      const bool again = resampling_;
      if (sampling) {
        if (!markerValid(&valid, marker_)) {
          throw std::runtime_error(describe("AdaptiveServoLoop: marker ", marker_,
                                            " not visible at offline sample ", sample_));
        }
        samples_.push_back({x, y_});
        if (++sample_ == config_.sample_offsets.size()) stage_ = Stage::kReturning;
      } else {
        if (!controller_) {
          controller_.emplace(samples_, config_.controller);  // step 2: theta-hat(0) = i
          s_begin_ = y_;
          segment_ = 1;
          waypoint_ = waypointAt(1);
          // Steps shorter than twice small_val would each end as soon as they begin.
          if ((s_star_ - s_begin_).norm() < 2.0 * config_.small_val * config_.waypoints)
            segment_ = config_.waypoints;
        } else if (!controller_->setSamples(samples_)) {  // a waypoint's: theta-hat goes on
          samples_ = controller_->samples();  // degenerate: the model keeps the last ones
        }
        resampling_ = false;
        stage_ = Stage::kServo;
      }
      approach_ticks_ = 0;
      // Step 1's approaches each start with their own measurement (same x, same s); a
      // waypoint's keep the servo's flow filter to one update a tick.
      if (!again) sense(s);
      continue;
    }
    if (approach_ticks_ == max_approach_) {
      if (resampling_) {
        // A waypoint's samples are an improvement, not a precondition: the servo goes on with
        // the model it has (or the new samples, if only the return timed out) rather than end.
        if (sampling || !controller_->setSamples(samples_)) samples_ = controller_->samples();
        resampling_ = false;
        stage_ = Stage::kServo;
        approach_ticks_ = 0;
        continue;
      }
      throw std::runtime_error(describe(
          "AdaptiveServoLoop: could not reach ", sampling ? "offline sample" : "start position",
          " ", sampling ? sample_ : 0, " within ", config_.approach_timeout, " s"));
    }
    v_ = config_.approach_gain * (target - x);
    ++approach_ticks_;
    if (resampling_) {
      if (!servoEnds(static_cast<double>(servo_tick_) * dt)) servoCommand();
      return tick_;
    }
    tick_.phase = ServoPhase::kInitialisation;
    tick_.t = static_cast<double>(result_.init_ticks) * dt;
    tick_.final = false;
    limit();
    ++result_.init_ticks;
    return tick_;
  }

  // Steps 3-8.
  const double t = static_cast<double>(servo_tick_) * dt;
  // The adaptive model's point Jacobian (T-hat / z-hat), for m = J-hat xdot and evaluation.
  const Vec11& th = controller_->theta();
  const double z = params::depth(th, x, config_.controller.a_fixed);
  J_ = params::depthIndependentJacobian(th, y_) / (std::abs(z) > 1e-9 ? z : 1e-9);
  if (servoEnds(t)) return tick_;
  if (!markerValid(&valid, marker_)) {
    v_.setZero();  // marker not seen: hold still rather than act on a stale pixel
  } else {
    v_ = controller_->step(x, y_, goal(), dt);
  }
  servoCommand();
  return tick_;
}

ServoResult AdaptiveServoLoop::run(ServoPlant& plant, const TickObserver& observer) {
  const int k = plant.markerCount();
  DS_REQUIRE(marker_ < k, "AdaptiveServoLoop::run",
             describe("marker ", marker_, " but the plant has ", k, " markers"));
  const double dt = config_.dt;
  Vec3 x = Vec3::Zero();
  VecX s = VecX::Zero(2 * k);
  MarkerMask valid(static_cast<std::size_t>(k), 1);
  VecX s_held = VecX::Constant(2 * k, std::numeric_limits<double>::quiet_NaN());
  AdaptiveServoStepper stepper(marker_, s_star_, config_);
  controller_.reset();
  for (;;) {
    plant.measure(x, s, valid);
    holdLostMarkers(s, valid, s_held);
    const AdaptiveTick& tick = stepper.step(x, s, valid);
    if (tick.final) break;
    const Vec3& v = stepper.velocity();
    plant.command(v, dt);
    if (observer) {
      observer({tick.t, tick.phase, x, v, s, stepper.y(), stepper.error(), stepper.flow(),
                stepper.modelFlow(), stepper.jacobian(), tick.saturated, false});
    }
  }
  samples_ = stepper.samples();
  controller_ = stepper.controller();
  return stepper.result();
}

}  // namespace deformservo
