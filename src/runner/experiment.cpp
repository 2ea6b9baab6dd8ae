#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>

#include <Eigen/Geometry>
#include <Eigen/SVD>

#include <deformservo/core/check.hpp>
#include <deformservo/estimation/registry.hpp>
#include <deformservo/features/registry.hpp>
#include <deformservo/model/analytic_scenes.hpp>
#include <deformservo/runner/experiment.hpp>
#include <deformservo/transport/translation.hpp>

namespace deformservo::runner {

using config::ConfigError;
using config::MapReader;

namespace {

/// Letters, digits, '_', '-' and '.': a name that is also a directory name.
// A name that is one path component: a file system takes at most 255 bytes.
bool isPlainName(const std::string& s) {
  if (s.empty() || s == "." || s == ".." || s.size() > 200) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_' || c == '-' || c == '.';
  });
}

std::string scalarText(const YAML::Node& n) {
  if (n.IsScalar()) return "'" + n.Scalar() + "'";
  if (n.IsSequence()) return "a sequence";
  if (n.IsMap()) return "a map";
  return "nothing";
}

/// A sequence of [x, y, z] triples (m).
std::vector<Vec3> readVec3List(const MapReader& r, const std::string& key) {
  r.check(r.has(key), key, "missing key");
  const YAML::Node v = r.node()[key];
  r.check(v.IsSequence(), key, "expected a sequence of [x, y, z] triples, got " + scalarText(v));
  std::vector<Vec3> out;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const YAML::Node e = v[i];
    Vec3 p;
    bool ok = e.IsSequence() && e.size() == 3;
    for (int j = 0; ok && j < 3; ++j) {
      try {
        p(j) = e[j].as<double>();
        ok = std::isfinite(p(j));
      } catch (const YAML::Exception&) {
        ok = false;
      }
    }
    r.check(ok, key,
            "element " + std::to_string(i) + ": expected [x, y, z] numbers, got " + scalarText(e));
    out.push_back(p);
  }
  return out;
}

std::vector<std::string> readStringList(const MapReader& r, const std::string& key) {
  r.check(r.has(key), key, "missing key");
  const YAML::Node v = r.node()[key];
  r.check(v.IsSequence(), key, "expected a sequence of strings, got " + scalarText(v));
  std::vector<std::string> out;
  for (std::size_t i = 0; i < v.size(); ++i) {
    r.check(v[i].IsScalar(), key, "element " + std::to_string(i) + ": expected a string");
    out.push_back(v[i].Scalar());
  }
  return out;
}

std::vector<int> readIntList(const MapReader& r, const std::string& key) {
  const std::vector<double> d = r.required<std::vector<double>>(key);
  std::vector<int> out;
  for (double x : d) {
    r.check(x == std::floor(x) && x >= 0 && x < 1e6, key,
            "expected marker ids (integers >= 0), got " + describe(x));
    out.push_back(static_cast<int>(x));
  }
  return out;
}

Vec3 positiveVec3(const MapReader& r, const std::string& key, const Vec3& fallback,
                  bool allow_zero) {
  const Vec3 v = r.optional<Vec3>(key, fallback);
  const bool ok = v.allFinite() && (allow_zero ? (v.array() >= 0).all() : (v.array() > 0).all());
  r.check(ok, key, allow_zero ? "expected three numbers >= 0" : "expected three numbers > 0");
  return v;
}

FeatureSpec readFeature(const MapReader& r, int k) {
  FeatureSpec f;
  std::vector<std::string> types;
  for (const FeatureEntry& x : featureRegistry()) types.push_back(x.name);
  f.type = r.choice("type", types);
  const FeatureEntry& entry = findFeature(f.type);
  const char* key = entry.markers == 1 ? "marker" : "markers";
  if (entry.markers == 1) {
    f.markers = {r.integer(key, 0, 1 << 20)};
  } else {
    f.markers = readIntList(r, key);
    const auto need = static_cast<std::size_t>(entry.markers);
    r.check(f.markers.size() == need, key,
            describe("a ", f.type, " needs ", need, " marker ids, got ", f.markers.size()));
    std::vector<int> sorted = f.markers;
    std::sort(sorted.begin(), sorted.end());
    r.check(std::adjacent_find(sorted.begin(), sorted.end()) == sorted.end(), "markers",
            "marker ids must be distinct");
  }
  for (int m : f.markers) {
    r.check(
        m < k, key,
        describe("marker ", m, " does not exist: the scene has ", k, " markers (0..", k - 1, ")"));
  }
  for (const FeatureOption& o : entry.options)
    f.options.push_back(r.choice(o.key, o.values.front(), o.values));
  r.finish();
  return f;
}

