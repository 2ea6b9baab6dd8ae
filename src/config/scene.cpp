#include <cmath>
#include <limits>
#include <memory>

#include <Eigen/Geometry>

#include <deformservo/config/scene.hpp>
#include <deformservo/core/check.hpp>

namespace deformservo::config {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

BoxRegion readRegion(const MapReader& r) {
  BoxRegion b;
  b.min = r.required<Vec3>("min");
  b.max = r.required<Vec3>("max");
  r.check((b.min.array() <= b.max.array()).all(), "max", "expected max >= min in every coordinate");
  return b;
}

SimulationSpec readSimulation(const MapReader& r) {
  SimulationSpec s;
  s.tick = r.number("tick", s.tick, 0.0, 1.0, true);
  s.substeps = r.integer("substeps", s.substeps, 1, 1000);
  s.gravity = r.optional<Vec3>("gravity", s.gravity);
  s.cg_tolerance = r.number("cg_tolerance", s.cg_tolerance, 0.0, 1.0, true);
  s.cg_max_iterations = r.integer("cg_max_iterations", s.cg_max_iterations, 1, 100000);
  s.newton_iterations = r.integer("newton_iterations", s.newton_iterations, 1, 100);
  s.collision_margin = r.number("collision_margin", s.collision_margin, 0.0, 1.0, true);
  r.finish();
  return s;
}

ObjectSpec readObject(const MapReader& r) {
  ObjectSpec o;
  o.centre = r.required<Vec3>("centre");
  // Scenes are a table top before the robot: beyond 10 m nothing is in reach or in view.
  r.check(o.centre.cwiseAbs().maxCoeff() <= 10.0, "centre", "expected within 10 m of the origin");
  o.size = r.required<Vec3>("size");
  r.check((o.size.array() > 0.0).all(), "size", "expected three lengths > 0 (m)");
  o.nodes = r.required<std::array<int, 3>>("nodes");
  for (int n : o.nodes) {
    r.check(n >= 2 && n <= 200, "nodes", "expected 3 node counts in [2, 200]");
  }
  r.finish();
  return o;
}

MaterialSpec readMaterial(const MapReader& r) {
  MaterialSpec m;
  const std::string model = r.choice("model", "neo_hookean", {"neo_hookean", "linear_elastic"});
  m.model = model == "neo_hookean" ? MaterialModel::kNeoHookean : MaterialModel::kLinearElastic;
  m.young_modulus = r.number("young_modulus", 0.0, kInf, true);
  m.poisson_ratio = r.number("poisson_ratio", 0.0, 0.49);
  m.density = r.number("density", 0.0, kInf, true);
  m.damping = r.number("damping", 0.0, 0.0, kInf);
  m.mass_damping = r.number("mass_damping", 0.0, 0.0, kInf);
  r.check(m.mass_damping == 0.0 || m.model == MaterialModel::kLinearElastic, "mass_damping",
          "expected 0 for the neo_hookean model (Bullet's Neo-Hookean force has only stiffness "
          "damping)");
  r.finish();
  return m;
}

EffectorSpec readEffector(const MapReader& r) {
  EffectorSpec e;
  e.type = r.choice("type", {"gripper", "rod"}) == "gripper" ? EffectorType::kGripper
                                                             : EffectorType::kRod;
  e.anchor = r.required<Vec3>("anchor");
  r.check(e.anchor.cwiseAbs().maxCoeff() <= 10.0, "anchor", "expected within 10 m of the origin");
  e.region = readRegion(r);
  e.rod_radius = r.number("rod_radius", e.rod_radius, 0.0, 1.0, true);
  e.rod_axis = r.optional<Vec3>("rod_axis", e.rod_axis);
  r.check(e.rod_axis.norm() > 1e-9, "rod_axis", "expected a non-zero direction");
  e.rod_axis.normalize();
  e.rod_length = r.number("rod_length", e.rod_length, 0.0, 10.0, true);
  r.finish();
  return e;
}

}  // namespace

