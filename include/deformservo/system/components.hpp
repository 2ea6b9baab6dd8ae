#pragma once
// The four components of the loop (docs/architecture.md, "One control tick"): sim, track, estimate
// and command. Each is a class with an explicit step over the plain values of
// transport/messages.hpp; none touches a bus. The embedded runner calls them in one process,
// the process mains wire each to LCM. Per tick, in this order (src/core/loops.cpp's order):
//
//   sim.state()/truth()/image() -> track.step -> estimate.step -> command.step -> sim.step
//
// With the kinematic arm and the ideal tracker this is FlowServoLoop tick for tick.

#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core/mat.hpp>

#include <deformservo/camera/pinhole_camera.hpp>
#include <deformservo/camera/renderer.hpp>
#include <deformservo/control/controllers.hpp>
#include <deformservo/estimation/estimator.hpp>
#include <deformservo/estimation/filter.hpp>
#include <deformservo/estimation/registry.hpp>
#include <deformservo/model/analytic_plant.hpp>
#include <deformservo/robot/arm.hpp>
#include <deformservo/servo/loops.hpp>
#include <deformservo/servo/oracle_schedule.hpp>
#include <deformservo/system/config.hpp>
#include <deformservo/tracking/factory.hpp>
#include <deformservo/transport/messages.hpp>

namespace deformservo {

/// The deformable object as the sim needs it: marker world positions r_i for the end
/// effector's x. The analytic affine model is one; the Bullet plant will be another.
class DeformableObject {
 public:
  virtual ~DeformableObject() = default;
  virtual int markerCount() const = 0;
  /// Advances the object by dt (s) with the end effector at x (m, scene frame) and tool pose
  /// (base frame); then fills r (3 x k, m, world frame). No allocation once r has k columns.
  virtual void step(const Vec3& x, const Pose& tool, double dt, Eigen::Matrix3Xd& r) = 0;
  /// Starts the true pixel Jacobian ds/dx (2k x 3, px/m, the scene's camera) at the state of
  /// the last step, for evaluation only; the object's state is left as it was. It may run
  /// while the object steps on (the Bullet plant's does). False when the object has none.
  virtual bool startOracle() { return false; }
  /// The oracle started last, waiting for it (only after a startOracle() that returned true).
  virtual void collectOracle(PointJacobian& Js) { static_cast<void>(Js); }
  /// What the camera sees of the object and the tool at the last step (world, m); none by
  /// default (the analytic objects have no surface).
  virtual void facets(std::vector<Facet>& out) const { out.clear(); }
  /// False once the object's simulation has become unstable (its markers mean nothing then).
  virtual bool healthy() const { return true; }
};

/// r_i = C_i x + o_i (eq 3): the analytic model of core, quasi-static.
class AffineObject final : public DeformableObject {
 public:
  explicit AffineObject(AffineDeformation model);
  /// With its camera: the oracle is AnalyticPlant::pointJacobian at the last step's x.
  explicit AffineObject(AnalyticPlant plant);
  int markerCount() const override { return model_.markerCount(); }
  void step(const Vec3& x, const Pose& tool, double dt, Eigen::Matrix3Xd& r) override;
  bool startOracle() override;
  void collectOracle(PointJacobian& Js) override { Js = Js_oracle_; }

 private:
  AffineDeformation model_;
  std::optional<AnalyticPlant> plant_;
  Vec3 x_ = Vec3::Zero();
  PointJacobian Js_oracle_;
};

struct SimConfig {
  double period = 0.004;  ///< s
  ArmKind arm = ArmKind::kTx60;
  /// Base frame = scene frame + offset (m): brings the scenes' workspace before the TX-60.
  Vec3 scene_offset = Vec3(-0.10, -0.05, 0.45);
  int hold_ticks = 2;  ///< commands older than this many ticks are not applied
  /// Eq 2 where the arm is moved, whatever a command says: c of v (m/s, the ideal arm) and of
  /// omega (rad/s, the TX-60). A command beyond them is scaled into them.
  Vec3 velocity_limits = Vec3::Constant(0.05);
  JointVector joint_velocity_limits = JointVector::Constant(1.0);
  /// The TX-60 model (kTx60); empty: the TX-60 with a 10 cm gripper on the flange.
  std::optional<ArmKinematics> kinematics;
  bool render_images = false;
  double camera_fps = 0.0;  ///< 0 = a frame every tick
  RenderConfig render;
  /// The object's oracle (evaluation only) at every tick t >= oracle_first with
  /// t % oracle_every == 0; 0 = never. Each is computed while the sim steps on and comes out
  /// (Sim::oracle) oracle_every - 1 ticks later, before the next starts, or at finishOracle().
  long oracle_every = 0;
  long oracle_first = 0;
  /// oracle_first is instead the tick after the law's first non-INIT phase (lawPhase()).
  bool oracle_after_init = false;
  void validate() const;
};

/// What Sim::step did with the command.
enum class SimCommandUse {
  kFresh,    ///< the command of this tick
  kHeld,     ///< an older command, within hold_ticks (zero-order hold)
  kStopped,  ///< no usable command: the arm is held still
};

/// Arm (TX-60 or kinematic) + deformable object + camera. x is the scene-frame position of
/// the tool (eq 3's x); truth pixels use the scene's perspective camera (eq 6), images the
/// pinhole renderer of the same camera (its intrinsics give the image size).
class Sim {
 public:
  /// camera: eq 6 for the truth pixels; image_camera: the renderer's model of that camera.
  /// x0: start position (m, scene frame). Throws std::invalid_argument (or runtime_error
  /// when the TX-60 cannot reach x0).
  Sim(std::unique_ptr<DeformableObject> object, const PerspectiveCamera& camera,
      const PinholeCamera& image_camera, const Vec3& x0, SimConfig config);

