#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <stdexcept>

#include <Eigen/Geometry>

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

void RunImages::render(const Due& d, const std::vector<Vec3>& markers,
                       const std::vector<Facet>* facets) {
  if (!needsImage(d)) return;
  SceneView view;
  view.markers = &markers;
  view.facets = facets;
  renderer_->render(view, image_);
}

namespace {

/// The six faces of the box [lo, hi] (world, m), outward.
void boxFacets(const Vec3& lo, const Vec3& hi, double albedo, std::vector<Facet>& out) {
  auto corner = [&](int bx, int by, int bz) {
    return Vec3(bx ? hi.x() : lo.x(), by ? hi.y() : lo.y(), bz ? hi.z() : lo.z());
  };
  static const int kFaces[6][4][3] = {
      {{0, 0, 0}, {0, 0, 1}, {0, 1, 1}, {0, 1, 0}}, {{1, 0, 0}, {1, 1, 0}, {1, 1, 1}, {1, 0, 1}},
      {{0, 0, 0}, {1, 0, 0}, {1, 0, 1}, {0, 0, 1}}, {{0, 1, 0}, {0, 1, 1}, {1, 1, 1}, {1, 1, 0}},
      {{0, 0, 0}, {0, 1, 0}, {1, 1, 0}, {1, 0, 0}}, {{0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}}};
  for (const auto& f : kFaces) {
    Facet F;
    F.n = 4;
    F.albedo = albedo;
    for (int j = 0; j < 4; ++j)
      F.v[static_cast<std::size_t>(j)] = corner(f[j][0], f[j][1], f[j][2]);
    out.push_back(F);
  }
}

/// A fixed texture: an albedo in [0.95, 1] per surface triangle (a hash of its index).
double triangleAlbedo(std::size_t t) {
  std::uint64_t h = static_cast<std::uint64_t>(t) * 0x9E3779B97F4A7C15ULL;
  h ^= h >> 31;
  h *= 0xBF58476D1CE4E5B9ULL;
  h ^= h >> 29;
  return 0.95 + 0.05 * static_cast<double>(h >> 11) * 0x1.0p-53;
}

}  // namespace

void sceneFacets(const plant::SoftBodyPlant& plant, std::vector<Facet>& out) {
  out.clear();
  const plant::TetMesh& mesh = plant.mesh();
  for (std::size_t t = 0; t < mesh.surface.size(); ++t) {
    Facet F;
    for (int j = 0; j < 3; ++j)
      F.v[static_cast<std::size_t>(j)] = plant.node(mesh.surface[t][static_cast<std::size_t>(j)]);
    F.albedo = triangleAlbedo(t);
    out.push_back(F);
  }
  const config::SceneSpec& scene = plant.scene();
  const config::EffectorSpec& tool = scene.effector;
  const Vec3 d = plant.endEffector() - scene.x0();  // the tool translates with x
  constexpr double kToolAlbedo = 0.4;
  if (tool.type == config::EffectorType::kRod) {
    const Vec3 a = tool.rod_axis.normalized();
    const Vec3 tip = scene.x0() + d;
    const Vec3 u = a.unitOrthogonal(), w = a.cross(u);  // u x w = a: sides face outward
    constexpr int kSides = 8;
    constexpr double kStep = 2.0 * 3.14159265358979323846 / kSides;
    for (int j = 0; j < kSides; ++j) {
      const Vec3 r0 = tool.rod_radius * (std::cos(j * kStep) * u + std::sin(j * kStep) * w);
      const Vec3 r1 =
          tool.rod_radius * (std::cos((j + 1) * kStep) * u + std::sin((j + 1) * kStep) * w);
      Facet F;
      F.n = 4;
      F.albedo = kToolAlbedo;
      F.v = {tip + r0, tip + r1, tip + r1 + tool.rod_length * a, tip + r0 + tool.rod_length * a};
      out.push_back(F);
    }
  } else {
    // Jaws 1 cm thick either side of the held box along y, 3 mm beyond it in x; a 1.5 cm palm.
    const Vec3 lo = scene.object.centre + tool.region.min + d;
    const Vec3 hi = scene.object.centre + tool.region.max + d;
    constexpr double kJaw = 0.01, kLip = 0.003, kPalm = 0.015;
    boxFacets(Vec3(lo.x() - kLip, lo.y() - kJaw, lo.z()), Vec3(hi.x() + kLip, lo.y(), hi.z()),
              kToolAlbedo, out);
    boxFacets(Vec3(lo.x() - kLip, hi.y(), lo.z()), Vec3(hi.x() + kLip, hi.y() + kJaw, hi.z()),
              kToolAlbedo, out);
    boxFacets(Vec3(lo.x() - kLip, lo.y() - kJaw, lo.z() - kPalm),
              Vec3(hi.x() + kLip, hi.y() + kJaw, lo.z()), kToolAlbedo, out);
  }
}

void RunImages::writeVideo(const VecX& s, const MarkerMask& valid, const VideoCaption& caption) {
  if (video_) video_->write(image_, s, &valid, target_pixels_, caption);
}

RunSummaryConfig summaryConfig(const ExperimentSpec& e, const FeatureStack& features) {
  RunSummaryConfig sc;
  sc.experiment = e.name;
  sc.controller = toString(e.controller.law);
  sc.estimator = e.estimator.type;
  sc.h = features.dimension();
  sc.dt = e.period;
  sc.threshold = e.small_val;
  for (int r = 0; r < sc.h; ++r) {
    sc.feature_names.push_back(features.coordinateName(r));
    sc.feature_units.emplace_back(features.unit(r));
  }
  sc.velocity_limits = e.robot.velocity_limits;
  sc.singular_threshold = e.controller.pinv.singular_threshold;
  return sc;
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
  cfg.reexcite = c.reexcite;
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
  cfg.waypoints = c.waypoints;
  cfg.velocity_limits = e.robot.velocity_limits;
  cfg.saturation = e.robot.clip ? SaturationMode::kClamp : SaturationMode::kScale;
  cfg.controller.ks = c.ks;
  cfg.controller.K2 = VecX::Constant(1, c.K2);
  cfg.controller.Gamma2 = c.Gamma2;
  cfg.controller.preconditioned = c.Gamma2_preconditioned;
  cfg.controller.rate = c.adaptation_rate;
  cfg.controller.theta0_fit = c.theta0_fit;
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
  ts.frame_rate = rig.frame_rate;
  ts.ideal.noise_std = e.tracker.noise;
  ts.ideal.dropout_rate = e.tracker.dropout;
  ts.ideal.delay_frames = e.tracker.delay_frames;
  ts.ideal.occlusion = e.tracker.occlusion;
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