int dimensionOf(const std::vector<FeatureSpec>& fs) {
  int h = 0;
  for (const FeatureSpec& f : fs) h += findFeature(f.type).dimension;
  return h;
}

void readController(const MapReader& r, ExperimentSpec& e) {
  ControllerSpec& c = e.controller;
  const std::string law = r.choice("law", {"dynamic", "static", "adaptive", "feedforward"});
  c.law = law == "dynamic"    ? LawKind::kDynamic
          : law == "static"   ? LawKind::kStatic
          : law == "adaptive" ? LawKind::kAdaptive
                              : LawKind::kFeedForward;
  const int h = dimensionOf(e.features);
  // Every key is read (so none is reported unknown) but only those of the law matter.
  c.Ky = r.number("Ky", c.Ky, 0.0, 1e6, true);
  if (r.has("D")) c.D = r.number("D", 0.0, 1e6, true);
  if (r.has("alpha")) {
    const std::vector<double> a = r.required<std::vector<double>>("alpha");
    r.check(static_cast<int>(a.size()) == h, "alpha",
            describe("expected ", h, " saturation bounds (one per feature row), got ", a.size()));
    for (double x : a) r.check(x > 0 && std::isfinite(x), "alpha", "bounds must be > 0");
    c.alpha = Eigen::Map<const VecX>(a.data(), static_cast<Eigen::Index>(a.size()));
  }
  c.lambda = r.number("lambda", c.lambda, 0.0, 1e6, true);
  c.flow_gamma = r.number("flow_gamma", c.flow_gamma, 0.0, 1e6, true);
  if (auto o = r.optionalMap("sdot_observer")) {
    c.sdot_observer.kind = o->choice("type", {"difference", "kalman"}) == "kalman"
                               ? RateObserverKind::kKalman
                               : RateObserverKind::kFilteredDifference;
    c.sdot_observer.accel_sd = o->number("accel", c.sdot_observer.accel_sd, 0.0, 1e9, true);
    c.sdot_observer.noise_sd = o->number("noise", c.sdot_observer.noise_sd, 0.0, 1e6, true);
    o->finish();
  }
  if (auto ex = r.optionalMap("exploration")) {
    c.exploration_speed = positiveVec3(*ex, "speed", c.exploration_speed, true);
    c.exploration_period = ex->number("period", c.exploration_period, 0.0, 600.0);
    ex->finish();
  }
  if (auto p = r.optionalMap("pinv")) {
    c.pinv.singular_threshold =
        p->number("singular_threshold", c.pinv.singular_threshold, 0.0, 1.0, true, true);
    c.pinv.max_damping = p->number("max_damping", c.pinv.max_damping, 0.0, 1.0, true);
    p->finish();
  }
  if (auto x = r.optionalMap("reexcite")) {
    ReexcitationConfig& re = c.reexcite;
    re.after = x->number("after", re.after, 0.0, 600.0);
    re.shape = x->choice("shape", toString(re.shape), {"weak", "explore"}) == "explore"
                   ? ReexcitationConfig::Shape::kExploration
                   : ReexcitationConfig::Shape::kWeakDirection;
    re.speed = x->number("speed", re.speed, 0.0, 10.0, true);
    re.period = x->number("period", re.period, 0.0, 600.0, true);
    re.trigger =
        x->choice("trigger", toString(re.trigger), {"damped", "excitation"}) == "excitation"
            ? ReexcitationConfig::Trigger::kExcitation
            : ReexcitationConfig::Trigger::kDamped;
    re.window = x->number("window", re.window, 0.0, 600.0, true);
    re.min_excitation = x->number("min_excitation", re.min_excitation, 0.0, 1.0, true);
    x->finish();
  }
  c.ks = r.number("ks", c.ks, 0.0, 1.0, true);
  c.K2 = r.number("K2", c.K2, 0.0, 1e9, true);
  c.Gamma2 = AdaptiveControllerConfig{}.Gamma2;
  if (r.has("Gamma2") && r.node()["Gamma2"].IsScalar()) {
    // A list is the diagonal of eq 72; the one word, the preconditioned gain.
    r.check(r.required<std::string>("Gamma2") == "preconditioned", "Gamma2",
            "expected 2 gains, the 11 of eq 72, or the word preconditioned");
    c.Gamma2_preconditioned = true;
  } else if (r.has("Gamma2")) {
    const std::vector<double> g = r.required<std::vector<double>>("Gamma2");
    r.check(g.size() == 2 || g.size() == 11, "Gamma2",
            "expected 2 values (G C entries, the rest) or the 11 of eq 72");
    for (double x : g) r.check(x > 0 && std::isfinite(x), "Gamma2", "gains must be > 0");
    if (g.size() == 2) {
      c.Gamma2.head<6>().setConstant(g[0]);
      c.Gamma2.tail<5>().setConstant(g[1]);
    } else {
      for (int i = 0; i < 11; ++i) c.Gamma2(i) = g[static_cast<std::size_t>(i)];
    }
  }
  if (r.has("adaptation_rate")) {
    r.check(c.Gamma2_preconditioned, "adaptation_rate",
            "applies to `Gamma2: preconditioned` only (the diagonal Gamma2 gives its own rates)");
    c.adaptation_rate = r.number("adaptation_rate", 0.0, 1e4, true);
  }
  c.theta0_fit = r.choice("theta0", "small", {"small", "fit"}) == "fit";
  if (r.has("samples")) {
    c.samples = readVec3List(r, "samples");
    for (const Vec3& d : c.samples) {
      r.check(d.norm() < 0.5, "samples", "each sample offset must be shorter than 0.5 m");
    }
    if (c.samples.size() >= 6) {
      // Assumption 5.1: the offsets [x_j; 1] must span R^4 (not all on one plane).
      Eigen::MatrixXd W(4, static_cast<Eigen::Index>(c.samples.size()));
      for (std::size_t j = 0; j < c.samples.size(); ++j) {
        W.col(static_cast<Eigen::Index>(j)) << c.samples[j], 1.0;
      }
      const Eigen::JacobiSVD<Eigen::MatrixXd> svd(W);
      const auto& sv = svd.singularValues();
      r.check(sv(3) > 1e-6 * sv(0), "samples",
              "the sample offsets lie on one plane; Assumption 5.1 needs them spread in 3-D");
    }
  }
  c.approach_gain = r.number("approach_gain", c.approach_gain, 0.0, 100.0, true);
  c.waypoints = r.integer("waypoints", c.waypoints, 1, 1000);
  if (auto p = r.optionalMap("path")) {
    c.amplitude = positiveVec3(*p, "amplitude", c.amplitude, true);
    c.path_period = positiveVec3(*p, "period", c.path_period, false);
    p->finish();
  }
  if (c.law == LawKind::kAdaptive) {
    r.check(e.features.size() == 1 && e.features[0].type == "point", "law",
            "the adaptive law (Algorithm 2) servoes a single point feature (eq 42)");
    r.check(c.samples.size() >= 6, "samples",
            describe("the adaptive law needs P >= 6 offline samples (Assumption 5.1), got ",
                     c.samples.size()));
  }
  if (c.law == LawKind::kFeedForward) {
    r.check(c.amplitude.norm() > 0, "path", "feedforward needs a path with a nonzero amplitude");
  }
  r.finish();
}

}  // namespace