  /// Outputs of the current tick (valid until the next step).
  std::int64_t tick() const { return tick_; }
  const RobotState& state() const { return state_; }
  const MarkersTruth& truth() const { return truth_; }
  /// The image of this tick, or nullptr when no frame is due (or images are off).
  const CameraImage* image() const { return image_due_ ? &image_ : nullptr; }
  /// The oracle that finished at this tick (ORACLE: point = ds/dx, 2k x 3 px/m, no
  /// deformation part, estimator "oracle"; its tick and stamps are those of the state it was
  /// computed at, an earlier tick), or nullptr.
  const JacobianEstimate* oracle() const { return oracle_due_ ? &oracle_ : nullptr; }
  /// At the run's last tick: waits for an oracle still being computed, which oracle() then
  /// returns. False when none was.
  bool finishOracle();

  /// The phase of this tick's DEFORMATION, when it came: with oracle_after_init the oracles
  /// start at the tick after the first SERVO (evaluation only; the law's timing is unaffected).
  void lawPhase(RunPhase phase);
  /// Applies `command` (nullptr: none arrived) for one period and moves to the next tick.
  SimCommandUse step(const Command* command);
  /// Whether a received command fits this arm (omega has the TX-60's 6 joints, or none for
  /// the ideal arm); false with *why otherwise. The process drops what does not fit.
  bool accepts(const Command& command, std::string* why) const;
  /// Ticks in a row without a fresh command.
  std::int64_t missedCommands() const { return missed_; }
  /// Commands taken so far that were beyond eq 2 (SimConfig's limits) and scaled into it.
  std::int64_t limitedCommands() const { return limited_; }
  const SimConfig& config() const { return config_; }
  /// The deformable object, at this tick's state.
  const DeformableObject& object() const { return *object_; }

 private:
  void observe();

  std::unique_ptr<DeformableObject> object_;
  PerspectiveCamera camera_;
  PinholeCamera image_camera_;
  SimConfig config_;
  std::optional<SimulatedArm> arm_;
  Vec3 x_, xdot_;
  std::int64_t tick_ = 0;
  std::int64_t last_command_tick_ = -1;
  bool law_started_ = false;  // oracle_after_init: the law's servo phase has begun
  std::int64_t missed_ = 0, limited_ = 0;
  std::optional<VelocityLimiter> v_limiter_, omega_limiter_;  // eq 2 (SimConfig's limits)
  Vec3 v_hold_ = Vec3::Zero();
  JointVector omega_hold_ = JointVector::Zero();
  RobotState state_;
  MarkersTruth truth_;
  CameraImage image_;
  bool image_due_ = false;
  JacobianEstimate oracle_;
  bool oracle_due_ = false;
  OracleSchedule oracles_;  // from config_.oracle_every
  std::optional<MarkerRenderer> renderer_;
  std::optional<FrameClock> clock_;
  std::vector<Vec3> points_;
  std::vector<Facet> facets_;  ///< the object and the tool, for the camera frames
  cv::Mat frame_;
};

/// Marker tracker (ideal or KLT) as a component. Publishes every tick: on a tick without a
/// new frame it repeats the last measurement (its capture_utime tells how old it is). An
/// invalid marker keeps its last valid pixel (FEATURE_POINTS carries no NaN) with valid = 0.
class Track {
 public:
  explicit Track(TrackerSettings settings);
  int markerCount() const { return k_; }
  /// truth: needed by the ideal tracker every tick (measured only when a camera frame is due
  /// at the truth's time, TrackerSettings::frame_rate); image: the frame of
  /// this tick or nullptr. Returns false (out untouched) when the tracker has no measurement
  /// yet.
  bool step(std::int64_t tick, const MarkersTruth* truth, const CameraImage* image,
            FeaturePoints& out);
  /// Whether a received input fits this tracker: the truth of its k markers; a GRAY8 image of
  /// the size of the first one taken (a camera does not change size). false with *why.
  bool accepts(const MarkersTruth& truth, std::string* why) const;
  bool accepts(const CameraImage& image, std::string* why);

