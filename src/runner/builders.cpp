#include <filesystem>
#include <limits>
#include <stdexcept>

#include <deformservo/core/check.hpp>
#include <deformservo/estimation/affine_estimator.hpp>
#include <deformservo/estimation/broyden.hpp>
#include <deformservo/estimation/flow_estimator.hpp>
#include <deformservo/model/analytic_scenes.hpp>
#include <deformservo/runner/builders.hpp>
#include <deformservo/runner/child_process.hpp>
#include <deformservo/servo/paper_setups.hpp>

namespace deformservo::runner {

namespace fs = std::filesystem;

Rig makeRig(const ExperimentSpec& e) {
  Rig rig;
  if (e.plant == PlantKind::kBullet) {
    rig.pinhole = pinholeCamera(e.scene.camera);
  } else {
    rig.pinhole = pinholeCamera(makeAnalyticScene(e.scene.name).rig);
  }
  rig.frame_rate = e.scene.camera.frame_rate;
  return rig;
}

void projectMarkers(const Rig& rig, const std::vector<Vec3>& r, VecX& s) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  const CameraIntrinsics& K = rig.pinhole.intrinsics();
  for (std::size_t i = 0; i < r.size(); ++i) {
    const Eigen::Index j = 2 * static_cast<Eigen::Index>(i);
    Vec2 p(kNaN, kNaN);
    if (rig.perspective().depth(r[i]) > 1e-6) {
      p = rig.perspective().project(r[i]);
      if (!(p.x() >= 0 && p.x() < K.width && p.y() >= 0 && p.y() < K.height)) p.setConstant(kNaN);
    }
    s.segment<2>(j) = p;
  }
}

RunImages::RunImages(const ExperimentSpec& e, const Rig& rig, const VecX& target_pixels,
                     const std::string& video_path)
    : klt_(e.tracker.type == TrackerKind::kKlt), clock_(rig.frame_rate) {
  const bool video = !video_path.empty();
  if (klt_ || video) {
    RenderConfig rc;
    rc.noise_std = e.tracker.image_noise;
    rc.noise_seed = e.seed;
    rc.frame_rate = rig.frame_rate;
    renderer_.emplace(rig.pinhole, rc);
  }
  if (video) {
    VideoConfig vc;
    vc.frame_rate = e.outputs.video_fps;
    for (const FeatureSpec& f : e.features) {
      for (std::size_t j = 1; j < f.markers.size(); ++j) {
        vc.style.lines.emplace_back(f.markers[j - 1], f.markers[j]);
      }
    }
    const CameraIntrinsics& K = rig.pinhole.intrinsics();
    video_.emplace(video_path, cv::Size(K.width, K.height), vc);
    video_clock_.emplace(e.outputs.video_fps);
    target_pixels_ = target_pixels;
  }
}

RunImages::Due RunImages::due(double t) {
  Due d;
  d.tracker = clock_.due(t);
  d.video = video_clock_ && video_clock_->due(t);
  return d;
}

void RunImages::render(const Due& d, const std::vector<Vec3>& markers) {
  if ((d.tracker && klt_) || d.video) renderer_->render(markers, image_);
}

void RunImages::writeVideo(const VecX& s, const MarkerMask& valid) {
  if (video_) video_->write(image_, s, &valid, target_pixels_);
}

FlowServoConfig flowConfig(const ExperimentSpec& e, const FeatureStack& f) {
  const ControllerSpec& c = e.controller;
  FlowServoConfig cfg =
      paperFlowConfig(f, c.law == LawKind::kStatic ? LawKind::kStatic : LawKind::kDynamic);
  cfg.dt = e.period;
  cfg.duration = e.duration;
  cfg.small_val = e.small_val;
  cfg.v_slow = c.exploration_speed;
  cfg.init_period = c.exploration_period;
  cfg.flow_gamma = c.flow_gamma;
  cfg.sdot_observer = c.sdot_observer;
  cfg.velocity_limits = e.robot.velocity_limits;
  cfg.saturation = e.robot.clip ? SaturationMode::kClamp : SaturationMode::kScale;
  cfg.dynamic.potential.Ky = c.Ky;
  if (c.alpha) cfg.dynamic.potential.alpha = *c.alpha;
  if (c.D) cfg.dynamic.D = *c.D * MatX::Identity(f.dimension(), f.dimension());
  cfg.dynamic.pinv = c.pinv;
  cfg.stat.lambda = c.lambda;
  cfg.stat.pinv = c.pinv;
  return cfg;
}

