#pragma once
// Algorithm 1 (flow-based controller) and Algorithm 2 (adaptive controller) as reusable drivers
// over any plant that reports x and s and takes a velocity v.

#include <functional>
#include <optional>
#include <vector>

#include <deformservo/control/adaptive.hpp>
#include <deformservo/control/controllers.hpp>
#include <deformservo/estimation/estimator.hpp>
#include <deformservo/estimation/filter.hpp>
#include <deformservo/features/feature.hpp>

namespace deformservo {

/// What the drivers need of a plant: measurements and a velocity input. Implementations: the
/// analytic plant below, the Bullet simulation, a real robot.
class ServoPlant {
 public:
  virtual ~ServoPlant() = default;
  virtual int markerCount() const = 0;
  /// Measures x (m, robot base frame) and s (2k px); valid[i] = 0 for markers not seen.
  virtual void measure(Vec3& x, VecX& s, MarkerMask& valid) = 0;
  /// Applies the end-effector velocity v (m/s) for dt seconds.
  virtual void command(const Vec3& v, double dt) = 0;
};

/// Phase of a tick: Algorithm 1 step 1 / Algorithm 2 step 1, or the servo loop.
enum class ServoPhase { kInitialisation, kServo };

/// Everything known at the end of one tick, for logs, plots and tests (valid during the call).
struct TickRecord {
  double t;  ///< s since the start of the phase
  ServoPhase phase;
  const Vec3& x;                 ///< m
  const Vec3& v;                 ///< command after saturation, m/s
  const VecX& s;                 ///< 2k px
  const VecX& y;                 ///< h
  const VecX& dy;                ///< h, wrapped
  const VecX& ydot;              ///< measured deformation flow (filtered), h per s
  const VecX& m;                 ///< J-hat xdot (eq 71), h per s
  const DeformationJacobian& J;  ///< h x 3 estimate in use
  bool saturated;                ///< eq 2 was active
  bool rank_deficient;           ///< the pseudo-inverse was damped
};
using TickObserver = std::function<void(const TickRecord&)>;

struct ServoResult {
  bool converged = false;    ///< ||dy|| < small_val reached
  double settle_time = 0.0;  ///< s of servo phase until convergence (or duration)
  long ticks = 0;            ///< servo ticks
  long init_ticks = 0;       ///< initialisation ticks
  VecX initial_error, final_error;
  double final_error_norm = 0.0;
  double max_speed = 0.0;           ///< max ||v|| (m/s) in the servo phase
  bool non_finite_command = false;  ///< a NaN/inf command was replaced by zero
  long reexcitations = 0;           ///< re-excitation bursts started (Algorithm 1 only)
};

/// Algorithm 1 step 1: slow exploratory motion around x(0). All three axes move at once, axis j
/// as v_slow(j) sin((j + 1) w t) with w one turn over 3 * period, so every direction of J is
/// excited together (one axis at a time lets the depth parameters, shared by all columns,
/// drift) and x returns exactly to x(0).
class ExplorationMotion {
 public:
  /// v_slow: amplitudes (m/s, >= 0); period (s, >= 0; 0 gives no motion); dt: tick (s).
  ExplorationMotion(const Vec3& v_slow, double period, double dt);
  /// Number of ticks of the motion.
  long ticks() const { return n_; }
  /// Velocity command (m/s) for tick i; zero outside [0, ticks()).
  Vec3 velocity(long i) const;

