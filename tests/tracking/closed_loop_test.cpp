// Algorithm 1 closed through the whole sensing chain: the TX-60 arm (resolver, eq 2), the
// analytic deformation of the paper's scenes (eq 3), the rendered camera images and the KLT
// tracker. The loop sees only tracked pixels and the arm's x; it must still converge.

#include <cmath>

#include <gtest/gtest.h>

#include <deformservo/camera/renderer.hpp>
#include <deformservo/estimation/registry.hpp>
#include <deformservo/model/analytic_scenes.hpp>
#include <deformservo/robot/arm.hpp>
#include <deformservo/servo/paper_setups.hpp>
#include <deformservo/tracking/klt_tracker.hpp>

namespace deformservo {
namespace {

/// Scene coordinates are the robot base frame shifted by `offset`, which brings the scenes'
/// workspace in front of the TX-60 (x_arm = x_scene + offset).
const Vec3 kOffset(-0.10, -0.05, 0.45);

class RobotCameraPlant final : public ServoPlant {
 public:
  RobotCameraPlant(const AnalyticScene& scene, double fps, double noise)
      : plant_(scene.plant),
        clock_(fps),
        renderer_(pinholeCamera(scene.rig), renderConfig(noise)),
        arm_(armAt(scene.x0 + kOffset), startPosture(scene.x0 + kOffset)),
        tracker_(trackerFor(scene)) {}

  int markerCount() const override { return plant_.markerCount(); }

  void measure(Vec3& x, VecX& s, MarkerMask& valid) override {
    x = arm_.arm().x() - kOffset;
    if (clock_.due(t_)) {
      markers_.resize(static_cast<std::size_t>(plant_.markerCount()));
      for (int i = 0; i < plant_.markerCount(); ++i)
        markers_[static_cast<std::size_t>(i)] = plant_.point(i, x);
      renderer_.render(markers_, image_);
      TrackerFrame f;
      f.time = t_;
      f.image = &image_;
      tracker_.track(f, last_);
      for (int i = 0; i < plant_.markerCount(); ++i) {
        if (!last_.valid[static_cast<std::size_t>(i)]) {
          ++invalid_;
          continue;
        }
        const double e =
            (last_.s.segment<2>(2 * i) - renderer_.truth().pixels[static_cast<std::size_t>(i)])
                .norm();
        worst_tracking_ = std::max(worst_tracking_, e);
      }
    }
    s = last_.s;
    valid = last_.valid;
  }

  void command(const Vec3& v, double dt) override {
    arm_.command(v, dt);
    const JointVector& c = arm_.resolver().config().joint_velocity_limits;
    worst_ratio_ = std::max(worst_ratio_, (arm_.omega().cwiseAbs().array() / c.array()).maxCoeff());
    nan_ = nan_ || !arm_.omega().allFinite();
    t_ += dt;
  }

  Vec3 sceneX() const { return arm_.arm().x() - kOffset; }
  double worstJointRatio() const { return worst_ratio_; }
  double worstTrackingError() const { return worst_tracking_; }
  long invalidSamples() const { return invalid_; }
  bool sawNaN() const { return nan_; }
  const CartesianArm& arm() const { return arm_; }

 private:
  static RenderConfig renderConfig(double noise) {
    RenderConfig c;
    c.noise_std = noise;
    c.background_level = 190;  // markers on the object, which fills the view
    c.noise_seed = 7;
    return c;
  }
  static ArmKinematics armAt(const Vec3&) {
    ArmModel m = ArmModel::tx60();
    m.flange_T_tool.translation() = Vec3(0, 0, 0.10);  // a 10 cm gripper
    return ArmKinematics(m);
  }
  static JointVector startPosture(const Vec3& x_arm) {
    Pose target = Pose::Identity();
    target.linear() = Eigen::AngleAxisd(3.14159265358979323846, Vec3::UnitX()).matrix();  // down
    target.translation() = x_arm;
    JointVector seed;
    seed << 0.2, 0.3, 1.6, 0.0, 1.2, 0.0;
    const IkResult r = solveInverseKinematics(armAt(x_arm), target, seed);
    if (!r.converged) throw std::runtime_error("start pose unreachable");
    return r.q;
  }
  static KltTrackerConfig trackerFor(const AnalyticScene& scene) {
    KltTrackerConfig c;
    const VecX s0 = scene.plant.pixels(scene.x0);
    for (int i = 0; i < scene.plant.markerCount(); ++i)
      c.initial_pixels.emplace_back(s0(2 * i) + 2.0, s0(2 * i + 1) - 1.5);  // approximate
    return c;
  }

  AnalyticPlant plant_;
  FrameClock clock_;
  MarkerRenderer renderer_;
  CartesianArm arm_;
  KltTracker tracker_;
  std::vector<Vec3> markers_;
  cv::Mat image_;
  MarkerMeasurement last_;
  double t_ = 0.0, worst_ratio_ = 0.0, worst_tracking_ = 0.0;
  long invalid_ = 0;
  bool nan_ = false;
};

struct LoopCase {
  const char* scene;
  double fps;
};

class RobotCameraLoop : public ::testing::TestWithParam<LoopCase> {};

TEST_P(RobotCameraLoop, FlowControllerConvergesOnTrackedImages) {
  const LoopCase& lc = GetParam();
  const AnalyticScene scene = makeAnalyticScene(lc.scene);
  ASSERT_LT((pinholeCamera(scene.rig).perspective().M() - scene.plant.camera().M()).norm(), 1e-9);
  RobotCameraPlant plant(scene, lc.fps, 2.0);
  auto estimator = makeEstimator("perspective", scene.plant.markerCount());
  FlowServoConfig cfg = paperFlowConfig(scene.features, LawKind::kDynamic);
  FlowServoLoop loop(scene.features, scene.y_star, *estimator, cfg);
  const ServoResult res = loop.run(plant);
  // The true deformation at the end, from the analytic pixels at the arm's final position.
  const VecX y_true = scene.features.value(scene.plant.pixels(plant.sceneX()));
  std::printf(
      "[  STATS   ] %s at %.0f fps: converged %d after %.2f s, |dy| tracked %.4f, "
      "true %.4f; worst tracking error %.3f px; max |omega_i|/c_i %.3f\n",
      lc.scene, lc.fps, res.converged, res.settle_time, res.final_error_norm,
      (y_true - scene.y_star).norm(), plant.worstTrackingError(), plant.worstJointRatio());
  EXPECT_TRUE(res.converged);
  EXPECT_FALSE(res.non_finite_command);
  EXPECT_FALSE(plant.sawNaN());
  EXPECT_LE(plant.worstJointRatio(), 1.0 + 1e-12);  // eq 2 on every joint, every tick
  EXPECT_EQ(plant.invalidSamples(), 0);
  EXPECT_LT(plant.worstTrackingError(), 0.3);
  EXPECT_LT((y_true - scene.y_star).norm(), 3.0 * cfg.small_val + 0.02 * scene.y_star.norm());
}

INSTANTIATE_TEST_SUITE_P(Scenes, RobotCameraLoop,
                         // The paper's webcam rate, and a camera at the servo rate.
                         ::testing::Values(LoopCase{"beam", 30.0}, LoopCase{"point", 30.0},
                                           LoopCase{"point", 250.0}),
                         [](const auto& param_info) {
                           return std::string(param_info.param.scene) + "_" +
                                  std::to_string(static_cast<int>(param_info.param.fps)) + "fps";
                         });

}  // namespace
}  // namespace deformservo