AdaptiveServoConfig adaptiveConfig(const ExperimentSpec& e) {
  const ControllerSpec& c = e.controller;
  AdaptiveServoConfig cfg = paperAdaptiveConfig();
  cfg.dt = e.period;
  cfg.duration = e.duration;
  cfg.small_val = e.small_val;
  cfg.sample_offsets = c.samples;
  cfg.approach_gain = c.approach_gain;
  cfg.velocity_limits = e.robot.velocity_limits;
  cfg.saturation = e.robot.clip ? SaturationMode::kClamp : SaturationMode::kScale;
  cfg.controller.ks = c.ks;
  cfg.controller.K2 = VecX::Constant(1, c.K2);
  cfg.controller.Gamma2 = c.Gamma2;
  return cfg;
}

FeedForwardConfig feedForwardConfig(const ExperimentSpec& e) {
  const ControllerSpec& c = e.controller;
  FeedForwardConfig cfg;
  cfg.dt = e.period;
  cfg.duration = e.duration;
  cfg.v_slow = c.exploration_speed;
  cfg.init_period = c.exploration_period;
  cfg.flow_gamma = c.flow_gamma;
  cfg.sdot_observer = c.sdot_observer;
  cfg.velocity_limits = e.robot.velocity_limits;
  cfg.saturation = e.robot.clip ? SaturationMode::kClamp : SaturationMode::kScale;
  cfg.amplitude = c.amplitude;
  cfg.period = c.path_period;
  return cfg;
}

long explorationTicks(const ExperimentSpec& e) {
  return ExplorationMotion(e.controller.exploration_speed, e.controller.exploration_period,
                           e.period)
      .ticks();
}

ArmKinematics armKinematics(const ExperimentSpec&) { return ArmKinematics(); }

ResolverConfig resolverConfig(const ExperimentSpec& e) {
  ResolverConfig rc;
  rc.joint_velocity_limits = armKinematics(e).model().qdot_max.cwiseMin(
      JointVector::Constant(e.robot.joint_velocity_limit));
  return rc;
}

TrackerSettings trackerSettings(const ExperimentSpec& e, const Rig& rig, const VecX& truth0) {
  const int k = static_cast<int>(truth0.size() / 2);
  TrackerSettings ts;
  ts.markers = k;
  ts.kind = e.tracker.type;
  ts.ideal.noise_std = e.tracker.noise;
  ts.ideal.dropout_rate = e.tracker.dropout;
  ts.ideal.delay_frames = e.tracker.delay_frames;
  ts.ideal.seed = e.seed;
  ts.ideal.width = rig.pinhole.intrinsics().width;
  ts.ideal.height = rig.pinhole.intrinsics().height;
  if (ts.kind == TrackerKind::kKlt) {
    for (int i = 0; i < k; ++i) ts.klt.initial_pixels.push_back(truth0.segment<2>(2 * i));
  }
  return ts;
}

void writePlots(const ExperimentSpec& e, const RunOptions& o, RunOutcome& out) {
  if (!e.outputs.plots) return;
  if (o.python.empty() || o.tools_dir.empty()) {
    out.notes.push_back("plots skipped: no Python with matplotlib configured");
    return;
  }
  const bool adaptive = e.controller.law == LawKind::kAdaptive;
  if (!runChild(o.python,
                {o.tools_dir + "/plot_run.py", o.out_dir, "--out", o.out_dir, "--title", e.name,
                 "--phase", adaptive ? "servo" : "all"},
                {o.out_dir + "/plots.txt"})) {
    out.notes.push_back("tools/plot_run.py failed; see " + o.out_dir + "/plots.txt");
    return;
  }
  for (const char* p : {"error.png", "error_norm.png", "image_trajectory.png", "ee_position.png",
                        "velocity.png", "flow.png"}) {
    if (fs::exists(o.out_dir + "/" + p)) out.files.push_back(p);
  }
}

}  // namespace deformservo::runner