 private:
  Vec3 v_slow_;
  long n_;
};

/// Re-excitation, an extension of Algorithm 1 (off by default): the estimate learns only along
/// the motion it sees, so a law stalled on a damped pseudo-inverse (eq 35 near rank loss) moves
/// too little to correct it. After `after` s of consecutive damped servo ticks, one burst is
/// added to the law's command (before eq 2): step 1's motion again (kExploration, all axes
/// together), or one sine period along J-hat's weak direction at the burst's start
/// (kWeakDirection). kExploration is the default: on 100 random targets per Bullet scene it
/// succeeded more often (beam 96 % against 90 %, foam 97 % against 95 %; README, Sweeps).
///
/// The trigger may instead be the estimator's excitation (kExcitation, a persistent-excitation
/// monitor): E = the exponential average of v v^T with time constant `window` s (v the applied
/// command, m^2/s^2); a burst follows `after` s with its smallest eigenvalue below
/// min_excitation times a burst's own level (speed^2 / 2). The estimate is then kept excited
/// in every direction, not only where the law stalls; kWeakDirection bursts go along E's
/// weakest eigenvector.
struct ReexcitationConfig {
  enum class Shape { kWeakDirection, kExploration };
  enum class Trigger { kDamped, kExcitation };
  double after = 0.0;  ///< s of consecutive triggering servo ticks; 0 = never
  Shape shape = Shape::kExploration;
  Trigger trigger = Trigger::kDamped;
  double speed = 0.01;          ///< m/s: the sine's amplitude, or step 1's v_slow on each axis
  double period = 1.0;          ///< s: the sine's period, or step 1's period (3 per burst)
  double window = 2.0;          ///< s: kExcitation's memory
  double min_excitation = 0.1;  ///< kExcitation: the fraction of speed^2 / 2, in (0, 1]
  bool enabled() const { return after > 0; }
  void validate() const;
};
/// "weak" or "explore".
const char* toString(ReexcitationConfig::Shape shape);
/// "damped" or "excitation".
const char* toString(ReexcitationConfig::Trigger trigger);

/// The control law of a run: Algorithm 1's two laws, Algorithm 2, or no feedback.
enum class LawKind {
  kDynamic,      ///< eqs 34-36 (Algorithm 1)
  kStatic,       ///< eq 73 (Algorithm 1)
  kAdaptive,     ///< eqs 53, 58 (Algorithm 2); a single point feature
  kFeedForward,  ///< no feedback: the end-effector follows a prescribed path (section 6.6)
};
/// "dynamic", "static", "adaptive" or "feedforward".
const char* toString(LawKind law);

struct FlowServoConfig {
  double dt = 0.004;        ///< s, servo period (section 6.1)
  double duration = 60.0;   ///< s, longest servo phase
  double small_val = 1e-3;  ///< stop threshold on ||dy|| (Algorithm 1 step 10)
  /// Algorithm 1 step 1 (ExplorationMotion): amplitudes (m/s) and period (s, 0 skips it).
  // 3 mm excursions: larger ones made the estimate worse on the Bullet foam sheet (it stalled at
  // |dy| = 0.03 with 6 mm), smaller ones slow the start.
  Vec3 v_slow = Vec3::Constant(0.01);
  double init_period = 2.0;
  double flow_gamma = 30.0;                     ///< eq 70 smoothing of s-dot and y-dot (1/s)
  RateObserverConfig sdot_observer;             ///< how s-dot is measured (eq 70 by default)
  Vec3 velocity_limits = Vec3::Constant(0.05);  ///< c_i of eq 2 (m/s)
  SaturationMode saturation = SaturationMode::kScale;
  LawKind law = LawKind::kDynamic;  ///< kDynamic or kStatic
  DynamicControllerConfig dynamic;  ///< used for kDynamic (D sized h x h)
  StaticControllerConfig stat;      ///< used for kStatic
  ReexcitationConfig reexcite;      ///< off unless reexcite.after > 0
  void validate(int h) const;
};

/// Algorithm 1 over any point-Jacobian estimator (the estimator is updated every tick, in the
/// initialisation and in the servo loop; xdot is the previous command, section 4.4).
class FlowServoLoop {
 public:
  /// y_star: h targets. Throws std::invalid_argument on size mismatches or invalid config.
  FlowServoLoop(FeatureStack features, VecX y_star, PointJacobianEstimator& estimator,
                FlowServoConfig config);
  ServoResult run(ServoPlant& plant, const TickObserver& observer = {});

 private:
  FeatureStack features_;
  VecX y_star_;
  PointJacobianEstimator& estimator_;
  FlowServoConfig config_;
};

/// Section 6.6's estimator study: no feedback. After Algorithm 1 step 1 the end-effector
/// follows x(t) = x(0) + a_j sin(2 pi t / T_j) per axis (exact increments, so x does not drift)
/// while the estimator reconstructs the flow; dy is reported against y_star for the record.
struct FeedForwardConfig {
  double dt = 0.004;                            ///< s
  double duration = 30.0;                       ///< s of the path
  Vec3 v_slow = Vec3::Constant(0.01);           ///< Algorithm 1 step 1 (m/s)
  double init_period = 2.0;                     ///< s (0 skips it)
  double flow_gamma = 30.0;                     ///< eq 70 (1/s)
  RateObserverConfig sdot_observer;             ///< how s-dot is measured
  Vec3 velocity_limits = Vec3::Constant(0.05);  ///< eq 2 (m/s)
  SaturationMode saturation = SaturationMode::kScale;
  Vec3 amplitude = Vec3(0.02, 0.02, 0.01);  ///< a_j (m)
  Vec3 period = Vec3(12.0, 9.0, 15.0);      ///< T_j (s, > 0)
  void validate() const;
};

/// The commands of FeedForwardLoop tick by tick (Algorithm 1 step 1, then the path), for any
/// driver that owns the tick: FeedForwardLoop and the command process.
class FeedForwardPath {
 public:
  explicit FeedForwardPath(const FeedForwardConfig& config);
  long explorationTicks() const { return explore_.ticks(); }
  /// Ticks with a command: the exploration and the path (one measurement more ends the run).
  long ticks() const { return explore_.ticks() + n_; }
  ServoPhase phase(long tick) const {
    return tick < explore_.ticks() ? ServoPhase::kInitialisation : ServoPhase::kServo;
  }
  /// Velocity (m/s, before eq 2) of `tick` counted from the run's start; zero past ticks().
  Vec3 velocity(long tick) const;

