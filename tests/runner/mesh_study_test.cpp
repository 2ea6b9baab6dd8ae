// The mesh study against independent truth: its target is the runner's, its changes are the
// plain relative norms, and the beam's Jacobian at rest is converged at the shipped mesh.

#include <cmath>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include <deformservo/runner/mesh_study.hpp>
#include <deformservo/runner/runner.hpp>

namespace deformservo::runner {
namespace {

const std::string kConfigDir = DEFORMSERVO_CONFIG_DIR;

TEST(MeshStudy, ChangesAreRelativeToTheFinerMesh) {
  MeshLevel c, f;
  c.y_rest = Vec2(0.1, 0.2);
  f.y_rest = Vec2(0.1, 0.23);
  c.dy_target = Vec2(0.3, 0.4);
  f.dy_target = Vec2(0.0, 0.5);  // ||f|| = 0.5, ||c - f|| = ||(0.3, -0.1)|| = 0.3162
  c.J_rest = MatX::Identity(2, 3);
  f.J_rest = 2 * MatX::Identity(2, 3);  // ||c - f||_F / ||f||_F = sqrt(2) / sqrt(8) = 0.5
  c.J_target = f.J_target = MatX::Ones(2, 3);
  c.r_rest = {Vec3(0, 0, 0), Vec3(1, 1, 1)};
  f.r_rest = {Vec3(0, 0, 0.002), Vec3(1, 1, 1.001)};
  c.r_target = f.r_target = c.r_rest;
  const MeshChange m = meshChange(c, f);
  EXPECT_NEAR(m.y_rest, 0.03 / 0.5, 1e-12);
  EXPECT_NEAR(m.dy_target, std::sqrt(0.1) / 0.5, 1e-12);
  EXPECT_NEAR(m.J_rest, 0.5, 1e-12);
  EXPECT_EQ(m.J_target, 0.0);
  EXPECT_NEAR(m.marker_rest_mm, 2.0, 1e-9);
  EXPECT_EQ(m.marker_target_mm, 0.0);
  EXPECT_NEAR(m.worst(), std::sqrt(0.1) / 0.5, 1e-12);
}

TEST(MeshStudy, AtTheScenesMeshItsTargetIsTheRunners) {
  const ExperimentSpec e = loadExperiment(kConfigDir + "/beam_curvature_angle.yaml");
  MeshStudyOptions o;
  o.refinements = {1};
  const MeshStudy study = runMeshStudy(e, o);
  ASSERT_EQ(study.levels.size(), 1u);
  EXPECT_TRUE(study.changes.empty());
  const MeshLevel& L = study.levels[0];
  EXPECT_EQ(L.nodes, e.scene.object.nodes);
  EXPECT_EQ(L.node_count, 3 * 3 * 11);
  // The oracle at rest ran on the same plant and restored it: the target is computeTarget's.
  const VecX y_star = computeTarget(e);
  EXPECT_LT((L.y_rest + L.dy_target - y_star).norm(), 1e-9)
      << (L.y_rest + L.dy_target).transpose() << " vs " << y_star.transpose();
  EXPECT_EQ(L.ticks, std::lround((e.hold + e.target.ramp + e.target.settle) / e.period));
  ASSERT_EQ(L.J_target.rows(), 2);
  ASSERT_EQ(L.J_target.cols(), 3);
  EXPECT_TRUE(L.J_rest.allFinite() && L.J_target.allFinite());
  EXPECT_GT(L.J_target.norm(), 0.0);
}

TEST(MeshStudy, RefusesWhatHasNoMeshOrNoOrder) {
  MeshStudyOptions o;
  const ExperimentSpec analytic =
      loadExperiment(kConfigDir + "/beam_curvature_angle_analytic.yaml");
  EXPECT_THROW(runMeshStudy(analytic, o), std::invalid_argument);
  const ExperimentSpec beam = loadExperiment(kConfigDir + "/beam_curvature_angle.yaml");
  o.refinements = {2, 1};
  EXPECT_THROW(runMeshStudy(beam, o), std::invalid_argument);
  o.refinements = {0};
  EXPECT_THROW(runMeshStudy(beam, o), std::invalid_argument);
}

// The beam's mesh against one twice as fine, with the linear solves converged (a CG cap of 100;
// the scene's cap of 6 leaves the finer mesh creeping): the oracle Jacobian at rest changes by
// less than 5 % (measured 2.3 %) and the target's deformation by less than 10 % (8.9 %),
// docs/scenes.md "Mesh convergence".
/// An experiment's study at its scene's mesh and one twice as fine, the linear solves converged
/// (a CG cap of 100); printed.
MeshStudy studyAgainstTwiceAsFine(const std::string& file, const MeshStudyOptions& o) {
  ExperimentSpec e = loadExperiment(kConfigDir + "/" + file);
  e.scene.simulation.cg_max_iterations = 100;
  MeshStudy study = runMeshStudy(e, o);
  std::printf("%s", meshStudyMarkdown(study, 0.05).c_str());
  for (const MeshLevel& L : study.levels)
    EXPECT_LT(L.oracle_settle_ticks, o.oracle.max_settle_ticks) << "the oracle did not settle";
  return study;
}

TEST(MeshStudy, TheBeamsJacobianAtRestIsConvergedAtItsMesh) {
  MeshStudyOptions o;
  o.refinements = {1, 2};
  const MeshStudy study = studyAgainstTwiceAsFine("beam_curvature_angle.yaml", o);
  ASSERT_EQ(study.changes.size(), 1u);
  for (const MeshLevel& L : study.levels)
    EXPECT_LT(L.target_creep_mm, 0.01) << "the target did not settle";
  EXPECT_LT(study.changes[0].J_rest, 0.05);
  EXPECT_LT(study.changes[0].dy_target, 0.10);
  EXPECT_GT(study.changes[0].dy_target, 0.0);
}

// The foam sheet's mesh against one twice as fine (CG cap 100): its oracle Jacobian at rest
// changes by less than 5 % (measured 3.5 %). Its large deformations are not converged (the
// target's y* - y(0) changes by 49 %, docs/scenes.md), so only the rest state is held to it.
TEST(MeshStudy, TheFoamsJacobianAtRestIsConvergedAtItsMesh) {
  MeshStudyOptions o;
  o.refinements = {1, 2};
  const MeshStudy study = studyAgainstTwiceAsFine("foam_three_angles.yaml", o);
  ASSERT_EQ(study.changes.size(), 1u);
  EXPECT_LT(study.changes[0].J_rest, 0.05);
  EXPECT_GT(study.changes[0].J_rest, 0.0);
}

}  // namespace
}  // namespace deformservo::runner