const char* toString(PlantKind v) { return v == PlantKind::kBullet ? "bullet" : "analytic"; }

int ExperimentSpec::featureDimension() const { return dimensionOf(features); }

FeatureStack ExperimentSpec::featureStack() const {
  FeatureStack f(scene.markerCount());
  for (const FeatureSpec& s : features) f.add(findFeature(s.type).make(s.markers, s.options));
  return f;
}

ExperimentSpec parseExperiment(const YAML::Node& root, const config::Source& source,
                               const std::string& base_dir) {
  const auto src = std::make_shared<const config::Source>(source);
  const MapReader r(root, src, "");
  // Unknown top-level keys first: a misspelt key is reported as such, not as a missing one.
  static const std::vector<std::string> kKeys = {
      "name",       "description", "scene",   "plant",   "period",   "duration", "small_val",
      "hold",       "seed",        "camera",  "tracker", "features", "target",   "estimator",
      "controller", "robot",       "outputs", "compare", "scene_set"};
  if (root.IsMap()) {
    for (const auto& kv : root) {
      r.check(kv.first.IsScalar(), "", "keys must be plain names, not sequences or maps");
      const std::string key = kv.first.Scalar();
      if (std::find(kKeys.begin(), kKeys.end(), key) == kKeys.end()) {
        std::string list;
        for (const std::string& k : kKeys) list += (list.empty() ? "" : ", ") + k;
        throw r.error(key, "unknown key; expected one of " + list);
      }
    }
  }
  ExperimentSpec e;
  e.file = source.file;
  e.overrides = source.overrides;
  e.name = r.required<std::string>("name");
  r.check(isPlainName(e.name), "name",
          "expected at most 200 letters, digits, '_', '-' or '.' (it names the output "
          "directory)");
  e.description = r.optional<std::string>("description", "");

  // Scene first: the features are checked against its markers.
  const std::string scene = r.required<std::string>("scene");
  std::filesystem::path sp(scene);
  if (sp.is_relative()) sp = std::filesystem::path(base_dir) / sp;
  e.scene_file = sp.lexically_normal().string();
  std::error_code ec;  // an overlong path is an answer too, not an exception
  r.check(std::filesystem::is_regular_file(e.scene_file, ec), "scene",
          "no such scene file: " + e.scene_file + " (paths are relative to the experiment file" +
              (ec ? "; " + ec.message() : std::string()) + ")");
  // scene_set: "a.b=VALUE" overrides of the scene file (material, mesh, ...), validated by the
  // scene's own reader; errors name the override.
  if (r.has("scene_set")) e.scene_overrides = readStringList(r, "scene_set");
  try {
    e.scene = config::loadScene(e.scene_file, e.scene_overrides);
  } catch (const ConfigError& err) {
    if (err.file() == e.scene_file) throw;            // the scene file itself
    const ConfigError at = r.error("scene_set", "");  // the experiment file's line of the key
    throw ConfigError(at.file(), at.line(), "scene_set." + err.key(),
                      err.what_expected() + " (an override of the scene " + e.scene_file + ")");
  }
  e.plant = r.choice("plant", "bullet", {"bullet", "analytic"}) == "bullet" ? PlantKind::kBullet
                                                                            : PlantKind::kAnalytic;
  if (e.plant == PlantKind::kAnalytic) {
    const bool known = e.scene.name == "beam" || e.scene.name == "foam" || e.scene.name == "point";
    r.check(known, "plant",
            "the analytic stand-ins exist for the scenes named beam, foam and point, not '" +
                e.scene.name + "'");
    // The stand-in's markers are the ones the features index.
    const int k_analytic = makeAnalyticScene(e.scene.name).plant.markerCount();
    r.check(k_analytic == e.scene.markerCount(), "plant",
            describe("the analytic stand-in of '", e.scene.name, "' has ", k_analytic,
                     " markers, the scene file ", e.scene.markerCount()));
  }

  e.period = r.number("period", e.period, 1e-4, 0.1);
  e.duration = r.number("duration", 0.0, 3600.0, true);
  e.small_val = r.number("small_val", 0.0, 1e6, true);
  e.hold = r.number("hold", e.hold, 0.0, 60.0);
  e.seed = r.optional<std::uint64_t>("seed", 1);
  e.scene.simulation.tick = e.period;  // the plant steps once per control tick

  if (auto c = r.optionalMap("camera")) {
    r.check(e.plant == PlantKind::kBullet, "camera",
            "the analytic stand-in has its own camera; camera settings need plant: bullet");
    config::readCamera(*c, &e.scene.camera, true);
  }

  if (auto t = r.optionalMap("tracker")) {
    e.tracker.type = trackerKindFromString(t->choice("type", "ideal", {"ideal", "klt"}));
    e.tracker.noise = t->number("noise", 0.0, 0.0, 100.0);
    e.tracker.dropout = t->number("dropout", 0.0, 0.0, 1.0, false, true);
    e.tracker.delay_frames = t->integer("delay_frames", 0, 0, 1000);
    e.tracker.image_noise = t->number("image_noise", 0.0, 0.0, 100.0);
    if (auto o = t->optionalMap("occlusion")) {
      t->check(e.tracker.type == TrackerKind::kIdeal, "occlusion",
               "an occlusion hides a marker from the ideal tracker (tracker.type: ideal)");
      e.tracker.occlusion.marker = o->integer("marker", 0, 1000);
      o->check(e.tracker.occlusion.marker < e.scene.markerCount(), "marker",
               describe("marker ", e.tracker.occlusion.marker, " does not exist: the scene has ",
                        e.scene.markerCount(), " markers"));
      e.tracker.occlusion.start = o->number("start", 0.0, 1e6);
      e.tracker.occlusion.duration = o->number("duration", 0.0, 1e6);
      o->finish();
    }
    t->finish();
  }

  const int k = e.scene.markerCount();
  const std::vector<MapReader> fs = config::readMapSequence(r, "features");
  r.check(!fs.empty(), "features", "expected at least one feature");
  for (const MapReader& f : fs) e.features.push_back(readFeature(f, k));
  const int h = dimensionOf(e.features);
  r.check(h <= 3, "features",
          describe("h = ", h, " feature rows; a 3-DOF end-effector servoes at most 3 (h <= 3)"));

  {
    const MapReader m = r.map("estimator");
    std::vector<std::string> types;
    for (const EstimatorEntry& x : estimatorRegistry()) types.push_back(x.name);
    types.push_back("none");
    e.estimator.type = m.choice("type", types);
    if (m.has("gamma")) {
      m.check(e.estimator.type != "none", "gamma", "the adaptive law has no estimator gains");
      const YAML::Node g = m.node()["gamma"];
      if (g.IsSequence()) {
        e.estimator.gamma = m.required<std::vector<double>>("gamma");
      } else {
        e.estimator.gamma = {m.number("gamma", 0.0, 1e9, true)};
      }
      const std::string why = findEstimator(e.estimator.type).gammaError(e.estimator.gamma);
      m.check(why.empty(), "gamma", why);
    }
    m.finish();
  }

  readController(r.map("controller"), e);
  if (e.controller.law == LawKind::kFeedForward && !r.has("target")) {
    e.target.displacement = Vec3::Zero();  // dy is then measured from the start
  } else {
    const MapReader t = r.map("target");
    int given = 0;
    if (t.has("y_star")) {
      const std::vector<double> y = t.required<std::vector<double>>("y_star");
      t.check(static_cast<int>(y.size()) == h, "y_star",
              describe("expected ", h, " values (one per feature row), got ", y.size()));
      for (double v : y) {
        t.check(std::isfinite(v) && std::abs(v) < 1e5, "y_star",
                "values must be finite and of a feature's size (|y*| < 1e5)");
      }
      e.target.y_star = Eigen::Map<const VecX>(y.data(), h);
      ++given;
    }
    if (t.has("displacement")) {
      const Vec3 d = t.required<Vec3>("displacement");
      t.check(d.allFinite() && d.norm() < 0.5, "displacement", "expected |d| < 0.5 m");
      e.target.displacement = d;
      ++given;
    }
    if (t.has("scene_target")) {
      e.target.scene_target = t.required<bool>("scene_target");
      t.check(!e.target.scene_target || e.plant == PlantKind::kAnalytic, "scene_target",
              "only the analytic plant has a built-in target (use displacement or y_star)");
      given += e.target.scene_target ? 1 : 0;
    }
    t.check(given == 1, "y_star", "give exactly one of y_star, displacement or scene_target: true");
    e.target.ramp = t.number("ramp", e.target.ramp, 0.0, 60.0, true);
    e.target.settle = t.number("settle", e.target.settle, 0.0, 60.0);
    t.finish();
  }

  const bool adaptive = e.controller.law == LawKind::kAdaptive;
  r.check(adaptive == (e.estimator.type == "none"), "estimator",
          adaptive ? "the adaptive law adapts its own model: use estimator.type none"
                   : "the flow-based laws need an estimator (" + estimatorNames() + ")");

  if (auto b = r.optionalMap("robot")) {
    e.robot.arm =
        b->choice("arm", "ideal", {"ideal", "tx60"}) == "ideal" ? ArmKind::kIdeal : ArmKind::kTx60;
    e.robot.velocity_limits = positiveVec3(*b, "velocity_limits", e.robot.velocity_limits, false);
    e.robot.clip = b->choice("saturation", "scale", {"scale", "clip"}) == "clip";
    e.robot.base_offset = b->optional<Vec3>("base_offset", e.robot.base_offset);
    b->check(e.robot.base_offset.allFinite(), "base_offset", "must be finite");
    e.robot.joint_velocity_limit = b->number("joint_velocity_limit", 1.0, 0.0, 7.0, true);
    b->finish();
  }

  if (auto o = r.optionalMap("outputs")) {
    e.outputs.trace = o->optional<bool>("trace", true);
    e.outputs.log = o->optional<bool>("log", true);
    e.outputs.plots = o->optional<bool>("plots", true);
    e.outputs.video = o->optional<bool>("video", true);
    e.outputs.video_fps = o->number("video_fps", 30.0, 0.0, 250.0, true);
    e.outputs.oracle_period = o->number("oracle_period", 1.0, 0.0, 3600.0);
    e.outputs.oracle_settled =
        o->choice("oracle_settle", "fixed", {"fixed", "settled"}) == "settled";
    parseImageLog(o->choice("log_images", "jpeg", {"jpeg", "png", "raw", "none"}),
                  &e.outputs.log_images);
    e.outputs.log_images.every = o->integer("log_image_every", 1, 1, 1000000);
    o->check(!e.outputs.plots || e.outputs.trace, "plots", "the plots are drawn from trace.csv");
    o->finish();
  }

  if (auto c = r.optionalMap("compare")) {
    e.compare_by = c->choice("by", {"controller", "estimator"});
    const std::vector<MapReader> ms = config::readMapSequence(*c, "members");
    c->check(ms.size() >= 2, "members", "a comparison needs at least two members");
    for (const MapReader& m : ms) {
      MemberSpec member;
      member.name = m.required<std::string>("name");
      m.check(isPlainName(member.name), "name",
              "expected at most 200 letters, digits, '_', '-' or '.' (it names a directory)");
      for (const MemberSpec& other : e.members) {
        m.check(other.name != member.name, "name", "duplicate member name '" + member.name + "'");
      }
      if (m.has("set")) member.overrides = readStringList(m, "set");
      m.finish();
      e.members.push_back(std::move(member));
    }
    c->finish();
  }
  r.finish();
  return e;
}

