// The Bullet plant against independent truths: mesh geometry, kinematic tool tracking, the
// affine local model (eq 3), determinism, the oracle against a real displacement, stability.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <deformservo/plant/oracle_worker.hpp>
#include <deformservo/plant/soft_body_plant.hpp>

#include "plant_support.hpp"
#include "support/seeded.hpp"

namespace deformservo::plant {
namespace {

using testing::displace;
using testing::hold;
using testing::paperScene;

TEST(TetMesh, BoxVolumeAreaAndConformity) {
  const Vec3 size(0.04, 0.05, 0.40);
  const TetMesh m = makeBoxMesh(Vec3(0.1, 0.2, 0.3), size, {3, 4, 6});
  EXPECT_EQ(m.nodes.size(), 3u * 4u * 6u);
  EXPECT_EQ(m.tets.size(), 5u * 2u * 3u * 5u);
  double vol = 0.0;
  for (int t = 0; t < static_cast<int>(m.tets.size()); ++t) {
    EXPECT_GT(m.volume(t, m.nodes), 0.0);
    vol += m.volume(t, m.nodes);
  }
  EXPECT_NEAR(vol, size.prod(), 1e-12);
  // A conforming mesh has only the box's faces on its boundary: their area is the box's, and the
  // outward normals integrate to zero.
  double area = 0.0;
  Vec3 normal_sum = Vec3::Zero();
  for (const auto& f : m.surface) {
    const Vec3 n = 0.5 * (m.nodes[f[1]] - m.nodes[f[0]]).cross(m.nodes[f[2]] - m.nodes[f[0]]);
    area += n.norm();
    normal_sum += n;
    // Outward: the normal points away from the box centre.
    const Vec3 c = (m.nodes[f[0]] + m.nodes[f[1]] + m.nodes[f[2]]) / 3.0 - Vec3(0.1, 0.2, 0.3);
    EXPECT_GT(n.dot(c), 0.0);
  }
  EXPECT_NEAR(area, 2.0 * (size.x() * size.y() + size.y() * size.z() + size.x() * size.z()), 1e-12);
  EXPECT_LT(normal_sum.norm(), 1e-12);
}

TEST(TetMesh, EmbeddingReproducesThePoint) {
  DS_SEEDED_RNG(rng);
  const TetMesh m = makeBoxMesh(Vec3::Zero(), Vec3(1, 2, 3), {3, 3, 4});
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  for (int c = 0; c < 50; ++c) {
    const Vec3 p(u(rng), 2 * u(rng), 3 * u(rng));
    const Embedding e = embedPoint(m, p);
    Vec3 q = Vec3::Zero();
    for (int j = 0; j < 4; ++j) q += e.weight(j) * m.nodes[e.node[j]];
    EXPECT_LT((q - p).norm(), 1e-12);
    EXPECT_NEAR(e.weight.sum(), 1.0, 1e-12);
    EXPECT_GE(e.weight.minCoeff(), -1e-9);
  }
  EXPECT_THROW(embedPoint(m, Vec3(0.6, 0, 0)), std::invalid_argument);
}

TEST(TetMesh, RegionsBetweenNodeLayersGrowToTheNearestLayer) {
  // Layers at x in {-0.5, 0, 0.5}, y in {-1, 0, 1}, z in {-1.5, -0.5, 0.5, 1.5} (object frame).
  const Vec3 c(0.1, 0.2, 0.3);
  const TetMesh m = makeBoxMesh(c, Vec3(1, 2, 3), {3, 3, 4});
  auto layerCount = [&](const std::vector<int>& sel, int axis) {
    std::vector<double> v;
    for (int i : sel) v.push_back(m.nodes[static_cast<std::size_t>(i)](axis) - c(axis));
    std::sort(v.begin(), v.end());
    return std::unique(v.begin(), v.end(),
                       [](double a, double b) { return std::abs(a - b) < 1e-12; }) -
           v.begin();
  };
  // Inside on every axis: exactly the nodes in the box.
  std::vector<int> sel = selectRegion(m, c, {Vec3(-0.6, -1.1, 1.4), Vec3(0.6, 1.1, 1.6)});
  EXPECT_EQ(sel.size(), 9u);
  for (int i : sel) EXPECT_NEAR(m.nodes[static_cast<std::size_t>(i)].z() - c.z(), 1.5, 1e-12);
  // z in [0.6, 0.9]: no layer inside, 0.5 is nearest its middle 0.75 (1.5 is 0.75 away).
  sel = selectRegion(m, c, {Vec3(-0.6, -1.1, 0.6), Vec3(0.6, 1.1, 0.9)});
  ASSERT_EQ(sel.size(), 9u);
  for (int i : sel) EXPECT_NEAR(m.nodes[static_cast<std::size_t>(i)].z() - c.z(), 0.5, 1e-12);
  // A plane exactly between two layers takes both; the other axes keep their own ranges.
  sel = selectRegion(m, c, {Vec3(-0.1, 0.2, 1.0), Vec3(0.1, 0.6, 1.0)});
  EXPECT_EQ(layerCount(sel, 2), 2);
  EXPECT_EQ(layerCount(sel, 0), 1);  // x = 0, inside [-0.1, 0.1]
  EXPECT_EQ(layerCount(sel, 1), 1);  // y in [0.2, 0.6]: its middle 0.4 is nearest y = 0
  EXPECT_EQ(sel.size(), 2u);
  // A box beside the object selects nothing sensible: an error naming the axis.
  try {
    selectRegion(m, c, {Vec3(-0.5, -1, 1.6), Vec3(0.5, 1, 1.7)});
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("z range"), std::string::npos) << e.what();
  }
}

TEST(SoftBodyPlant, ToolAndFixturesHoldTheSamePlaceAtAnyResolution) {
  // The shipped regions, on meshes whose layers do and do not pass through them: every one
  // builds, and the held nodes stay within half a cell of the region on every axis.
  for (const char* name : {"beam", "foam"}) {
    const config::SceneSpec base = paperScene(name);
    for (const std::array<int, 3>& n : std::vector<std::array<int, 3>>{
             {2, 5, 8}, {2, 7, 10}, {3, 10, 17}, {4, 8, 14}, {5, 5, 21}, {3, 11, 17}}) {
      config::SceneSpec s = base;
      s.object.nodes = n;
      SCOPED_TRACE(std::string(name) + " nodes " + std::to_string(n[0]) + "x" +
                   std::to_string(n[1]) + "x" + std::to_string(n[2]));
      const SoftBodyPlant p(s);
      Vec3 cell;
      for (int a = 0; a < 3; ++a) cell(a) = s.object.size(a) / (n[a] - 1);
      auto check = [&](const std::vector<int>& nodes, const config::BoxRegion& r) {
        ASSERT_FALSE(nodes.empty());
        for (int i : nodes) {
          const Vec3 q = p.mesh().nodes[static_cast<std::size_t>(i)] - s.object.centre;
          for (int a = 0; a < 3; ++a) {
            EXPECT_GE(q(a), r.min(a) - 0.5 * cell(a) - 1e-9);
            EXPECT_LE(q(a), r.max(a) + 0.5 * cell(a) + 1e-9);
          }
        }
      };
      check(p.toolNodes(), s.effector.region);
      check(p.fixedNodes(), s.fixtures[0].region);
    }
  }
}

TEST(SoftBodyPlant, SceneErrorsNameFileAndKey) {
  config::SceneSpec s = paperScene("beam");
  s.fixtures[0].region.min = Vec3(-0.02, -0.025, 0.21);  // above the beam's top (z = 0.2)
  s.fixtures[0].region.max = Vec3(0.02, 0.025, 0.25);
  try {
    SoftBodyPlant p(s);
    FAIL() << "no error";
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(e.file(), s.file);
    EXPECT_EQ(e.key(), "fixtures[0]");
    EXPECT_NE(std::string(e.what()).find("misses the object"), std::string::npos) << e.what();
  }
  s = paperScene("beam");
  s.effector.region = s.fixtures[0].region;
  try {
    SoftBodyPlant p(s);
    FAIL() << "no error";
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(e.key(), "effector");
    EXPECT_NE(std::string(e.what()).find("beam.yaml"), std::string::npos);
  }
}

TEST(SoftBodyPlant, RestsNearItsRestShapeAndTheToolTracksX) {
  const config::SceneSpec s = paperScene("beam");
  SoftBodyPlant p(s);
  EXPECT_EQ(p.nodeCount(), 3 * 3 * 11);
  EXPECT_EQ(p.markerCount(), 3);
  hold(p, 250);
  EXPECT_TRUE(p.healthy());
  EXPECT_LT(p.kineticEnergy(), 1e-9);
  for (int i = 0; i < p.markerCount(); ++i) {
    // Gravity along the beam compresses it by well under a millimetre.
    EXPECT_LT((p.marker(i) - (s.object.centre + s.markers[i].position)).norm(), 1e-3);
  }
  const Vec3 dx(0.01, -0.02, 0.005);
  displace(p, dx, 25, 0);
  const std::vector<Vec3> x = p.nodePositions();
  for (int n : p.toolNodes()) {
    EXPECT_LT((x[n] - (p.mesh().nodes[n] + dx)).norm(), 1e-6);
  }
  for (int n : p.fixedNodes()) EXPECT_LT((x[n] - p.mesh().nodes[n]).norm(), 1e-6);
  EXPECT_EQ(p.endEffector(), s.x0() + dx);
  EXPECT_NEAR(p.time(), 275 * 0.004, 1e-12);
}

TEST(SoftBodyPlant, ApplyVelocityNeedsAWholeNumberOfTicks) {
  SoftBodyPlant p(paperScene("point"));
  const Vec3 x0 = p.endEffector();
  EXPECT_TRUE(p.applyVelocity(Vec3(0.01, 0, 0), 0.02));
  EXPECT_EQ(p.ticks(), 5);
  EXPECT_NEAR((p.endEffector() - x0 - Vec3(2e-4, 0, 0)).norm(), 0.0, 1e-15);
  EXPECT_THROW(p.applyVelocity(Vec3::Zero(), 0.003), std::invalid_argument);
  EXPECT_THROW(p.applyVelocity(Vec3(NAN, 0, 0), 0.004), std::invalid_argument);
  const Vec3 x1 = p.endEffector() + Vec3(0, 0, 1e-4);
  p.setEndEffectorTarget(x1);
  EXPECT_TRUE(p.step());
  EXPECT_EQ(p.endEffector(), x1);
  EXPECT_TRUE(p.step());  // holds the reached target
  EXPECT_EQ(p.endEffector(), x1);
}

// Eq 3: around a configuration, r_i = C_i dx + o_i. Least squares over random small
// displacements (each from the same saved state) must explain the marker motion.
class AffineResponse : public ::testing::TestWithParam<const char*> {};

TEST_P(AffineResponse, LinearFitExplainsSmallDisplacements) {
  DS_SEEDED_RNG(rng);
  SoftBodyPlant p(paperScene(GetParam()));
  hold(p, 250);
  const PlantState rest = p.saveState();
  const MarkerPoints r0 = p.markerPositions();
  const int k = p.markerCount();
  const int samples = 10;
  std::normal_distribution<double> n01(0.0, 1.0);
  MatX A(samples, 4);  // [dx^T 1]
  MatX B(samples, 3 * k);
  for (int c = 0; c < samples; ++c) {
    Vec3 dx(n01(rng), n01(rng), n01(rng));
    dx *= 0.005 / dx.norm();  // 5 mm
    p.restoreState(rest);
    displace(p, dx);
    const MarkerPoints r = p.markerPositions();
    A.row(c) << dx.transpose(), 1.0;
    for (int i = 0; i < k; ++i) B.block<1, 3>(c, 3 * i) = r.row(i) - r0.row(i);
  }
  const MatX X = A.colPivHouseholderQr().solve(B);
  const MatX residual = A * X - B;
  const double explained = 1.0 - residual.squaredNorm() / B.squaredNorm();
  std::printf("[ AFFINE   ] %s: R^2 = %.6f, rms residual %.2e m, rms motion %.2e m\n", GetParam(),
              explained, std::sqrt(residual.squaredNorm() / residual.size()),
              std::sqrt(B.squaredNorm() / B.size()));
  // Stated tolerance: the affine model explains >= 99 % of the variance of 5 mm responses and
  // the residual is below 2 % of the typical marker motion.
  EXPECT_GT(explained, 0.99);
  EXPECT_LT(residual.norm(), 0.02 * B.norm() + 1e-7);
}

INSTANTIATE_TEST_SUITE_P(Scenes, AffineResponse, ::testing::Values("beam", "foam", "point"));

TEST(SoftBodyPlant, SameCommandsGiveBitIdenticalMarkers) {
  for (const char* name : {"beam", "foam"}) {
    SCOPED_TRACE(name);
    const config::SceneSpec s = paperScene(name);
    SoftBodyPlant a(s), b(s);
    for (int t = 0; t < 300; ++t) {
      const Vec3 x = testing::slowPath(s.x0(), t * s.simulation.tick);
      a.step(x);
      b.step(x);
      const MarkerPoints ra = a.markerPositions(), rb = b.markerPositions();
      ASSERT_TRUE((ra.array() == rb.array()).all()) << "tick " << t;
    }
    EXPECT_EQ(a.kineticEnergy(), b.kineticEnergy());
  }
}

TEST(SoftBodyPlant, RestoredStateContinuesTheSameRun) {
  const config::SceneSpec s = paperScene("foam");
  SoftBodyPlant p(s);
  for (int t = 0; t < 100; ++t) p.step(testing::slowPath(s.x0(), t * 0.004));
  const PlantState mid = p.saveState();
  for (int t = 100; t < 200; ++t) p.step(testing::slowPath(s.x0(), t * 0.004));
  const MarkerPoints first = p.markerPositions();
  p.restoreState(mid);
  EXPECT_EQ(p.ticks(), 100);
  for (int t = 100; t < 200; ++t) p.step(testing::slowPath(s.x0(), t * 0.004));
  EXPECT_LT((p.markerPositions() - first).cwiseAbs().maxCoeff(), 1e-6);
}

// The oracle against the real thing: a separate displacement of the plant along a random
// direction moves the markers by J dx.
TEST(SoftBodyPlant, OracleMatchesARealDisplacement) {
  DS_SEEDED_RNG(rng);
  for (const char* name : {"beam", "foam"}) {
    SCOPED_TRACE(name);
    SoftBodyPlant p(paperScene(name));
    hold(p, 250);
    const MarkerPoints r0 = p.markerPositions();
    const PointJacobian3D J = p.oracleMarkerJacobian();
    const PointJacobian Js = p.oraclePixelJacobian();
    // The oracle leaves the state as it found it.
    EXPECT_TRUE(((p.markerPositions() - r0).array() == 0.0).all());
    EXPECT_EQ(J.rows(), 3 * p.markerCount());
    std::normal_distribution<double> n01(0.0, 1.0);
    Vec3 dx(n01(rng), n01(rng), n01(rng));
    dx *= 0.002 / dx.norm();
    const PerspectiveCamera cam = p.scene().camera.camera();
    VecX s0(2 * p.markerCount());
    for (int i = 0; i < p.markerCount(); ++i) s0.segment<2>(2 * i) = cam.project(p.marker(i));
    displace(p, dx);
    VecX dr(3 * p.markerCount()), ds(2 * p.markerCount());
    for (int i = 0; i < p.markerCount(); ++i) {
      dr.segment<3>(3 * i) = (p.marker(i) - r0.row(i).transpose());
      ds.segment<2>(2 * i) = cam.project(p.marker(i)) - s0.segment<2>(2 * i);
    }
    // Stated tolerance: 3 % of the motion (second-order terms of a 2 mm step plus float noise).
    EXPECT_LT((J * dx - dr).norm(), 0.03 * dr.norm()) << (J * dx - dr).transpose();
    EXPECT_LT((Js * dx - ds).norm(), 0.03 * ds.norm()) << (Js * dx - ds).transpose();
  }
}

// A turned tool: its held nodes sit at x + R (p_rest - x_rest), the fixtures stay, and the
// orientation is part of the saved state and kept by later translations.
TEST(SoftBodyPlant, ToolTurnsItsHeldNodesAboutX) {
  const config::SceneSpec s = paperScene("beam");
  SoftBodyPlant p(s);
  hold(p, 100);
  const Vec3 dx(0.005, -0.01, 0.0);
  const Eigen::AngleAxisd turn(0.15, Vec3(1.0, -2.0, 0.5).normalized());
  const Mat3 R = turn.toRotationMatrix();
  for (int t = 1; t <= 50; ++t) {
    const double f = t / 50.0;
    EXPECT_TRUE(p.stepPose(s.x0() + f * dx,
                           Eigen::AngleAxisd(f * turn.angle(), turn.axis()).toRotationMatrix()));
  }
  EXPECT_LT((p.toolOrientation() - R).norm(), 1e-12);
  const Vec3 x = s.x0() + dx;
  const std::vector<Vec3> nodes = p.nodePositions();
  for (int n : p.toolNodes()) {
    EXPECT_LT((nodes[n] - (x + R * (p.mesh().nodes[n] - s.x0()))).norm(), 1e-6);
  }
  for (int n : p.fixedNodes()) EXPECT_LT((nodes[n] - p.mesh().nodes[n]).norm(), 1e-6);
  const PlantState turned = p.saveState();
  hold(p, 10);  // step(x) keeps the orientation
  EXPECT_EQ(p.toolOrientation(), turned.R);
  SoftBodyPlant q(s);
  q.restoreState(turned);
  EXPECT_EQ(q.toolOrientation(), turned.R);
  EXPECT_THROW(p.stepPose(x, 2.0 * R), std::invalid_argument) << "not a rotation";
}

// The twist oracle against the real thing: a separate small twist of the tool (2 mm, 0.02 rad
// about a random axis) moves the markers by J (dx, dphi); its first three columns are the
// translation oracle's, bit for bit.
TEST(SoftBodyPlant, TwistOracleMatchesARealTwist) {
  DS_SEEDED_RNG(rng);
  std::normal_distribution<double> n01(0.0, 1.0);
  for (const char* name : {"beam", "foam"}) {
    SCOPED_TRACE(name);
    SoftBodyPlant p(paperScene(name));
    hold(p, 250);
    const MarkerPoints r0 = p.markerPositions();
    const TwistJacobian3D J = p.oracleMarkerTwistJacobian();
    EXPECT_TRUE(((p.markerPositions() - r0).array() == 0.0).all()) << "state restored";
    EXPECT_EQ(MatX(J.leftCols(3)), MatX(p.oracleMarkerJacobian()));
    const PixelTwistJacobian Js = p.oraclePixelTwistJacobian();
    Vec3 dx(n01(rng), n01(rng), n01(rng)), dphi(n01(rng), n01(rng), n01(rng));
    dx *= 0.002 / dx.norm();
    dphi *= 0.02 / dphi.norm();
    const PerspectiveCamera cam = p.scene().camera.camera();
    VecX s0(2 * p.markerCount());
    for (int i = 0; i < p.markerCount(); ++i) s0.segment<2>(2 * i) = cam.project(p.marker(i));
    const Vec3 x0 = p.endEffector();
    for (int t = 1; t <= 25; ++t) {
      const double f = t / 25.0;
      p.stepPose(x0 + f * dx,
                 Eigen::AngleAxisd(f * dphi.norm(), dphi.normalized()).toRotationMatrix());
    }
    hold(p, 75);
    Eigen::Matrix<double, 6, 1> twist;
    twist << dx, dphi;
    VecX dr(3 * p.markerCount()), ds(2 * p.markerCount());
    for (int i = 0; i < p.markerCount(); ++i) {
      dr.segment<3>(3 * i) = p.marker(i) - r0.row(i).transpose();
      ds.segment<2>(2 * i) = cam.project(p.marker(i)) - s0.segment<2>(2 * i);
    }
    const VecX rotation_only = J.rightCols(3) * dphi;
    std::printf("[  STATS   ] %s: |dr| %.3g mm, of it by the rotation %.3g mm; J error %.3g\n",
                name, 1e3 * dr.norm(), 1e3 * rotation_only.norm(),
                (J * twist - dr).norm() / dr.norm());
    EXPECT_GT(rotation_only.norm(), 0.2 * dr.norm()) << "the rotation moves the markers";
    // Stated tolerance: 5 % of the motion (second-order terms of the twist plus float noise).
    EXPECT_LT((J * twist - dr).norm(), 0.05 * dr.norm()) << (J * twist - dr).transpose();
    EXPECT_LT((Js * twist - ds).norm(), 0.05 * ds.norm()) << (Js * twist - ds).transpose();
  }
}

// The oracle on its own thread (a second plant restored from the run's state) is the run's own
// plant's oracle, while the run steps on; one at a time.
TEST(OracleWorker, IsThePlantsOwnOracleWhileTheRunGoesOn) {
  for (const char* name : {"beam", "foam"}) {
    SCOPED_TRACE(name);
    const config::SceneSpec s = paperScene(name);
    SoftBodyPlant p(s), twin(s);
    OracleWorker worker(s);
    EXPECT_FALSE(worker.pending());
    EXPECT_THROW(worker.collect(), std::logic_error);
    for (int t = 0; t < 150; ++t) {
      const Vec3 x = testing::slowPath(s.x0(), t * s.simulation.tick);
      p.step(x);
      twin.step(x);
    }
    worker.start(p);
    EXPECT_TRUE(worker.pending());
    EXPECT_THROW(worker.start(p), std::logic_error);
    const PointJacobian own = p.oraclePixelJacobian();  // restores p after
    for (int t = 150; t < 200; ++t) {
      const Vec3 x = testing::slowPath(s.x0(), t * s.simulation.tick);
      p.step(x);
      twin.step(x);
    }
    const PointJacobian Js = worker.collect();
    EXPECT_FALSE(worker.pending());
    ASSERT_EQ(Js.rows(), own.rows());
    EXPECT_LE((Js - own).cwiseAbs().maxCoeff(), 1e-9 * own.cwiseAbs().maxCoeff())
        << "worker\n"
        << Js << "\nplant\n"
        << own;
    EXPECT_EQ(worker.lastSettleTicks(), p.lastOracleSettleTicks());
    // Neither oracle moved the run: it is its twin's, which had none.
    EXPECT_TRUE(((p.markerPositions() - twin.markerPositions()).array() == 0.0).all());
    // The worker's plant serves the next one, from the run's new state.
    worker.start(p);
    const PointJacobian again = worker.collect();
    const PointJacobian own_again = p.oraclePixelJacobian();
    EXPECT_LE((again - own_again).cwiseAbs().maxCoeff(), 1e-9 * own_again.cwiseAbs().maxCoeff());
    EXPECT_GT((again - Js).cwiseAbs().maxCoeff(), 0.0) << "the state moved on";
  }
}

// The CG iteration cap of the scenes (6) binds during motion; against a run with 100
// iterations the marker trajectories stay within 0.5 mm, about 1 % of the 4 cm excursion
// (0.2 mm measured).
class IterationCap : public ::testing::TestWithParam<const char*> {};

TEST_P(IterationCap, KeepsTrajectoriesClose) {
  const config::SceneSpec capped = paperScene(GetParam());
  const config::SceneSpec fine = paperScene(GetParam(), {"simulation.cg_max_iterations=100"});
  ASSERT_LT(capped.simulation.cg_max_iterations, 100);
  SoftBodyPlant a(capped), b(fine);
  double worst = 0.0;
  for (int t = 0; t < 500; ++t) {
    const Vec3 x = testing::slowPath(capped.x0(), t * 0.004);
    a.step(x);
    b.step(x);
    worst = std::max(worst, (a.markerPositions() - b.markerPositions()).cwiseAbs().maxCoeff());
  }
  std::printf("[ CG CAP   ] %s: largest marker difference %.2e m\n", GetParam(), worst);
  EXPECT_LT(worst, 5e-4);
}

INSTANTIATE_TEST_SUITE_P(Scenes, IterationCap, ::testing::Values("beam", "foam"));

}  // namespace
}  // namespace deformservo::plant
