#include <algorithm>
#include <cmath>

#include <BulletSoftBody/btDeformableBodySolver.h>
#include <BulletSoftBody/btDeformableGravityForce.h>
#include <BulletSoftBody/btDeformableLinearElasticityForce.h>
#include <BulletSoftBody/btDeformableMultiBodyConstraintSolver.h>
#include <BulletSoftBody/btDeformableMultiBodyDynamicsWorld.h>
#include <BulletSoftBody/btDeformableNeoHookeanForce.h>
#include <BulletSoftBody/btSoftBody.h>
#include <BulletSoftBody/btSoftBodyRigidBodyCollisionConfiguration.h>
#include <Eigen/Geometry>
#include <btBulletDynamicsCommon.h>

#include <deformservo/core/check.hpp>
#include <deformservo/plant/recycling_pool.hpp>
#include <deformservo/plant/soft_body_plant.hpp>

namespace deformservo::plant {

namespace {

// Bullet keeps its CG tolerance, CG iteration cap and Newton count protected: a subclass sets
// them once, at construction.
class TunedDeformableSolver final : public btDeformableBodySolver {
 public:
  TunedDeformableSolver(const config::SimulationSpec& s) {
    m_cg.m_tolerance = static_cast<btScalar>(s.cg_tolerance);
    m_cg.m_maxIterations = s.cg_max_iterations;
    m_maxNewtonIterations = s.newton_iterations;
  }
};

btVector3 toBt(const Vec3& v) {
  return btVector3(static_cast<btScalar>(v.x()), static_cast<btScalar>(v.y()),
                   static_cast<btScalar>(v.z()));
}

Vec3 toEigen(const btVector3& v) {
  return Vec3(static_cast<double>(v.x()), static_cast<double>(v.y()), static_cast<double>(v.z()));
}

}  // namespace

// Owned in construction order and destroyed in reverse, after the body has left the world.
struct SoftBodyPlant::Bullet {
  std::unique_ptr<btSoftBodyRigidBodyCollisionConfiguration> collision;
  std::unique_ptr<btCollisionDispatcher> dispatcher;
  std::unique_ptr<btDbvtBroadphase> broadphase;
  std::unique_ptr<TunedDeformableSolver> body_solver;
  std::unique_ptr<btDeformableMultiBodyConstraintSolver> constraint_solver;
  std::unique_ptr<btDeformableMultiBodyDynamicsWorld> world;
  std::unique_ptr<btDeformableLagrangianForce> gravity;
  std::unique_ptr<btDeformableLagrangianForce> elastic;
  std::unique_ptr<btSoftBody> body;

