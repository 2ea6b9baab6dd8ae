#pragma once
// Experiment files (config/*.yaml, format in docs/experiments.md): which scene and plant, the
// camera, tracker, features, target, estimator, controller, robot, timing and outputs of one
// servo run, or of a comparison of several runs that differ in a few keys. Loaded strictly:
// every error names the file, the line and the dotted key path.

#include <optional>
#include <string>
#include <vector>

#include <deformservo/config/scene.hpp>
#include <deformservo/config/yaml.hpp>
#include <deformservo/control/adaptive.hpp>
#include <deformservo/control/pseudo_inverse.hpp>
#include <deformservo/core/types.hpp>
#include <deformservo/estimation/filter.hpp>
#include <deformservo/features/feature.hpp>
#include <deformservo/features/geometry.hpp>
#include <deformservo/robot/arm.hpp>
#include <deformservo/servo/loops.hpp>
#include <deformservo/tracking/factory.hpp>
#include <deformservo/transport/messages.hpp>

namespace deformservo::runner {

/// What the end-effector acts on.
enum class PlantKind {
  kBullet,    ///< the Bullet soft body of the scene file (physics)
  kAnalytic,  ///< core's analytic stand-in of the scene (eqs 3, 6), named by the scene's name
};

/// One entry of `features`: a type of the feature registry (features/registry.hpp).
struct FeatureSpec {
  std::string type = "point";  ///< FeatureEntry::name
  std::vector<int> markers;    ///< FeatureEntry::markers ids, e.g. an angle's from first to second
  std::vector<std::string> options;  ///< one value per FeatureEntry::options, in its order
};

/// Exactly one of the three ways of giving y*.
struct TargetSpec {
  /// y* itself (h values in the features' units).
  std::optional<VecX> y_star;
  /// An end-effector displacement (m): y* is read on a copy of the plant moved by it, so it is
  /// reachable by construction.
  std::optional<Vec3> displacement;
  /// Analytic plant only: the stand-in's own target, which reproduces the paper's Delta y(0).
  bool scene_target = false;
  double ramp = 2.0;    ///< s over which the copy is moved (displacement)
  double settle = 2.0;  ///< s it is held there before y* is read
};

struct TrackerSpec {
  TrackerKind type = TrackerKind::kIdeal;
  double noise = 0.0;         ///< px, ideal tracker: Gaussian noise per coordinate
  double dropout = 0.0;       ///< ideal tracker: probability a marker is not reported
  int delay_frames = 0;       ///< ideal tracker
  MarkerOcclusion occlusion;  ///< ideal tracker: one marker hidden for a while
  double image_noise = 0.0;   ///< grey levels, rendered images (KLT and video)
};

struct EstimatorSpec {
  std::string type = "perspective";  ///< perspective | broyden | affine | none (adaptive law)
  /// perspective: Gamma_1's N_j diagonal (eq 68), 11 values; broyden: Gamma_B; affine: Gamma_A.
  std::vector<double> gamma;
};

struct ControllerSpec {
  LawKind law = LawKind::kDynamic;
  double Ky = 3.0;  ///< eq 69 (1/s^2)
  /// eq 36 damping, D = D I (1/s); empty: the paper's, 10 (sec 6.3) or 5 for a point (6.5).
  std::optional<double> D;
  std::optional<VecX> alpha;         ///< eq 69 saturation per row; default sec 6.3/6.5 bounds
  double lambda = 0.4;               ///< eq 73 (1/s)
  double flow_gamma = 30.0;          ///< eq 70 (1/s)
  RateObserverConfig sdot_observer;  ///< s-dot from the pixels: eq 70's filtered difference or
                                     ///< a Kalman velocity observer
  Vec3 exploration_speed = Vec3::Constant(0.01);  ///< Algorithm 1 step 1 (m/s)
  double exploration_period = 2.0;                ///< s; 0 skips it
  PseudoInverseConfig pinv;
  ReexcitationConfig reexcite;  ///< Algorithm 1's re-excitation near rank loss (off by default)
  // Adaptive law (Algorithm 2).
  double ks = 3e-5;
  double K2 = 300.0;
  Vec11 Gamma2 = Vec11::Zero();  ///< set from the paper's diagonal by the loader
  /// `Gamma2: preconditioned`: Gamma_2 = rate (sum_j W_j^T K_2 W_j)^-1 (AdaptiveControllerConfig).
  bool Gamma2_preconditioned = false;
  double adaptation_rate = 2.0;  ///< 1/s, with Gamma2: preconditioned
  bool theta0_fit = false;       ///< `theta0: fit` (Remark 8) instead of section 5.4's small values
  std::vector<Vec3> samples;     ///< offline sample offsets from x(0), m (P >= 6)
  double approach_gain = 2.0;    ///< 1/s
  int waypoints = 1;             ///< partitioned trajectory (AdaptiveServoConfig::waypoints)
  // Feed-forward path: x(t) = x0 + amplitude_j sin(2 pi t / period_j) per axis.
  Vec3 amplitude = Vec3::Zero();             ///< m
  Vec3 path_period = Vec3(12.0, 9.0, 15.0);  ///< s
};

struct RobotSpec {
  ArmKind arm = ArmKind::kIdeal;
  Vec3 velocity_limits = Vec3::Constant(0.05);  ///< c_i of eq 2 on v (m/s)
  bool clip = false;                            ///< eq 2 by clipping each axis (else scaling)
  /// TX-60 base frame = scene frame + offset (m).
  Vec3 base_offset = Vec3(-0.10, -0.05, 0.45);
  double joint_velocity_limit = 1.0;  ///< rad/s, c_i of eq 2 on every joint (TX-60)
};

struct OutputSpec {
  bool trace = true;  ///< trace.csv
  bool log = true;    ///< run.lcmlog
  bool plots = true;  ///< PNGs by tools/plot_run.py (and plot_compare.py)
  bool video = true;  ///< video.avi with the overlays
  double video_fps = 30.0;
  /// s between two oracle Jacobians for jacobian_rel_error (Bullet: finite differences on a
  /// copy of the state, costly); 0 = none. The analytic plant's oracle is exact and cheap.
  double oracle_period = 1.0;
  /// The Bullet oracle holds each displaced state its fixed 75 ticks (false, OracleConfig{}) or
  /// until the markers settle (true, OracleConfig::settled(): up to 2000 ticks).
  bool oracle_settled = false;
  /// The camera frames in run.lcmlog (log_images: jpeg | png | raw | none, log_image_every).
  ImageLogPolicy log_images;
};

/// One member of a comparison: a name and overrides of the base experiment.
struct MemberSpec {
  std::string name;
  std::vector<std::string> overrides;  ///< "a.b=VALUE"
};

struct ExperimentSpec {
  std::string name;
  std::string description;
  std::string file;        ///< the experiment file
  std::string scene_file;  ///< resolved path
  /// "a.b=VALUE" overrides of the scene file (the experiment's scene_set), applied before the
  /// scene is validated.
  std::vector<std::string> scene_overrides;
  config::SceneSpec scene;  ///< loaded, with the camera overrides and the period applied
  PlantKind plant = PlantKind::kBullet;
  TrackerSpec tracker;
  std::vector<FeatureSpec> features;
  TargetSpec target;
  EstimatorSpec estimator;
  ControllerSpec controller;
  RobotSpec robot;
  double period = 0.004;    ///< s
  double duration = 30.0;   ///< s, longest servo phase
  double small_val = 5e-3;  ///< stop threshold on ||dy||
  double hold = 0.4;        ///< s the plant settles, arm still, before the run starts
  std::uint64_t seed = 1;
  OutputSpec outputs;
  /// Comparison: members and which quantity they differ in ("controller" | "estimator").
  std::vector<MemberSpec> members;
  std::string compare_by;
  /// The overrides given on the command line (applied to the base and every member).
  std::vector<std::string> overrides;

