#include <cmath>

#include <Eigen/Dense>

#include <deformservo/core/check.hpp>
#include <deformservo/model/analytic_scenes.hpp>

namespace deformservo {

namespace {

// The object sits around c, seen by a 640 x 480 camera 0.8 m away, tilted so that no image axis
// is aligned with a world axis: the controllers must not rely on it.
const Vec3 kCentre(0.5, 0.15, -0.15);

CameraRig paperRig() {
  CameraRig rig;
  rig.eye = kCentre + Vec3(0.75, -0.2, 0.2);
  rig.target = kCentre;
  rig.up = Vec3(0.05, 0.0, 1.0);
  return rig;
}

Mat3 coupling(double a, double b, double c, double d, double e, double f) {
  Mat3 m;
  m << 0, a, b, c, 0, d, e, f, 0;
  return m;
}

// Markers at rest positions p_i when the gripper is at x0: r_i = C_i (x - x0) + p_i.
AffineDeformation makeModel(const std::vector<Mat3>& C, const std::vector<Vec3>& rest,
                            const Vec3& x0) {
  AffineDeformation model;
  for (std::size_t i = 0; i < C.size(); ++i) {
    model.C.push_back(C[i]);
    model.o.push_back(rest[i] - C[i] * x0);
  }
  return model;
}

// Finds the end-effector position whose features differ from those at x0 by -dy0 (so that
// Delta y(0) = dy0), by damped Gauss-Newton on the exact plant: the target is reachable by
// construction. Throws if it does not converge.
Vec3 solveTarget(const AnalyticPlant& plant, const FeatureStack& f, const Vec3& x0,
                 const VecX& dy0) {
  const VecX y0 = f.value(plant.pixels(x0));
  const VecX goal = y0 - dy0;
  Vec3 x = x0;
  VecX y(f.dimension()), err(f.dimension());
  DeformationJacobian J(f.dimension(), kDof);
  for (int it = 0; it < 200; ++it) {
    const VecX s = plant.pixels(x);
    f.evaluate(s, plant.pointJacobian(x), y, J);
    f.error(y, goal, err);
    if (err.norm() < 1e-12) return x;
    Vec3 step = J.completeOrthogonalDecomposition().solve(err);
    if (step.norm() > 0.01) step *= 0.01 / step.norm();  // 1 cm trust region
    x -= step;
  }
  throw std::logic_error("analytic scene: target solve did not converge");
}

AnalyticScene finish(std::string name, const CameraRig& rig, const AffineDeformation& model,
                     const Vec3& x0, FeatureStack f, const VecX& dy0) {
  AnalyticPlant plant(model, rig.camera());
  const Vec3 xt = solveTarget(plant, f, x0, dy0);
  VecX y_star = f.value(plant.pixels(xt));
  return AnalyticScene{std::move(name),  rig, std::move(plant), x0, xt, std::move(f),
                       std::move(y_star)};
}

}  // namespace

AnalyticScene makeBeamScene() {
  // A beam clamped above marker 0; markers 0 and 1 sit near the clamp and barely move, marker 2
  // is next to the gripper and follows it: the curvature through them measures the bending.
  const Vec3 x0 = kCentre + Vec3(0, 0, -0.08);
  const std::vector<Vec3> rest = {kCentre + Vec3(0, 0, 0.06), kCentre, kCentre + Vec3(0, 0, -0.06)};
  // Pushing towards the camera (world x) bows the middle marker sideways: that mostly changes
  // the curvature; sideways motion (world y) swings marker 2: that mostly changes the angle.
  const std::vector<Mat3> C = {
      0.03 * Mat3::Identity() + coupling(0.004, 0.0, -0.003, 0.002, 0.0, 0.001),
      Vec3(0.1, 0.15, 0.1).asDiagonal().toDenseMatrix() +
          coupling(0.02, -0.01, 0.45, 0.03, -0.02, 0.01),
      Vec3(0.8, 0.9, 0.85).asDiagonal().toDenseMatrix() +
          coupling(0.05, 0.02, -0.04, 0.06, 0.03, -0.05)};
  FeatureStack f(3);
  f.emplace<CurvatureFeature>(0, 1, 2, CurvatureSign::kSigned);
  f.emplace<LineAngleFeature>(0, 2, AngleReference::kVertical);
  return finish("beam", paperRig(), makeModel(C, rest, x0), x0, std::move(f),
                (VecX(2) << 0.7, 0.4).finished());
}

AnalyticScene makeFoamScene() {
  // A sheet held along its top edge and pushed by a rod at its lower centre: markers low on the
  // sheet follow the rod more; left and right halves twist in opposite senses under depth
  // motion, which is what makes the three angles independently controllable.
  const Vec3 x0 = kCentre + Vec3(0, 0, -0.12);
  const std::vector<Vec3> rest = {
      kCentre + Vec3(0, -0.07, 0.10),  kCentre + Vec3(0, -0.07, 0.05),   // left vertical line
      kCentre + Vec3(0, 0.07, 0.10),   kCentre + Vec3(0, 0.07, 0.05),    // right vertical line
      kCentre + Vec3(0, -0.04, -0.05), kCentre + Vec3(0, 0.04, -0.05)};  // horizontal line
  // Each line answers mostly to one axis: sideways motion (world y) swings the left line, depth
  // motion (world x) twists the right line, vertical motion (world z) tilts the lower line
  // because its two ends are held differently.
  auto diag = [](double a, double b, double c) {
    return Vec3(a, b, c).asDiagonal().toDenseMatrix();
  };
  const std::vector<Mat3> C = {
      diag(0.05, 0.05, 0.05) + coupling(0.01, 0.01, -0.02, 0.01, 0.01, 0.0),
      diag(0.50, 0.80, 0.45) + coupling(0.05, -0.02, 0.05, 0.05, 0.03, -0.02),
      diag(0.05, 0.05, 0.05) + coupling(-0.01, 0.01, 0.02, -0.01, 0.0, 0.01),
      diag(0.50, 0.10, 0.45) + coupling(-0.05, 0.02, 0.80, -0.05, -0.03, 0.02),
      diag(0.70, 0.30, 0.95) + coupling(0.03, 0.05, 0.05, 0.05, -0.04, 0.02),
      diag(0.70, 0.30, 0.20) + coupling(-0.03, -0.05, -0.05, -0.05, 0.04, -0.02)};
  FeatureStack f(6);
  f.emplace<LineAngleFeature>(0, 1, AngleReference::kVertical);
  f.emplace<LineAngleFeature>(2, 3, AngleReference::kVertical);
  f.emplace<LineAngleFeature>(4, 5, AngleReference::kHorizontal);
  return finish("foam", paperRig(), makeModel(C, rest, x0), x0, std::move(f),
                (VecX(3) << 1.0, 0.8, 0.5).finished());
}

AnalyticScene makePointScene() {
  // One marker on the beam of Fig 15, near the gripper, seen from 0.5 m; Fig 16's x(t_j) are
  // around this x0.
  const Vec3 x0(0.50, 0.15, -0.15);
  const std::vector<Vec3> rest = {x0 + Vec3(0, 0.0, 0.03)};
  const std::vector<Mat3> C = {Vec3(0.8, 0.85, 0.75).asDiagonal().toDenseMatrix() +
                               coupling(0.05, -0.03, 0.04, 0.02, -0.05, 0.03)};
  CameraRig rig;
  rig.eye = x0 + Vec3(0.45, -0.15, 0.15);
  rig.target = x0;
  rig.up = Vec3(0.05, 0.0, 1.0);
  FeatureStack f(1);
  f.emplace<PointFeature>(0);
  // About 100 px of image motion (section 6.4's task), reachable by construction.
  return finish("point", rig, makeModel(C, rest, x0), x0, std::move(f),
                (VecX(2) << -70.0, 70.0).finished());
}

AnalyticScene makeAnalyticScene(const std::string& name) {
  if (name == "beam") return makeBeamScene();
  if (name == "foam") return makeFoamScene();
  if (name == "point") return makePointScene();
  throw std::invalid_argument(
      describe("unknown analytic scene '", name, "' (expected beam, foam or point)"));
}

AnalyticPlant makeSheetPlant(int k) {
  DS_REQUIRE(k > 0, "makeSheetPlant", describe("k must be positive, got ", k));
  const int cols = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(k))));
  std::vector<Mat3> C;
  std::vector<Vec3> rest;
  const Vec3 x0 = kCentre;
  for (int i = 0; i < k; ++i) {
    const double u = cols > 1 ? static_cast<double>(i % cols) / (cols - 1) - 0.5 : 0.0;
    const double w = cols > 1 ? static_cast<double>(i / cols) / (cols - 1) - 0.5 : 0.0;
    rest.push_back(kCentre + Vec3(0.0, 0.3 * u, 0.3 * w));
    const double follow = 0.2 + 0.6 * (0.5 - w);  // lower rows follow the end-effector more
    C.push_back(follow * Mat3::Identity() +
                coupling(0.05 * u, 0.02, -0.03 * w, 0.04 * u, 0.01, 0.02 * w));
  }
  return AnalyticPlant(makeModel(C, rest, x0), paperRig().camera());
}

}  // namespace deformservo
