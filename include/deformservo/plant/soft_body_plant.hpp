#pragma once
// The Bullet soft-body plant: a scene's object as a tetrahedral FEM body in Bullet's deformable
// world (implicit Euler with projection), clamped by its fixtures and driven by a kinematic
// gripper or rod at the end-effector position x. Only this header's implementation sees Bullet.

#include <cstdint>
#include <memory>
#include <vector>

#include <deformservo/config/scene.hpp>
#include <deformservo/core/types.hpp>
#include <deformservo/plant/tet_mesh.hpp>

namespace deformservo::plant {

/// k x 3 marker positions r_i (world = robot base frame, m), marker i in row i.
using MarkerPoints = Eigen::Matrix<double, Eigen::Dynamic, 3>;
/// 3k x 3 point Jacobian dr/dx (dimensionless), marker i in rows 3i..3i+2.
using PointJacobian3D = Eigen::Matrix<double, Eigen::Dynamic, kDof>;
/// 3k x 6 dr/d(x, phi): columns 1-3 as PointJacobian3D, 4-6 per rad of a tool rotation about
/// the world axes through x (m/rad), marker i in rows 3i..3i+2.
using TwistJacobian3D = Eigen::Matrix<double, Eigen::Dynamic, 6>;
/// 2k x 6 ds/d(x, phi) through the scene camera: px/m, then px/rad.
using PixelTwistJacobian = Eigen::Matrix<double, Eigen::Dynamic, 6>;

/// Everything needed to continue a run exactly: end-effector, node positions and velocities.
struct PlantState {
  Vec3 x = Vec3::Zero();
  Mat3 R = Mat3::Identity();      ///< tool orientation (toolOrientation())
  std::vector<float> positions;   ///< 3 per node, Bullet's single precision
  std::vector<float> velocities;  ///< 3 per node
  long ticks = 0;
};

/// Settings of the finite-difference oracle (evaluation only, never fed to controllers).
/// Each displaced state is held settle_ticks, then in blocks of settle_block ticks until no
/// marker moves more than settle_tolerance * step over a block (or max_settle_ticks in all).
/// A fine mesh (or a tight CG cap) creeps for longer, and an unsettled state is not the
/// quasi-static Jacobian. The default holds a fixed 75 ticks, as the runs' J-hat error has been
/// measured with (docs/scenes.md, "Mesh convergence", gives its bias); settled() keeps holding.
struct OracleConfig {
  double step = 1e-3;              ///< m, central-difference displacement of x
  int ramp_ticks = 25;             ///< ticks over which x moves to x +- step
  int settle_ticks = 75;           ///< ticks held there at least before the markers are read
  int settle_block = 25;           ///< ticks between two settling checks (>= 1)
  int max_settle_ticks = 75;       ///< the most ticks held (>= settle_ticks)
  double settle_tolerance = 2e-3;  ///< marker motion per block, as a fraction of step
  double rotation_step = 1e-2;     ///< rad, the twist oracle's rotation (1 mm at 10 cm)
  /// Held until settled, up to 2000 ticks (8 s at 4 ms).
  static OracleConfig settled() {
    OracleConfig c;
    c.max_settle_ticks = 2000;
    return c;
  }
};

class SoftBodyPlant {
 public:
  /// Builds the mesh, the Bullet world and the tool. Fixture and tool regions select nodes at
  /// any resolution (selectRegion). Throws config::ConfigError (naming the scene file and key)
  /// if a region misses the object, the tool overlaps a fixture or a marker cannot be embedded.
  explicit SoftBodyPlant(const config::SceneSpec& scene);
  ~SoftBodyPlant();
  SoftBodyPlant(const SoftBodyPlant&) = delete;
  SoftBodyPlant& operator=(const SoftBodyPlant&) = delete;

  const config::SceneSpec& scene() const { return scene_; }
  /// s, the period of one step() (scene.simulation.tick).
  double tick() const { return scene_.simulation.tick; }

