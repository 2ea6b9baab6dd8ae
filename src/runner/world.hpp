#pragma once
// The deformable object as the runner moves it (internal to the runner): the Bullet plant or an
// analytic scene behind one interface, and the target's motion on a copy of it.

#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include <deformservo/config/scene.hpp>
#include <deformservo/core/check.hpp>
#include <deformservo/model/analytic_scenes.hpp>
#include <deformservo/plant/oracle_worker.hpp>
#include <deformservo/plant/soft_body_plant.hpp>
#include <deformservo/runner/builders.hpp>
#include <deformservo/runner/experiment.hpp>

namespace deformservo::runner {

inline long ticksFor(double seconds, double dt) { return std::lround(seconds / dt); }

// --- The deformable object -------------------------------------------------------------------

/// Marker world positions as a function of the end-effector's path.
class World {
 public:
  virtual ~World() = default;
  virtual int markerCount() const = 0;
  virtual Vec3 x() const = 0;
  /// One control tick with the end-effector at x (m, scene frame).
  virtual void step(const Vec3& x) = 0;
  virtual void markers(std::vector<Vec3>& r) const = 0;
  /// Starts the true pixel Jacobian ds/dx (2k x 3, px/m) at the current state, for evaluation
  /// only: the Bullet plant's runs on a thread of its own (plant::OracleWorker) while the run
  /// goes on. One at a time: collect it before the next start.
  virtual void startOracle() = 0;
  /// The oracle started last, waiting for it.
  virtual void collectOracle(PointJacobian& Js) = 0;
  virtual bool healthy() const { return true; }
  /// What the camera sees of the object and the tool (sceneFacets); none for an analytic scene.
  virtual void facets(std::vector<Facet>& out) const { out.clear(); }
};

class BulletWorld final : public World {
 public:
  explicit BulletWorld(const config::SceneSpec& s, plant::OracleConfig oracle = {})
      : plant_(s), oracle_(s, oracle) {}
  int markerCount() const override { return plant_.markerCount(); }
  Vec3 x() const override { return plant_.endEffector(); }
  void step(const Vec3& x) override { plant_.step(x); }
  void markers(std::vector<Vec3>& r) const override {
    r.resize(static_cast<std::size_t>(plant_.markerCount()));
    for (int i = 0; i < plant_.markerCount(); ++i)
      r[static_cast<std::size_t>(i)] = plant_.marker(i);
  }
  void startOracle() override { oracle_.start(plant_); }
  void collectOracle(PointJacobian& Js) override { Js = oracle_.collect(); }
  bool healthy() const override { return plant_.healthy(); }
  void facets(std::vector<Facet>& out) const override { sceneFacets(plant_, out); }
  plant::SoftBodyPlant& plant() { return plant_; }

 private:
  plant::SoftBodyPlant plant_;
  plant::OracleWorker oracle_;
};

class AnalyticWorld final : public World {
 public:
  explicit AnalyticWorld(AnalyticScene s) : scene_(std::move(s)), x_(scene_.x0) {}
  int markerCount() const override { return scene_.plant.markerCount(); }
  Vec3 x() const override { return x_; }
  void step(const Vec3& x) override { x_ = x; }
  void markers(std::vector<Vec3>& r) const override {
    r.resize(static_cast<std::size_t>(markerCount()));
    for (int i = 0; i < markerCount(); ++i)
      r[static_cast<std::size_t>(i)] = scene_.plant.point(i, x_);
  }
  void startOracle() override { Js_ = scene_.plant.pointJacobian(x_); }
  void collectOracle(PointJacobian& Js) override { Js = Js_; }

 private:
  AnalyticScene scene_;
  Vec3 x_;
  PointJacobian Js_;
};

inline std::unique_ptr<World> makeWorld(const ExperimentSpec& e) {
  if (e.plant == PlantKind::kBullet) return std::make_unique<BulletWorld>(e.scene, oracleConfig(e));
  return std::make_unique<AnalyticWorld>(makeAnalyticScene(e.scene.name));
}

inline void holdStill(World& w, double seconds, double dt) {
  const Vec3 x = w.x();
  for (long i = 0; i < ticksFor(seconds, dt); ++i) w.step(x);
}

/// The experiment's hold (arm still, e.hold s). Throws config::ConfigError ("material", the
/// scene file) if a marker travels more than the object's largest edge meanwhile: the material
/// cannot carry the object's weight (a scene problem, not the camera's).
inline void settleAtRest(World& w, const ExperimentSpec& e) {
  std::vector<Vec3> r0, r;
  w.markers(r0);
  holdStill(w, e.hold, e.period);
  w.markers(r);
  const double size = e.plant == PlantKind::kBullet ? e.scene.object.size.maxCoeff()
                                                    : std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < r.size() && i < r0.size(); ++i) {
    const double moved = (r[i] - r0[i]).norm();
    if (!(moved <= size)) {
      throw config::ConfigError(
          e.scene.file, 0, "material",
          describe("marker ", i, " moved ", moved, " m while the object was held still (the ",
                   "object is ", size, " m long): the object collapses under its own weight; ",
                   "check material.young_modulus, material.density and simulation.gravity"));
    }
  }
}

/// From rest to the experiment's target: the analytic scene's x_target, or the displacement
/// ramped over target.ramp and held target.settle s.
inline void moveToTarget(World& w, const ExperimentSpec& e) {
  if (e.target.scene_target) {
    w.step(makeAnalyticScene(e.scene.name).x_target);
    return;
  }
  const Vec3 x0 = w.x();
  const long ramp = std::max(1L, ticksFor(e.target.ramp, e.period));
  for (long i = 1; i <= ramp; ++i) {
    w.step(x0 + *e.target.displacement * (static_cast<double>(i) / static_cast<double>(ramp)));
  }
  holdStill(w, e.target.settle, e.period);
}

}  // namespace deformservo::runner