  ~Bullet() {
    if (world && body) world->removeSoftBody(body.get());
  }
};

SoftBodyPlant::SoftBodyPlant(const config::SceneSpec& scene)
    : scene_(scene),
      mesh_(makeBoxMesh(scene.object.centre, scene.object.size, scene.object.nodes)),
      x_(scene.x0()),
      target_(scene.x0()),
      bt_(std::make_unique<Bullet>()) {
  static_cast<void>(bulletPoolInstalled());  // links in the pool's installer (before main)
  const Vec3& c = scene_.object.centre;
  auto fail = [&](const std::string& key, const std::string& what) {
    throw config::ConfigError(scene_.file, 0, key, what);
  };
  // Fixtures and tool: the same place on the object at any resolution (selectRegion).
  auto select = [&](const config::BoxRegion& region, const std::string& key) {
    std::vector<int> sel;
    try {
      sel = selectRegion(mesh_, c, region);
    } catch (const std::invalid_argument& e) {
      fail(key, e.what());
    }
    if (sel.empty()) fail(key, "the region selects no mesh node");
    return sel;
  };
  std::vector<std::uint8_t> held(mesh_.nodes.size(), 0);
  for (std::size_t f = 0; f < scene_.fixtures.size(); ++f) {
    for (int i : select(scene_.fixtures[f].region, "fixtures[" + std::to_string(f) + "]")) {
      held[static_cast<std::size_t>(i)] = 1;
    }
  }
  for (int i : select(scene_.effector.region, "effector")) {
    if (held[static_cast<std::size_t>(i)] == 1) {
      fail("effector", "the tool region overlaps a fixture");
    }
    held[static_cast<std::size_t>(i)] = 2;
  }
  for (std::size_t i = 0; i < held.size(); ++i) {
    if (held[i] == 1) fixed_.push_back(static_cast<int>(i));
    if (held[i] == 2) {
      tool_.push_back(static_cast<int>(i));
      tool_rest_.push_back(mesh_.nodes[i]);
    }
  }
  // Markers.
  for (std::size_t m = 0; m < scene_.markers.size(); ++m) {
    try {
      markers_.push_back(embedPoint(mesh_, c + scene_.markers[m].position));
    } catch (const std::invalid_argument& e) {
      fail("markers[" + std::to_string(m) + "].position", e.what());
    }
  }
  // Lumped masses: a quarter of each tetrahedron's mass on each of its nodes.
  mass_.assign(mesh_.nodes.size(), 0.0);
  for (std::size_t t = 0; t < mesh_.tets.size(); ++t) {
    const double m = scene_.material.density * mesh_.volume(static_cast<int>(t), mesh_.nodes);
    for (int n : mesh_.tets[t]) mass_[static_cast<std::size_t>(n)] += 0.25 * m;
  }

  // Bullet world: implicit Euler with projection (the only configuration that stays stable and
  // quasi-static here), no rigid bodies, no collisions (the tool holds nodes kinematically).
  Bullet& b = *bt_;
  const config::SimulationSpec& sim = scene_.simulation;
  b.collision = std::make_unique<btSoftBodyRigidBodyCollisionConfiguration>();
  b.dispatcher = std::make_unique<btCollisionDispatcher>(b.collision.get());
  b.broadphase = std::make_unique<btDbvtBroadphase>();
  b.body_solver = std::make_unique<TunedDeformableSolver>(sim);
  b.constraint_solver = std::make_unique<btDeformableMultiBodyConstraintSolver>();
  b.constraint_solver->setDeformableSolver(b.body_solver.get());
  b.world = std::make_unique<btDeformableMultiBodyDynamicsWorld>(
      b.dispatcher.get(), b.broadphase.get(), b.constraint_solver.get(), b.collision.get(),
      b.body_solver.get());
  b.world->setImplicit(true);
  b.world->setUseProjection(true);
  b.world->setLineSearch(false);
  b.world->setGravity(toBt(sim.gravity));
  b.world->getWorldInfo().m_gravity = toBt(sim.gravity);

  std::vector<btVector3> x(mesh_.nodes.size());
  std::vector<btScalar> m(mesh_.nodes.size());
  for (std::size_t i = 0; i < x.size(); ++i) {
    x[i] = toBt(mesh_.nodes[i]);
    m[i] = held[i] != 0 ? btScalar(0) : static_cast<btScalar>(mass_[i]);
  }
  b.body = std::make_unique<btSoftBody>(&b.world->getWorldInfo(), static_cast<int>(x.size()),
                                        x.data(), m.data());
  btSoftBody& sb = *b.body;
  for (const auto& q : mesh_.tets) sb.appendTetra(q[0], q[1], q[2], q[3]);
  sb.initializeDmInverse();
  sb.m_tetraScratches.resize(sb.m_tetras.size());
  sb.m_tetraScratchesTn.resize(sb.m_tetras.size());
  sb.getCollisionShape()->setMargin(static_cast<btScalar>(sim.collision_margin));
  sb.m_cfg.collisions = 0;
  sb.m_cfg.drag = 0;
  sb.setSelfCollision(false);
  sb.m_sleepingThreshold = 0;
  sb.setActivationState(DISABLE_DEACTIVATION);
  b.world->addSoftBody(&sb);

  const config::MaterialSpec& mat = scene_.material;
  const double E = mat.young_modulus, nu = mat.poisson_ratio;
  const double mu = E / (2.0 * (1.0 + nu));
  const double lambda = E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu));
  b.gravity = std::make_unique<btDeformableGravityForce>(toBt(sim.gravity));
  if (mat.model == config::MaterialModel::kNeoHookean) {
    b.elastic = std::make_unique<btDeformableNeoHookeanForce>(static_cast<btScalar>(mu),
                                                              static_cast<btScalar>(lambda),
                                                              static_cast<btScalar>(mat.damping));
  } else {
    b.elastic = std::make_unique<btDeformableLinearElasticityForce>(
        static_cast<btScalar>(mu), static_cast<btScalar>(lambda),
        static_cast<btScalar>(mat.mass_damping), static_cast<btScalar>(mat.damping));
  }
  b.world->addForce(&sb, b.gravity.get());
  b.world->addForce(&sb, b.elastic.get());
}