ExperimentSpec loadExperiment(const std::string& path, const std::vector<std::string>& overrides) {
  YAML::Node root = config::loadFile(path);
  for (const std::string& o : overrides) {
    try {
      config::applyOverride(root, o);
    } catch (const ConfigError& err) {  // name the file the override was meant for
      throw ConfigError(path + " (set by an override)", 0, err.key(), err.what_expected());
    }
  }
  const std::string dir = std::filesystem::path(path).parent_path().string();
  ExperimentSpec e = parseExperiment(root, {path, overrides}, dir.empty() ? "." : dir);
  if (e.isComparison()) {
    // Every member must load before anything runs.
    for (const MemberSpec& m : e.members) (void)loadMember(e, m);
  }
  return e;
}

namespace {
/// One experiment's document: the file with the overrides applied, without a compare section.
YAML::Node withOverrides(const std::string& file, const std::vector<std::string>& overrides) {
  YAML::Node root = config::loadFile(file);
  for (const std::string& o : overrides) config::applyOverride(root, o);
  root.remove("compare");
  return root;
}
}  // namespace

ExperimentSpec loadMember(const ExperimentSpec& base, const MemberSpec& member) {
  const std::string where = "compare member '" + member.name + "'";
  for (const std::string& o : member.overrides) {
    const std::string key = o.substr(0, o.find('='));
    if (key == "name" || key.rfind("compare", 0) == 0) {
      throw ConfigError(base.file, 0, key, "a " + where + " cannot set '" + key + "'");
    }
  }
  std::vector<std::string> all = member.overrides;
  all.insert(all.end(), base.overrides.begin(), base.overrides.end());
  try {
    const YAML::Node root = withOverrides(base.file, all);
    const std::string dir = std::filesystem::path(base.file).parent_path().string();
    ExperimentSpec e = parseExperiment(root, {base.file, all}, dir.empty() ? "." : dir);
    e.name = base.name + "/" + member.name;
    return e;
  } catch (const ConfigError& err) {  // say which member made the file invalid
    throw ConfigError(err.file() == "<override>" ? base.file : err.file(), err.line(), err.key(),
                      err.what_expected() + " (in " + where + ")");
  }
}

void writeExperimentFile(const std::string& file, const std::vector<std::string>& overrides,
                         const std::string& name, const std::string& path) {
  YAML::Node root = withOverrides(file, overrides);
  // The written file lives elsewhere: its scene by absolute path.
  const std::string dir = std::filesystem::path(file).parent_path().string();
  if (root["scene"] && root["scene"].IsScalar()) {
    std::filesystem::path scene(root["scene"].Scalar());
    if (scene.is_relative()) scene = std::filesystem::path(dir.empty() ? "." : dir) / scene;
    root["scene"] = std::filesystem::absolute(scene).lexically_normal().string();
  }
  root["name"] = name;
  std::ofstream f(path);
  YAML::Emitter em;
  em << root;
  f << em.c_str() << "\n";
  if (!f) throw std::runtime_error(path + ": cannot write the experiment file");
}

}  // namespace deformservo::runner