 private:
  TrackerKind kind_;
  int k_;
  std::unique_ptr<MarkerTracker> tracker_;
  std::optional<FrameClock> frames_;  ///< the ideal tracker's camera frames
  MarkerMeasurement meas_;
  std::vector<Vec2> truth_px_;
  VecX s_last_;
  bool have_ = false;
  std::int64_t capture_utime_ = 0;
  int image_width_ = 0, image_height_ = 0;  ///< of the first image taken
};

struct EstimateConfig {
  std::string estimator = "perspective";  ///< makePaperEstimator's names
  double period = 0.004;                  ///< s
  double flow_gamma = 30.0;               ///< eq 70 (1/s)
  RateObserverConfig sdot_observer;       ///< how s-dot is measured
};

/// Algorithm 1 steps 4-5: filtered flows s-dot and x-dot, then one estimator update. J-hat
/// (h x 3) is J_s-hat through dy/ds of the features.
class Estimate {
 public:
  Estimate(FeatureStack features, EstimateConfig config);
  /// With a configured estimator (config.estimator names it in JACOBIAN) for the features'
  /// markers.
  Estimate(FeatureStack features, std::unique_ptr<PointJacobianEstimator> estimator,
           EstimateConfig config);
  /// Inputs of the same tick. Throws std::invalid_argument on size mismatches.
  void step(const FeaturePoints& points, const RobotState& state, JacobianEstimate& out);
  /// Whether received points fit: the pixels of the features' k markers. false with *why.
  bool accepts(const FeaturePoints& points, std::string* why) const;
  const PointJacobianEstimator& estimator() const { return *estimator_; }

 private:
  FeatureStack features_;
  EstimateConfig config_;
  std::unique_ptr<PointJacobianEstimator> estimator_;
  FlowRates rates_;
  VecX y_;
};

struct CommandConfig {
  /// The driver, tick by tick: dynamic or static: FlowServoStepper on `flow` (its law set to
  /// this one); feedforward: FlowServoStepper on `feedforward`; adaptive: AdaptiveServoStepper
  /// (its own J; JACOBIAN is not used).
  LawKind law = LawKind::kDynamic;
  /// Law, gains, exploration, eq 2 limits on v, small_val; for kFeedForward the sensing
  /// (flow_gamma, dt) and eq 2, as feedforward's.
  FlowServoConfig flow;
  FeedForwardConfig feedforward;  ///< kFeedForward
  AdaptiveServoConfig adaptive;   ///< kAdaptive
  int adaptive_marker = 0;        ///< kAdaptive: y = s_marker (eq 42); y* is its target pixel
  int stale_ticks = 2;            ///< inputs older than this: zero velocity
  ArmKind arm = ArmKind::kTx60;
  ArmKinematics kinematics{};  ///< used with kTx60: resolves v into omega
  ResolverConfig resolver;
};

/// Algorithm 1 steps 1-3 and 6-9: the exploration, y(s), dy, the law, eq 2 on v, and (TX-60)
/// the resolver v -> omega with eq 2 on omega. Every output is finite. With kFeedForward the
/// velocity is FeedForwardPath's; with kAdaptive the whole tick is AdaptiveServoStepper's
/// (DEFORMATION: its y, dy, filtered y-dot and m = J-hat v). DEFORMATION's phase says which
/// tick is the run's last (FINAL: converged or the duration reached; its command is not for
/// applying).
class CommandLaw {
 public:
  CommandLaw(FeatureStack features, VecX y_star, CommandConfig config);
  /// Computes the command of `tick` from the newest inputs (nullptr: none yet). An input
  /// older than stale_ticks, or inputs that do not decode to finite values, give zero
  /// velocity with status kStaleInput / kInvalidInput. Returns out.status.
  CommandStatus step(std::int64_t tick, const RobotState* state, const FeaturePoints* points,
                     const JacobianEstimate* jacobian, Command& out, DeformationState& deformation);
  /// Zero velocity for `tick`, status kStaleInput (the inputs stopped arriving).
  void stale(std::int64_t tick, Command& out);
  /// Whether a received input fits this run: the arm's joints, the features' k markers, a
  /// 2k x 3 point Jacobian. false with *why; the process drops what does not fit.
  bool accepts(const RobotState& state, std::string* why) const;
  bool accepts(const FeaturePoints& points, std::string* why) const;
  bool accepts(const JacobianEstimate& jacobian, std::string* why) const;

