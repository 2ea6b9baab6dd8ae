#pragma once
// Scene files (scenes/*.yaml, format in docs/scenes.md): the object, its material and mesh, the
// fixtures, the gripper or rod, the markers and the camera rig, as plain structs. All lengths
// are metres, the world frame is the robot base frame, the object frame is parallel to it with
// its origin at the box centre.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <deformservo/config/yaml.hpp>
#include <deformservo/core/types.hpp>
#include <deformservo/model/camera.hpp>

namespace deformservo::config {

/// Axis-aligned box in the object frame (m); selects mesh nodes with min <= p <= max.
struct BoxRegion {
  Vec3 min = Vec3::Zero();
  Vec3 max = Vec3::Zero();
  bool contains(const Vec3& p, double tol = 1e-9) const {
    return (p.array() >= min.array() - tol).all() && (p.array() <= max.array() + tol).all();
  }
};

struct SimulationSpec {
  double tick = 0.004;            ///< s, one plant step (the paper's servo period)
  int substeps = 1;               ///< fixed Bullet steps per tick
  Vec3 gravity{0.0, 0.0, -9.81};  ///< m/s^2, world frame
  double cg_tolerance = 1e-6;     ///< Bullet's relative CG criterion (r.z <= tol * min(1, b.z))
  int cg_max_iterations = 100;
  int newton_iterations = 1;       ///< implicit Euler Newton steps per substep
  double collision_margin = 1e-3;  ///< m (Bullet's default is 0.25 m)
};

enum class MaterialModel { kLinearElastic, kNeoHookean };

struct MaterialSpec {
  MaterialModel model = MaterialModel::kNeoHookean;
  double young_modulus = 0.0;  ///< Pa
  double poisson_ratio = 0.3;
  double density = 0.0;       ///< kg/m^3
  double damping = 0.0;       ///< stiffness-proportional damping (s)
  double mass_damping = 0.0;  ///< mass-proportional damping (1/s), linear-elastic model only
};

/// The object: a box of `size` centred at `centre`, meshed with nodes[0] x nodes[1] x nodes[2]
/// nodes (each hexahedral cell split into 5 tetrahedra).
struct ObjectSpec {
  Vec3 centre = Vec3::Zero();  ///< world (m)
  Vec3 size = Vec3::Zero();    ///< edge lengths along the world axes (m)
  std::array<int, 3> nodes{2, 2, 2};
};

struct FixtureSpec {
  std::string name;
  BoxRegion region;  ///< nodes held fixed
};

enum class EffectorType { kGripper, kRod };

/// The end-effector's tool. The nodes in `region` move rigidly with the end-effector (its
/// orientation is held, so they translate by x - x0); x0 = centre + anchor.
struct EffectorSpec {
  EffectorType type = EffectorType::kGripper;
  Vec3 anchor = Vec3::Zero();    ///< object frame: the tool point that is at x0 (m)
  BoxRegion region;              ///< nodes held by the gripper jaws or the rod tip
  double rod_radius = 0.005;     ///< m, for drawing the rod
  Vec3 rod_axis{1.0, 0.0, 0.0};  ///< unit, from the rod's tip (the anchor) to the end-effector
  double rod_length = 0.15;      ///< m, from the tip along rod_axis
};

/// A marker on the object's surface (object frame, m); embedded in the tetrahedron containing it.
struct MarkerSpec {
  std::string name;
  Vec3 position = Vec3::Zero();
  double radius = 0.004;  ///< m, drawn blob radius
};

/// The fixed camera: pinhole intrinsics, pose and sensor; the controllers never see it.
/// A scene's camera: the camera itself and the noise of the marker measurement.
struct CameraRigSpec : CameraRig {
  double noise = 0.0;      ///< px, standard deviation of the marker measurement
  std::uint64_t seed = 1;  ///< noise seed
};

/// The keys of a `camera` map into *camera (file:line:key errors): every key when `partial` is
/// false (a scene file: width, height, fx, fy, eye, target and noise are required), or only the
/// keys given, over *camera's values, when true (an experiment's camera overrides). The one
/// reader, so a scene and an experiment accept the same values.
void readCamera(const MapReader& r, CameraRigSpec* camera, bool partial);

struct SceneSpec {
  std::string name;
  std::string description;
  std::string file;  ///< where it was loaded from (for error messages)
  SimulationSpec simulation;
  ObjectSpec object;
  MaterialSpec material;
  std::vector<FixtureSpec> fixtures;
  EffectorSpec effector;
  std::vector<MarkerSpec> markers;
  CameraRigSpec camera;

  int markerCount() const { return static_cast<int>(markers.size()); }
  /// End-effector position at rest (world, m).
  Vec3 x0() const { return object.centre + effector.anchor; }
};

/// Loads and validates a scene file after applying the "a.b.c=VALUE" overrides. Throws
/// ConfigError naming the file, line and key on any invalid, missing or unknown entry.
SceneSpec loadScene(const std::string& path, const std::vector<std::string>& overrides = {});
/// Validates a scene already parsed (e.g. from a string in a test); source names it in errors.
SceneSpec parseScene(const YAML::Node& root, const Source& source);

}  // namespace deformservo::config