 private:
  ExplorationMotion explore_;
  double dt_;
  long n_;
  Vec3 amplitude_, w_;
};

class FeedForwardLoop {
 public:
  FeedForwardLoop(FeatureStack features, VecX y_star, PointJacobianEstimator& estimator,
                  FeedForwardConfig config);
  /// ServoResult: ticks of the path, initial/final dy; converged is always false.
  ServoResult run(ServoPlant& plant, const TickObserver& observer = {});

 private:
  FeatureStack features_;
  VecX y_star_;
  PointJacobianEstimator& estimator_;
  FeedForwardConfig config_;
};

/// Step 4's measured rates as every driver of Algorithm 1 takes them: s-dot by the
/// RateObserver (eq 70's filtered difference, or the Kalman observer) and x-dot by eq 70's
/// low-pass of the velocity given (the previous command, section 4.4, or the arm's measured
/// x-dot), with the same lag as s-dot (Algorithm 1 step 5).
class FlowRates {
 public:
  /// k markers; flow_gamma: eq 70 (1/s).
  FlowRates(int k, double flow_gamma, const RateObserverConfig& sdot_observer);
  /// s: 2k px; xdot_in: m/s; dt: s; valid: k markers (null = all): an invalid marker's pixel
  /// (held or NaN) is no sample for the s-dot observer, which then restarts or predicts it
  /// instead of differencing a held pixel against its return. Allocates nothing.
  void update(const VecX& s, const Vec3& xdot_in, double dt, const MarkerMask* valid = nullptr);
  const VecX& sdot() const { return sdiff_.rate(); }  ///< 2k px/s
  const Vec3& xdot() const { return xdot_; }          ///< m/s

 private:
  RateObserver sdiff_;
  VecX s_gaps_;  ///< 2k px: s with NaN at invalid markers
  LowPassFilter xdot_filter_;
  Vec3 xdot_ = Vec3::Zero();
};

/// What FlowServoStepper::step decided for one measurement.
struct FlowStep {
  ServoPhase phase = ServoPhase::kInitialisation;
  long index = 0;  ///< tick within its phase
  double t = 0.0;  ///< s since the start of the phase
  /// The run's last measurement (step 10: converged, or the duration or the path ended): its
  /// velocity is not for applying.
  bool final = false;
  bool converged = false;       ///< ||dy|| < small_val at this tick (feedback only)
  bool saturated = false;       ///< eq 2 was active
  bool rank_deficient = false;  ///< the law's pseudo-inverse was damped
  bool non_finite = false;      ///< the law gave a non-finite v, replaced by zero
  bool reexciting = false;      ///< a re-excitation burst is in v
};

/// Algorithm 1 (or section 6.6's feed-forward path) one measurement at a time, for any driver
/// that owns the tick and the estimator: FlowServoLoop, FeedForwardLoop and the command
/// component. Per tick: measure() (step 4's rates), the driver's estimator update, then
/// step(): y, dy, y-dot and m (eqs 19, 32, 71), the exploration of step 1, the law of steps
/// 8-9 or the path, the stop rule of step 10 and eq 2. Allocates nothing per tick.
class FlowServoStepper {
 public:
  /// Feedback: config.law (eqs 34-36 or 73). Throws std::invalid_argument on size mismatches
  /// or an invalid config.
  FlowServoStepper(FeatureStack features, VecX y_star, const FlowServoConfig& config);
  /// Feed-forward: FeedForwardPath's velocities; dy is reported against y_star.
  FlowServoStepper(FeatureStack features, VecX y_star, const FeedForwardConfig& config);