  /// One tick: the tool moves linearly from x to x_target over the tick's fixed substeps (its
  /// nodes are set kinematically before every substep). Returns false, and leaves the state
  /// marked unhealthy, if any node position or velocity became non-finite.
  bool step(const Vec3& x_target);
  /// One tick towards a tool pose: x as step() does, and the tool's orientation R (rotation
  /// from the rest pose, world frame, about x) along the geodesic from the current one. The
  /// held nodes sit at x + R (p_rest - x_rest); with R = I this is step() exactly.
  bool stepPose(const Vec3& x_target, const Mat3& R_target);
  /// The same in two calls: set the target of the next tick, then step() towards it.
  void setEndEffectorTarget(const Vec3& x_target) { target_ = x_target; }
  bool step() { return step(target_); }
  /// Moves x at velocity v (m/s) for dt seconds; dt must be a positive multiple of tick()
  /// (within 1e-6 relative), else std::invalid_argument. Returns healthy().
  bool applyVelocity(const Vec3& v, double dt);

  /// End-effector position x (world, m).
  const Vec3& endEffector() const { return x_; }
  /// The tool's rotation from its rest pose (world frame); I unless stepPose turned it.
  const Mat3& toolOrientation() const { return R_; }
  /// x at rest (world, m).
  Vec3 restEndEffector() const { return scene_.x0(); }
  double time() const { return static_cast<double>(ticks_) * tick(); }
  long ticks() const { return ticks_; }

  int markerCount() const { return static_cast<int>(markers_.size()); }
  /// r_i (world, m).
  Vec3 marker(int i) const;
  /// All r_i, k x 3 (m). The second form writes into a preallocated k x 3 matrix.
  MarkerPoints markerPositions() const;
  void markerPositions(Eigen::Ref<MarkerPoints> out) const;

  int nodeCount() const;
  int tetraCount() const { return static_cast<int>(mesh_.tets.size()); }
  /// Current node positions (world, m).
  std::vector<Vec3> nodePositions() const;
  /// Current position of node i (world, m).
  Vec3 node(int i) const;
  /// Rest mesh (nodes, tetrahedra, surface triangles, e.g. for a silhouette).
  const TetMesh& mesh() const { return mesh_; }
  /// Nodes held by the fixtures / by the tool.
  const std::vector<int>& fixedNodes() const { return fixed_; }
  const std::vector<int>& toolNodes() const { return tool_; }
  /// sum 1/2 m v^2 over the free nodes (J).
  double kineticEnergy() const;
  /// All node positions and velocities finite.
  bool healthy() const { return healthy_; }

  PlantState saveState() const;
  /// Restores a state saved from this plant (same node count, else std::invalid_argument).
  void restoreState(const PlantState& s);

  /// dr/dx (3k x 3) at the current state by central differences: each +-step run starts from a
  /// saved copy of the state, ramps x and settles (OracleConfig); the state is restored after.
  PointJacobian3D oracleMarkerJacobian(const OracleConfig& c = {});
  /// Ticks the last oracle held its displaced states, the longest of its six (diagnostics).
  int lastOracleSettleTicks() const { return oracle_settle_ticks_; }
  /// ds/dx (2k x 3, px/m) through the scene camera: ds_i/dr_i (eq 10) times dr_i/dx.
  PointJacobian oraclePixelJacobian(const OracleConfig& c = {});
  /// dr/d(x, phi) (3k x 6): oracleMarkerJacobian's three columns, then three more by central
  /// differences of tool rotations of +-c.rotation_step about the world axes through x (the
  /// end-effector rotations the paper names as future work).
  TwistJacobian3D oracleMarkerTwistJacobian(const OracleConfig& c = {});
  /// ds/d(x, phi) (2k x 6, px/m and px/rad) through the scene camera (eq 10).
  PixelTwistJacobian oraclePixelTwistJacobian(const OracleConfig& c = {});

 private:
  struct Bullet;
  void setToolNodes(const Vec3& x_tool, const Mat3& R, double h);
  Vec3 toolNode(std::size_t j, const Vec3& x_tool, const Mat3& R) const;
  /// The first `columns` (3 or 6) columns of the twist oracle into J (3k x columns).
  void oracleColumns(const OracleConfig& c, int columns, Eigen::Ref<MatX> J);

  config::SceneSpec scene_;
  TetMesh mesh_;
  std::vector<int> fixed_, tool_;
  std::vector<Vec3> tool_rest_;
  std::vector<Embedding> markers_;
  std::vector<double> mass_;
  Vec3 x_;
  Mat3 R_ = Mat3::Identity();
  Vec3 target_;
  long ticks_ = 0;
  int oracle_settle_ticks_ = 0;
  bool healthy_ = true;
  std::unique_ptr<Bullet> bt_;
};

}  // namespace deformservo::plant