  /// Ticks of Algorithm 1 step 1 (flow, feed-forward); the adaptive law's step 1 has no fixed
  /// length: 0 (DEFORMATION's phase tells).
  long explorationTicks() const;
  /// The phase of the last step.
  RunPhase phase() const { return phase_; }
  /// ||dy|| < small_val was reached in the servo phase.
  bool converged() const { return converged_; }
  /// Servo ticks commanded before convergence (FlowServoLoop's ServoResult::ticks).
  long servoTicksToConvergence() const { return converged_ticks_; }
  double errorNorm() const { return error_norm_; }
  const VecX& error() const { return dy_; }
  bool nonFinite() const { return non_finite_; }

 private:
  void zero(std::int64_t tick, CommandStatus status, Command& out);

  FeatureStack features_;
  VecX y_star_;
  CommandConfig config_;
  std::optional<VelocityResolver> resolver_;
  std::optional<FlowServoStepper> flow_;  ///< dynamic, static, feedforward
  std::optional<AdaptiveServoStepper> adaptive_;
  RunPhase phase_ = RunPhase::kInit;
  VecX y_, dy_, ydot_, m_;  ///< the tick's, from the stepper in use
  DeformationJacobian J_;   ///< the law's J-hat of the tick (h x 3)
  Mat3 R_hold_ = Mat3::Identity();
  bool have_hold_ = false;
  bool converged_ = false;
  bool non_finite_ = false;
  long converged_ticks_ = -1;
  double error_norm_ = 0.0;
  JointVector omega_ = JointVector::Zero();
};

/// The four components of one run and the values they pass each other, in one process: what
/// the embedded runners, the allocation tests and the benchmarks drive. One tick is compute()
/// then advance(); neither allocates once the components are warm.
struct ComponentLoop {
  ComponentLoop(std::unique_ptr<Sim> sim_, std::unique_ptr<Track> track_,
                std::unique_ptr<Estimate> estimate_, std::unique_ptr<CommandLaw> law_)
      : sim(std::move(sim_)),
        track(std::move(track_)),
        estimate(std::move(estimate_)),
        law(std::move(law_)) {}

  std::unique_ptr<Sim> sim;
  std::unique_ptr<Track> track;
  std::unique_ptr<Estimate> estimate;
  std::unique_ptr<CommandLaw> law;
  /// Outputs of the last compute(), stamped (header.utime) with the sim's time of the tick
  /// (jacobian only when it was computed). points and jacobian hold a measurement of this
  /// tick only when have_points.
  FeaturePoints points;
  JacobianEstimate jacobian;
  Command command;
  DeformationState deformation;
  bool have_points = false;  ///< the tracker had a measurement
  CommandStatus status = CommandStatus::kOk;

  /// Track, estimate (when the tracker has a measurement) and command for the sim's current
  /// tick, with the sim's outputs of that tick; the sim does not move. Returns status.
  CommandStatus compute();
  /// Applies this tick's command for one period: the sim moves to its next tick.
  SimCommandUse advance() {
    if (status == CommandStatus::kOk) sim->lawPhase(deformation.phase);  // as the sim process
    return sim->step(&command);
  }
  const FeaturePoints* pointsOrNull() const { return have_points ? &points : nullptr; }
  const JacobianEstimate* jacobianOrNull() const { return have_points ? &jacobian : nullptr; }

  /// The tick loop of every embedded run: at most max_ticks of compute, then on_tick(i), then
  /// advance. stop() (after compute) ends the run at this tick, without advance; at the
  /// run's end (stop, or the last of max_ticks) the oracle still being computed comes out
  /// with the tick. Returns the ticks run. Templates: no allocation per tick.
  template <class Stop, class OnTick>
  long run(long max_ticks, Stop&& stop, OnTick&& on_tick) {
    for (long i = 0; i < max_ticks; ++i) {
      compute();
      const bool stopped = stop();
      if (stopped || i + 1 == max_ticks) sim->finishOracle();
      on_tick(i);
      if (stopped) return i + 1;
      advance();
    }
    return max_ticks;
  }
};

/// The four components of one experiment, built from a SystemConfig (analytic scene);
/// system/experiment.hpp builds them from an experiment file.
std::unique_ptr<Sim> makeSim(const SystemConfig& config);
std::unique_ptr<Track> makeTrack(const SystemConfig& config);
std::unique_ptr<Estimate> makeEstimate(const SystemConfig& config);
std::unique_ptr<CommandLaw> makeCommandLaw(const SystemConfig& config);
/// All four and their values.
ComponentLoop makeLoop(const SystemConfig& config);
/// The Algorithm 1 configuration the command law uses (paperFlowConfig with config's law,
/// period and duration).
FlowServoConfig flowConfigFor(const SystemConfig& config);
/// Ticks of a whole run: the exploratory motion, then duration / period + 1 servo ticks
/// (FlowServoLoop's count).
long runTicks(const SystemConfig& config);

}  // namespace deformservo