SoftBodyPlant::~SoftBodyPlant() = default;

int SoftBodyPlant::nodeCount() const { return static_cast<int>(mesh_.nodes.size()); }

Vec3 SoftBodyPlant::toolNode(std::size_t j, const Vec3& x_tool, const Mat3& R) const {
  // Unturned, the translation alone, in the arithmetic every translating run has used.
  if (R == Mat3::Identity()) return tool_rest_[j] + (x_tool - scene_.x0());
  return x_tool + R * (tool_rest_[j] - scene_.x0());
}

void SoftBodyPlant::setToolNodes(const Vec3& x_tool, const Mat3& R, double h) {
  btSoftBody& sb = *bt_->body;
  for (std::size_t j = 0; j < tool_.size(); ++j) {
    btSoftBody::Node& n = sb.m_nodes[tool_[j]];
    // The velocity that lands the node on its target at the end of the substep; Bullet's
    // implicit solve keeps v_n for zero-inverse-mass nodes, so both are set.
    const btVector3 v = (toBt(toolNode(j, x_tool, R)) - n.m_x) / static_cast<btScalar>(h);
    n.m_v = v;
    n.m_vn = v;
  }
}

bool SoftBodyPlant::step(const Vec3& x_target) { return stepPose(x_target, R_); }

bool SoftBodyPlant::stepPose(const Vec3& x_target, const Mat3& R_target) {
  DS_REQUIRE(x_target.allFinite(), "SoftBodyPlant::step", "non-finite end-effector target");
  DS_REQUIRE(R_target.allFinite() &&
                 (R_target.transpose() * R_target - Mat3::Identity()).norm() < 1e-9 &&
                 R_target.determinant() > 0,
             "SoftBodyPlant::stepPose", "the tool orientation must be a rotation matrix");
  btSoftBody& sb = *bt_->body;
  const int n = scene_.simulation.substeps;
  const double h = tick() / n;
  const Vec3 x_start = x_;
  const Mat3 R_start = R_;
  const bool turning = R_target != R_start;
  Eigen::AngleAxisd turn(0.0, Vec3::UnitX());  // R_start^T R_target, in the start's frame
  if (turning) turn = Eigen::AngleAxisd(R_start.transpose() * R_target);
  for (int s = 1; s <= n; ++s) {
    const double f = static_cast<double>(s) / n;
    const Vec3 x_sub = x_start + (x_target - x_start) * f;
    const Mat3 R_sub =
        turning ? Mat3(R_start * Eigen::AngleAxisd(f * turn.angle(), turn.axis())) : R_start;
    setToolNodes(x_sub, R_sub, h);
    bt_->world->stepSimulation(static_cast<btScalar>(h), 0, static_cast<btScalar>(h));
    // Snap the tool nodes onto their targets (the step lands there up to rounding).
    for (std::size_t j = 0; j < tool_.size(); ++j) {
      btSoftBody::Node& nd = sb.m_nodes[tool_[j]];
      nd.m_x = toBt(toolNode(j, x_sub, R_sub));
      nd.m_q = nd.m_x;
    }
  }
  x_ = x_target;
  R_ = R_target;
  target_ = x_target;
  ++ticks_;
  for (int i = 0; i < sb.m_nodes.size() && healthy_; ++i) {
    const btSoftBody::Node& nd = sb.m_nodes[i];
    for (int a = 0; a < 3; ++a) {
      if (!std::isfinite(nd.m_x[a]) || !std::isfinite(nd.m_v[a])) healthy_ = false;
    }
  }
  // Hold the tool still between commands: zero its velocity for the next tick's explicit part.
  for (int i : tool_) {
    sb.m_nodes[i].m_v.setZero();
    sb.m_nodes[i].m_vn.setZero();
  }
  return healthy_;
}

bool SoftBodyPlant::applyVelocity(const Vec3& v, double dt) {
  const double ratio = dt / tick();
  const long n = std::lround(ratio);
  DS_REQUIRE(n >= 1 && std::abs(ratio - static_cast<double>(n)) <= 1e-6 * ratio,
             "SoftBodyPlant::applyVelocity",
             describe("dt must be a positive multiple of the tick ", tick(), " s, got ", dt));
  DS_REQUIRE(v.allFinite(), "SoftBodyPlant::applyVelocity", "non-finite velocity");
  for (long i = 0; i < n; ++i) {
    if (!step(x_ + v * tick())) return false;
  }
  return healthy_;
}

