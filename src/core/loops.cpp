#include <cmath>
#include <limits>
#include <stdexcept>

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

/// Algorithm 1's tick as FlowServoLoop and FeedForwardLoop share it: sense() measures, filters
/// the flows (eq 70), updates the estimator and evaluates y, dy, ydot and m (steps 4-6); act()
/// limits v by eq 2, applies it and reports the tick. Buffers are sized once.
class FlowTick {
 public:
  FlowTick(const FeatureStack& features, const VecX& y_star, PointJacobianEstimator& estimator,
           double dt, double flow_gamma, const RateObserverConfig& sdot_observer,
           const Vec3& limits, SaturationMode saturation)
      : features_(features),
        y_star_(y_star),
        estimator_(estimator),
        dt_(dt),
        s(VecX::Zero(2 * features.markerCount())),
        y(VecX::Zero(features.dimension())),
        dy(VecX::Zero(features.dimension())),
        ydot(VecX::Zero(features.dimension())),
        m(VecX::Zero(features.dimension())),
        valid(static_cast<std::size_t>(features.markerCount()), 1),
        J(DeformationJacobian::Zero(features.dimension(), kDof)),
        sdiff_(2 * features.markerCount(), flow_gamma, sdot_observer),
        xdot_filter_(kDof, flow_gamma),  // same lag as s-dot (Algorithm 1 step 5)
        limiter_(limits, saturation),
        s_held_(
            VecX::Constant(2 * features.markerCount(), std::numeric_limits<double>::quiet_NaN())) {}

  void sense(ServoPlant& plant) {
    plant.measure(x, s, valid);
    holdLostMarkers(s, valid, s_held_);
    const VecX& sdot = sdiff_.update(s, dt_);
    xdot = xdot_filter_.update(v_prev_, dt_);
    estimator_.update({dt_, x, xdot, s, sdot, &valid});
    features_.evaluate(s, estimator_.pointJacobian(), y, J);
    features_.error(y, y_star_, dy);
    features_.flow(s, sdot, ydot);
    m.noalias() = J.lazyProduct(xdot);  // eq 71
  }

  void act(ServoPlant& plant, ServoPhase phase, double t, bool rank_deficient, ServoResult& result,
           const TickObserver& observer) {
    const auto lim = limiter_.apply(v);
    if (lim.non_finite) result.non_finite_command = true;
    plant.command(v, dt_);
    v_prev_ = v;
    if (observer) observer({t, phase, x, v, s, y, dy, ydot, m, J, lim.saturated, rank_deficient});
  }

 private:
  const FeatureStack& features_;
  const VecX& y_star_;
  PointJacobianEstimator& estimator_;
  double dt_;

 public:
  Vec3 x = Vec3::Zero(), v = Vec3::Zero(), xdot = Vec3::Zero();
  VecX s, y, dy, ydot, m;
  MarkerMask valid;
  DeformationJacobian J;

 private:
  RateObserver sdiff_;
  LowPassFilter xdot_filter_;
  VelocityLimiter limiter_;
  VecX s_held_;
  Vec3 v_prev_ = Vec3::Zero();  ///< the previous command: x-dot of section 4.4
};
}  // namespace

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
  if (law == FlowLaw::kDynamic) {
    dynamic.validate(h);
  } else {
    stat.validate();
  }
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