  /// Ticks of step 1.
  long explorationTicks() const { return explore_.ticks(); }
  /// Servo ticks after which the run ends (the duration, or the path's length).
  long maxServoTicks() const { return max_servo_; }
  double dt() const { return dt_; }
  const VecX& velocityLimits() const { return limiter_.limits(); }  ///< c of eq 2, m/s

  /// Step 4: the rates of this tick's s (2k px; valid: k markers, null = all) and x-dot source
  /// xdot_in (m/s).
  void measure(const VecX& s, const Vec3& xdot_in, const MarkerMask* valid = nullptr) {
    rates_.update(s, xdot_in, dt_, valid);
  }
  const FlowRates& rates() const { return rates_; }

  /// tick counts from the run's start (step 1 included); s: 2k px (lost markers holding their
  /// last pixel), Js: the estimate in use (2k x 3, px/m). Sets velocity() (m/s, after eq 2).
  /// A final tick still runs the law, so that a driver that goes on (the embedded runner
  /// without stop_on_convergence) goes on with it.
  const FlowStep& step(long tick, const VecX& s, const PointJacobian& Js);

  const Vec3& velocity() const { return v_; }
  const VecX& y() const { return y_; }                        ///< h
  const VecX& error() const { return dy_; }                   ///< h, angles wrapped
  const VecX& flow() const { return ydot_; }                  ///< measured y-dot, h per s
  const VecX& modelFlow() const { return m_; }                ///< J-hat x-dot (eq 71), h per s
  const DeformationJacobian& jacobian() const { return J_; }  ///< h x 3
  /// Ticks, errors and speeds so far: converged and its tick count are those of the first
  /// convergence; the errors those of the last servo tick.
  const ServoResult& result() const { return result_; }

 private:
  FlowServoStepper(FeatureStack features, VecX y_star, double dt, double flow_gamma,
                   const RateObserverConfig& sdot_observer, const Vec3& limits,
                   SaturationMode saturation, const ExplorationMotion& explore);

  /// The burst's velocity for this servo tick (m/s), zero outside one; pinv: the law's report.
  /// A burst starts only while the error is above small_val (converged = false).
  Vec3 reexcitation(const PseudoInverseReport& pinv, bool converged);

  FeatureStack features_;
  VecX y_star_;
  double dt_;
  double small_val_ = 0.0;
  FlowRates rates_;
  VelocityLimiter limiter_;
  ExplorationMotion explore_;
  std::optional<FeedForwardPath> path_;
  std::optional<DynamicStateController> dynamic_;
  std::optional<StaticStateController> static_;
  long max_servo_ = 0;
  ReexcitationConfig reexcite_;
  long reexcite_after_ = 0;         ///< ticks; 0 = off
  long poor_run_ = 0;               ///< consecutive triggering servo ticks outside a burst
  Mat3 excitation_ = Mat3::Zero();  ///< kExcitation: E, m^2/s^2
  long burst_tick_ = -1;            ///< tick within the running burst; -1 = none
  long burst_ticks_ = 0;            ///< ticks of one burst
  Vec3 burst_direction_ = Vec3::Zero();
  std::optional<ExplorationMotion> burst_explore_;
  Vec3 v_ = Vec3::Zero();
  VecX y_, dy_, ydot_, m_;
  DeformationJacobian J_;
  FlowStep step_;
  ServoResult result_;
};

struct AdaptiveServoConfig {
  double dt = 0.004;
  double duration = 60.0;
  double small_val = 1.0;  ///< px
  /// Offline sample positions relative to x(0) (m), P >= 6 non-collinear (Assumption 5.1).
  std::vector<Vec3> sample_offsets;
  double approach_gain = 2.0;        ///< 1/s, P-control used to visit the samples
  double approach_tolerance = 1e-4;  ///< m
  double approach_timeout = 20.0;    ///< s per sample
  /// Partitioned trajectory (the paper's section 7): the pixel path from s(servo start) to s*
  /// in this many straight steps. At each intermediate waypoint, reached within small_val,
  /// the P samples are taken again around the current x (in the servo phase: its clock runs),
  /// the model gets them (AdaptiveController::setSamples) and the law goes on to the next. A
  /// waypoint's sample waits for a lost marker; on approach_timeout, or with degenerate
  /// samples, the model keeps the ones it had. Steps shorter than 2 small_val: no partition.
  /// 1 = Algorithm 2 as printed.
  int waypoints = 1;
  Vec3 velocity_limits = Vec3::Constant(0.05);
  SaturationMode saturation = SaturationMode::kScale;
  AdaptiveControllerConfig controller;
  void validate() const;
};

/// What AdaptiveServoStepper::step decided for one measurement.
struct AdaptiveTick {
  ServoPhase phase = ServoPhase::kInitialisation;
  double t = 0.0;          ///< s since the start of the phase
  bool final = false;      ///< converged or duration reached: no command for this measurement
  bool saturated = false;  ///< eq 2 was active
};

/// Algorithm 2 one measurement at a time: AdaptiveServoLoop's state machine, for any driver
/// that owns the tick (AdaptiveServoLoop and the command process).
class AdaptiveServoStepper {
 public:
  /// Throws std::invalid_argument on an invalid marker, target or config.
  AdaptiveServoStepper(int marker, Vec2 s_star, AdaptiveServoConfig config);
  /// x: m (robot base frame); s: 2k px, lost markers holding their last pixel; valid: k flags.
  /// Sets velocity() (m/s, after eq 2; zero when final). Throws std::runtime_error when a
  /// sample is not reached within approach_timeout or the marker is not seen at a sample.
  const AdaptiveTick& step(const Vec3& x, const VecX& s, const MarkerMask& valid);