Vec3 SoftBodyPlant::marker(int i) const {
  const Embedding& e = markers_[static_cast<std::size_t>(i)];
  const btSoftBody& sb = *bt_->body;
  Vec3 r = Vec3::Zero();
  for (int j = 0; j < 4; ++j) r += e.weight(j) * toEigen(sb.m_nodes[e.node[j]].m_x);
  return r;
}

void SoftBodyPlant::markerPositions(Eigen::Ref<MarkerPoints> out) const {
  DS_REQUIRE(out.rows() == markerCount(), "SoftBodyPlant::markerPositions",
             describe("expected ", markerCount(), " rows, got ", out.rows()));
  for (int i = 0; i < markerCount(); ++i) out.row(i) = marker(i).transpose();
}

MarkerPoints SoftBodyPlant::markerPositions() const {
  MarkerPoints r(markerCount(), 3);
  markerPositions(r);
  return r;
}

Vec3 SoftBodyPlant::node(int i) const { return toEigen(bt_->body->m_nodes[i].m_x); }

std::vector<Vec3> SoftBodyPlant::nodePositions() const {
  const btSoftBody& sb = *bt_->body;
  std::vector<Vec3> out(static_cast<std::size_t>(sb.m_nodes.size()));
  for (int i = 0; i < sb.m_nodes.size(); ++i)
    out[static_cast<std::size_t>(i)] = toEigen(sb.m_nodes[i].m_x);
  return out;
}

double SoftBodyPlant::kineticEnergy() const {
  const btSoftBody& sb = *bt_->body;
  double e = 0.0;
  for (int i = 0; i < sb.m_nodes.size(); ++i) {
    if (sb.m_nodes[i].m_im > 0) {
      e += 0.5 * mass_[static_cast<std::size_t>(i)] *
           static_cast<double>(sb.m_nodes[i].m_v.length2());
    }
  }
  return e;
}

PlantState SoftBodyPlant::saveState() const {
  const btSoftBody& sb = *bt_->body;
  PlantState s;
  s.x = x_;
  s.R = R_;
  s.ticks = ticks_;
  s.positions.resize(3 * static_cast<std::size_t>(sb.m_nodes.size()));
  s.velocities.resize(s.positions.size());
  for (int i = 0; i < sb.m_nodes.size(); ++i) {
    for (int a = 0; a < 3; ++a) {
      s.positions[3 * static_cast<std::size_t>(i) + static_cast<std::size_t>(a)] =
          sb.m_nodes[i].m_x[a];
      s.velocities[3 * static_cast<std::size_t>(i) + static_cast<std::size_t>(a)] =
          sb.m_nodes[i].m_v[a];
    }
  }
  return s;
}

void SoftBodyPlant::restoreState(const PlantState& s) {
  btSoftBody& sb = *bt_->body;
  DS_REQUIRE(s.positions.size() == 3 * static_cast<std::size_t>(sb.m_nodes.size()) &&
                 s.velocities.size() == s.positions.size(),
             "SoftBodyPlant::restoreState", "the state belongs to a different mesh");
  for (int i = 0; i < sb.m_nodes.size(); ++i) {
    btSoftBody::Node& n = sb.m_nodes[i];
    const std::size_t o = 3 * static_cast<std::size_t>(i);
    n.m_x.setValue(s.positions[o], s.positions[o + 1], s.positions[o + 2]);
    n.m_v.setValue(s.velocities[o], s.velocities[o + 1], s.velocities[o + 2]);
    n.m_q = n.m_x;
    n.m_vn = n.m_v;
  }
  x_ = s.x;
  R_ = s.R;
  target_ = s.x;
  ticks_ = s.ticks;
  healthy_ = true;
}