void readCamera(const MapReader& r, CameraRigSpec* camera, bool partial) {
  CameraRigSpec& c = *camera;
  // A key of a partial map keeps c's value when absent; a scene file's must be given.
  auto given = [&](const char* key) { return !partial || r.has(key); };
  // Bounds: 16..8192 px a side and focal lengths of 1..1e5 px (beyond them eq 6's projection
  // loses rank in double precision, or the image does not fit in memory).
  if (given("width")) c.width = r.integer("width", 16, 8192);
  if (given("height")) c.height = r.integer("height", 16, 8192);
  if (given("fx")) c.fx = r.number("fx", 1.0, 1e5);
  if (given("fy")) c.fy = r.number("fy", 1.0, 1e5);
  if (given("cx")) c.cx = r.number("cx", -1e5, 1e5);
  if (given("cy")) c.cy = r.number("cy", -1e5, 1e5);
  if (given("eye")) c.eye = r.required<Vec3>("eye");
  if (given("target")) c.target = r.required<Vec3>("target");
  c.up = r.optional<Vec3>("up", c.up);
  c.distortion = r.optional<std::vector<double>>("distortion", c.distortion);
  c.noise = r.number("noise", c.noise, 0.0, kInf);
  c.frame_rate = r.number("frame_rate", c.frame_rate, 1.0, 1e4);  // Hz
  c.seed = r.optional<std::uint64_t>("seed", c.seed);
  r.check(c.eye.allFinite() && c.target.allFinite() && (c.target - c.eye).norm() > 1e-6, "target",
          "expected a target distinct from eye");
  const Vec3 view = c.target - c.eye;
  r.check(c.up.norm() > 0 && c.up.cross(view).norm() > 1e-9 * c.up.norm() * view.norm(), "up",
          "expected a direction not parallel to the viewing direction");
  r.check(c.distortion.empty() || c.distortion.size() == 5, "distortion",
          "expected 5 coefficients [k1, k2, p1, p2, k3] or none");
  r.finish();
}

SceneSpec parseScene(const YAML::Node& root, const Source& source) {
  const MapReader r(root, std::make_shared<const Source>(source), "");
  SceneSpec s;
  s.file = source.file;
  s.name = r.required<std::string>("name");
  s.description = r.optional<std::string>("description", "");
  if (auto sim = r.optionalMap("simulation")) s.simulation = readSimulation(*sim);
  {
    const MapReader object = r.map("object");
    s.object = readObject(object);
    // What this machine can run: Bullet's implicit solve costs about 10 us per node and
    // substep (1 ms a tick at 100 nodes, bench/RESULTS.md). Beyond 0.5 s per 4 ms tick (125x
    // slower than real time) a run would not finish in any useful time, or not fit in memory.
    const double nodes =
        static_cast<double>(s.object.nodes[0]) * s.object.nodes[1] * s.object.nodes[2];
    const double seconds = 1e-5 * nodes * s.simulation.substeps;
    object.check(seconds <= 0.5, "nodes",
                 describe("a mesh of ", nodes, " nodes at ", s.simulation.substeps,
                          " substep(s) a tick would take about ", seconds,
                          " s of computing per control tick (10 us per node and substep); the "
                          "limit is 0.5 s: use fewer nodes or substeps"));
  }
  s.material = readMaterial(r.map("material"));

  for (const MapReader& f : readMapSequence(r, "fixtures")) {
    FixtureSpec fx;
    fx.name = f.required<std::string>("name");
    fx.region = readRegion(f);
    f.finish();
    s.fixtures.push_back(fx);
  }
  r.check(!s.fixtures.empty(), "fixtures", "expected at least one fixture");
  s.effector = readEffector(r.map("effector"));

  const Vec3 half = 0.5 * s.object.size;
  const std::vector<MapReader> markers = readMapSequence(r, "markers");
  r.check(!markers.empty(), "markers", "expected at least one marker");
  for (const MapReader& m : markers) {
    MarkerSpec mk;
    mk.name = m.required<std::string>("name");
    mk.position = m.required<Vec3>("position");
    const double tol = 1e-6;
    const bool inside = (mk.position.cwiseAbs().array() <= half.array() + tol).all();
    const bool on_face = ((mk.position.cwiseAbs() - half).cwiseAbs().array() <= tol).any();
    m.check(inside && on_face, "position",
            "expected a point on the object's surface (object frame, |p_j| <= size_j / 2 with "
            "equality on one axis)");
    mk.radius = m.number("radius", mk.radius, 0.0, 1.0, true);
    m.finish();
    s.markers.push_back(mk);
  }
  readCamera(r.map("camera"), &s.camera, false);
  r.finish();
  return s;
}

SceneSpec loadScene(const std::string& path, const std::vector<std::string>& overrides) {
  YAML::Node root = loadFile(path);
  for (const std::string& o : overrides) applyOverride(root, o);
  return parseScene(root, Source{path, overrides});
}

}  // namespace deformservo::config