ServoResult FlowServoLoop::run(ServoPlant& plant, const TickObserver& observer) {
  const int k = features_.markerCount();
  const int h = features_.dimension();
  DS_REQUIRE(plant.markerCount() == k, "FlowServoLoop::run",
             describe("plant has ", plant.markerCount(), " markers, features expect ", k));
  const double dt = config_.dt;
  FlowTick tick(features_, y_star_, estimator_, dt, config_.flow_gamma, config_.sdot_observer,
                config_.velocity_limits, config_.saturation);
  std::optional<DynamicStateController> dynamic;
  std::optional<StaticStateController> stat;
  if (config_.law == FlowLaw::kDynamic) {
    dynamic.emplace(h, config_.dynamic);
  } else {
    stat.emplace(h, config_.stat);
  }
  ServoResult result;

  // Step 1: slow exploratory motion around x(0).
  const ExplorationMotion explore(config_.v_slow, config_.init_period, dt);
  for (long i = 0; i < explore.ticks(); ++i) {
    tick.sense(plant);
    tick.v = explore.velocity(i);
    tick.act(plant, ServoPhase::kInitialisation, static_cast<double>(result.init_ticks) * dt, false,
             result, observer);
    ++result.init_ticks;
  }

  // Steps 2-10.
  const long max_ticks = tickCount(config_.duration, dt);
  for (long i = 0; i <= max_ticks; ++i) {
    tick.sense(plant);
    const double t = static_cast<double>(i) * dt;
    if (reachedTarget(result, i, t, tick.dy, config_.small_val)) break;
    if (i == max_ticks) break;
    const ControlOutput out =
        dynamic ? dynamic->step(tick.dy, tick.J, dt) : stat->step(tick.dy, tick.J);
    tick.v = out.v;
    tick.act(plant, ServoPhase::kServo, t, out.pinv.rank_deficient, result, observer);
    result.max_speed = std::max(result.max_speed, tick.v.norm());
    ++result.ticks;
  }
  return result;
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
  const double dt = config_.dt;
  // The same tick as FlowServoLoop's, so that m and ydot compare across the two.
  FlowTick tick(features_, y_star_, estimator_, dt, config_.flow_gamma, config_.sdot_observer,
                config_.velocity_limits, config_.saturation);
  ServoResult result;
  const FeedForwardPath path(config_);
  const long n0 = path.explorationTicks();
  for (long i = 0; i < n0; ++i) {
    tick.sense(plant);
    tick.v = path.velocity(i);
    tick.act(plant, ServoPhase::kInitialisation, static_cast<double>(i) * dt, false, result,
             observer);
    ++result.init_ticks;
  }
  const long n = path.ticks() - n0;
  for (long i = 0; i < n; ++i) {
    tick.sense(plant);
    const double t = static_cast<double>(i) * dt;
    if (i == 0) result.initial_error = tick.dy;
    tick.v = path.velocity(n0 + i);
    tick.act(plant, ServoPhase::kServo, t, false, result, observer);
    result.max_speed = std::max(result.max_speed, tick.v.norm());
    ++result.ticks;
  }
  tick.sense(plant);
  result.final_error = tick.dy;
  result.final_error_norm = tick.dy.norm();
  result.settle_time = static_cast<double>(n) * dt;
  return result;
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
    x0_ = x;
    samples_.clear();
    stage_ = Stage::kSampling;
    sense(s);  // each approach starts with its own measurement (same x, same s)
  }
  while (stage_ == Stage::kSampling || stage_ == Stage::kReturning) {
    const bool sampling = stage_ == Stage::kSampling;
    const Vec3 target = sampling ? Vec3(x0_ + config_.sample_offsets[sample_]) : x0_;
    if ((target - x).norm() < config_.approach_tolerance) {
      if (sampling) {
        if (!markerValid(&valid, marker_)) {
          throw std::runtime_error(describe("AdaptiveServoLoop: marker ", marker_,
                                            " not visible at offline sample ", sample_));
        }
        samples_.push_back({x, y_});
        if (++sample_ == config_.sample_offsets.size()) stage_ = Stage::kReturning;
      } else {
        controller_.emplace(samples_, config_.controller);  // step 2: theta-hat(0) = i
        stage_ = Stage::kServo;
      }
      approach_ticks_ = 0;
      sense(s);
      continue;
    }
    if (approach_ticks_ == max_approach_) {
      throw std::runtime_error(describe(
          "AdaptiveServoLoop: could not reach ", sampling ? "offline sample" : "start position",
          " ", sampling ? sample_ : 0, " within ", config_.approach_timeout, " s"));
    }
    v_ = config_.approach_gain * (target - x);
    ++approach_ticks_;
    tick_.phase = ServoPhase::kInitialisation;
    tick_.t = static_cast<double>(result_.init_ticks) * dt;
    tick_.final = false;
    const auto lim = limiter_.apply(v_);
    if (lim.non_finite) result_.non_finite_command = true;
    tick_.saturated = lim.saturated;
    m_.noalias() = J_.lazyProduct(v_);
    ++result_.init_ticks;
    return tick_;
  }

  // Steps 3-8.
  const long i = servo_tick_;
  const double t = static_cast<double>(i) * dt;
  // The adaptive model's point Jacobian (T-hat / z-hat), for m = J-hat xdot and evaluation.
  const Vec11& th = controller_->theta();
  const double z = params::depth(th, x, config_.controller.a_fixed);
  J_ = params::depthIndependentJacobian(th, y_) / (std::abs(z) > 1e-9 ? z : 1e-9);
  tick_.phase = ServoPhase::kServo;
  tick_.t = t;
  tick_.saturated = false;
  if (reachedTarget(result_, i, t, dy_, config_.small_val) || i == max_servo_) {
    tick_.final = true;
    stage_ = Stage::kDone;
    return tick_;
  }
  if (!markerValid(&valid, marker_)) {
    v_.setZero();  // marker not seen: hold still rather than act on a stale pixel
  } else {
    v_ = controller_->step(x, y_, s_star_, dt);
  }
  const auto lim = limiter_.apply(v_);
  if (lim.non_finite) result_.non_finite_command = true;
  tick_.saturated = lim.saturated;
  m_.noalias() = J_.lazyProduct(v_);
  result_.max_speed = std::max(result_.max_speed, v_.norm());
  ++result_.ticks;
  ++servo_tick_;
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