void SoftBodyPlant::oracleColumns(const OracleConfig& c, int columns, Eigen::Ref<MatX> J) {
  DS_REQUIRE(c.step > 0 && c.ramp_ticks >= 1 && c.settle_ticks >= 0 && c.settle_block >= 1 &&
                 c.max_settle_ticks >= c.settle_ticks && c.settle_tolerance >= 0 &&
                 c.rotation_step > 0,
             "oracleMarkerJacobian",
             "need step > 0, ramp_ticks >= 1, settle_ticks >= 0, settle_block >= 1, "
             "max_settle_ticks >= settle_ticks, settle_tolerance >= 0, rotation_step > 0");
  const PlantState saved = saveState();
  const int k = markerCount();
  MarkerPoints rp(k, 3), rm(k, 3), before(k, 3);
  oracle_settle_ticks_ = 0;
  for (int j = 0; j < columns; ++j) {
    const bool turn = j >= kDof;  // columns 4-6: a rotation about world axis j - 3 through x
    const double step_j = turn ? c.rotation_step : c.step;
    for (int sign : {1, -1}) {
      restoreState(saved);
      const Vec3 x_goal = turn ? saved.x : Vec3(saved.x + sign * c.step * Vec3::Unit(j));
      const Eigen::AngleAxisd by(turn ? sign * c.rotation_step : 0.0,
                                 Vec3::Unit(turn ? j - kDof : 0));
      const Mat3 R_goal = turn ? Mat3(by.toRotationMatrix() * saved.R) : saved.R;
      auto toward = [&](double f) {
        if (!turn) return step(saved.x + (x_goal - saved.x) * f);
        return stepPose(x_goal, Eigen::AngleAxisd(f * by.angle(), by.axis()) * saved.R);
      };
      for (int t = 1; t <= c.ramp_ticks; ++t) toward(static_cast<double>(t) / c.ramp_ticks);
      int held = 0;
      for (; held < c.settle_ticks; ++held) stepPose(x_goal, R_goal);
      MarkerPoints& r = sign > 0 ? rp : rm;
      markerPositions(r);
      while (held < c.max_settle_ticks) {
        before = r;
        const int block = std::min(c.settle_block, c.max_settle_ticks - held);
        for (int t = 0; t < block; ++t) stepPose(x_goal, R_goal);
        held += block;
        markerPositions(r);
        if ((r - before).rowwise().norm().maxCoeff() <= c.settle_tolerance * step_j) break;
      }
      oracle_settle_ticks_ = std::max(oracle_settle_ticks_, held);
    }
    for (int i = 0; i < k; ++i) {
      J.block<3, 1>(3 * i, j) = (rp.row(i) - rm.row(i)).transpose() / (2.0 * step_j);
    }
  }
  restoreState(saved);
}

PointJacobian3D SoftBodyPlant::oracleMarkerJacobian(const OracleConfig& c) {
  PointJacobian3D J(3 * markerCount(), kDof);
  oracleColumns(c, kDof, J);
  return J;
}

TwistJacobian3D SoftBodyPlant::oracleMarkerTwistJacobian(const OracleConfig& c) {
  TwistJacobian3D J(3 * markerCount(), 6);
  oracleColumns(c, 6, J);
  return J;
}

namespace {

// ds_i/dr_i (eq 10) times the rows of marker i of a marker Jacobian (3k x n into 2k x n).
template <class Out, class In>
void toPixels(const PerspectiveCamera& cam, const SoftBodyPlant& p, const In& Jr, Out& Js) {
  for (int i = 0; i < p.markerCount(); ++i) {
    const Vec3 r = p.marker(i);
    const double z = cam.depth(r);
    const Vec2 s = cam.project(r);
    const Mat23 dsdr = (cam.G() - s * cam.g3().transpose()) / z;
    Js.middleRows(2 * i, 2) = dsdr * Jr.middleRows(3 * i, 3);
  }
}

}  // namespace

PointJacobian SoftBodyPlant::oraclePixelJacobian(const OracleConfig& c) {
  const PointJacobian3D Jr = oracleMarkerJacobian(c);
  PointJacobian Js(2 * markerCount(), kDof);
  toPixels(scene_.camera.camera(), *this, Jr, Js);
  return Js;
}

PixelTwistJacobian SoftBodyPlant::oraclePixelTwistJacobian(const OracleConfig& c) {
  const TwistJacobian3D Jr = oracleMarkerTwistJacobian(c);
  PixelTwistJacobian Js(2 * markerCount(), 6);
  toPixels(scene_.camera.camera(), *this, Jr, Js);
  return Js;
}

}  // namespace deformservo::plant