  const Vec3& velocity() const { return v_; }
  const VecX& y() const { return y_; }                        ///< the marker's pixel (2)
  const VecX& error() const { return dy_; }                   ///< y - s* (2 px)
  const VecX& flow() const { return ydiff_.rate(); }          ///< filtered y-dot (2 px/s)
  const VecX& modelFlow() const { return m_; }                ///< J-hat v (2 px/s)
  const DeformationJacobian& jacobian() const { return J_; }  ///< 2 x 3, px/m; zero in step 1
  /// Ticks, errors and speeds so far (AdaptiveServoLoop::run's result).
  const ServoResult& result() const { return result_; }
  const std::vector<AdaptiveSample>& samples() const { return samples_; }
  const std::optional<AdaptiveController>& controller() const { return controller_; }
  /// The law's target now (px): the current waypoint, s* on the last step and before the servo.
  const Vec2& goal() const {
    return segment_ > 0 && segment_ < config_.waypoints ? waypoint_ : s_star_;
  }

 private:
  enum class Stage { kStart, kSampling, kReturning, kServo, kDone };
  void sense(const VecX& s);
  /// A servo tick at t: true (and final, v zero) when converged or the duration is over.
  bool servoEnds(double t);
  /// Eq 2 on v_ and the servo tick's bookkeeping.
  void servoCommand();
  /// Eq 2 on v_ and m = J-hat v, for either phase.
  void limit();
  /// Step 1's sample visits around x (Algorithm 2's start, and each waypoint's).
  void startSampling(const Vec3& x);
  /// The partition's waypoint `segment` of `waypoints` on the straight pixel path (px).
  Vec2 waypointAt(int segment) const;

  int marker_;
  Vec2 s_star_;
  AdaptiveServoConfig config_;
  VelocityLimiter limiter_;
  FilteredDifferentiator ydiff_;
  Stage stage_ = Stage::kStart;
  std::size_t sample_ = 0;
  long approach_ticks_ = 0, servo_tick_ = 0, max_approach_ = 0, max_servo_ = 0;
  int segment_ = 0;          // the step of the partition being servoed (1-based; 0 before)
  bool resampling_ = false;  // taking a waypoint's samples (servo phase)
  Vec2 s_begin_ = Vec2::Zero(), waypoint_ = Vec2::Zero();
  Vec3 x0_ = Vec3::Zero(), v_ = Vec3::Zero();
  VecX y_, dy_, m_;
  DeformationJacobian J_;
  AdaptiveTick tick_;
  ServoResult result_;
  std::vector<AdaptiveSample> samples_;
  std::optional<AdaptiveController> controller_;
};

/// Algorithm 2 for a point feature y = s_marker (eq 42): visits the P sample positions,
/// records (x, s), returns to x(0), then runs eqs 53 and 58 until ||ds|| < small_val.
class AdaptiveServoLoop {
 public:
  AdaptiveServoLoop(int marker, Vec2 s_star, AdaptiveServoConfig config);
  ServoResult run(ServoPlant& plant, const TickObserver& observer = {});
  /// The samples collected by the last run.
  const std::vector<AdaptiveSample>& samples() const { return samples_; }
  /// The controller of the last run (after run()).
  const std::optional<AdaptiveController>& controller() const { return controller_; }

 private:
  int marker_;
  Vec2 s_star_;
  AdaptiveServoConfig config_;
  std::vector<AdaptiveSample> samples_;
  std::optional<AdaptiveController> controller_;
};

}  // namespace deformservo