  bool isComparison() const { return !members.empty(); }
  /// The feature stack of `features` (k = the scene's markers).
  FeatureStack featureStack() const;
  int featureDimension() const;
};

/// Loads and validates an experiment file after applying the "a.b.c=VALUE" overrides. Throws
/// config::ConfigError naming the file, line and key on any invalid, missing or unknown entry.
ExperimentSpec loadExperiment(const std::string& path,
                              const std::vector<std::string>& overrides = {});
/// The experiment of one comparison member: the base file with the member's overrides, then
/// the command line's. Its name is "<experiment>/<member>".
ExperimentSpec loadMember(const ExperimentSpec& base, const MemberSpec& member);
/// Validates a parsed document (e.g. from a string in a test); relative scene paths are taken
/// from `base_dir`.
ExperimentSpec parseExperiment(const YAML::Node& root, const config::Source& source,
                               const std::string& base_dir);

/// Writes `file` with `overrides` applied as a self-contained experiment file at `path`: the
/// scene by absolute path, `name` as its name, no compare section. `deformservo run PATH`
/// then runs exactly that experiment. Throws config::ConfigError on bad input and
/// std::runtime_error when the file cannot be written.
void writeExperimentFile(const std::string& file, const std::vector<std::string>& overrides,
                         const std::string& name, const std::string& path);

const char* toString(PlantKind v);

}  // namespace deformservo::runner
