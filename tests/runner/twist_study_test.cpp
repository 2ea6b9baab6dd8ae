// The twist study against independent truth: its samples lie on the paths it names, the
// translation's rank ratio is that of the oracle Jacobian of a plant moved there by hand, and
// rotations can only add rank (J6 J6^T = J3 J3^T + B B^T).

#include <cmath>
#include <cstdio>
#include <string>

#include <Eigen/SVD>
#include <gtest/gtest.h>

#include <deformservo/plant/soft_body_plant.hpp>
#include <deformservo/runner/builders.hpp>
#include <deformservo/runner/runner.hpp>
#include <deformservo/runner/twist_study.hpp>

namespace deformservo::runner {
namespace {

const std::string kConfigDir = DEFORMSERVO_CONFIG_DIR;

TEST(TwistStudy, SamplesAreTheOraclesAlongThePathAndRotationsOnlyAddRank) {
  const ExperimentSpec e = loadExperiment(kConfigDir + "/beam_curvature_angle.yaml");
  TwistStudyOptions o;
  o.targets = 2;
  o.points = 1;
  o.seed = 3;
  const TwistStudy study = runTwistStudy(e, o);
  std::printf("%s", twistStudyMarkdown(study).c_str());
  ASSERT_EQ(study.samples.size(), 2u);
  for (const TwistSample& s : study.samples) {
    EXPECT_EQ(s.fraction, 1.0);
    EXPECT_GE(s.displacement.norm(), o.min_norm - 1e-12);
    EXPECT_LE(s.displacement.norm(), o.max_norm + 1e-12);
    EXPECT_GT(s.ratio3, 0.0);
    EXPECT_LE(s.ratio3, 1.0);
    EXPECT_GE(s.sigma_min6, s.sigma_min3 * (1 - 1e-9)) << "columns can only add rank";
  }
  // The first target by hand: hold, ramp, settle (computeTarget's motion), then the oracle.
  const TwistSample& first = study.samples[0];
  plant::SoftBodyPlant p(e.scene);
  const Vec3 x0 = p.endEffector();
  for (long i = 0; i < std::lround(e.hold / e.period); ++i) p.step(x0);
  const long ramp = std::lround(e.target.ramp / e.period);
  for (long i = 1; i <= ramp; ++i) p.step(x0 + first.displacement * (double(i) / double(ramp)));
  for (long i = 0; i < std::lround(e.target.settle / e.period); ++i)
    p.step(x0 + first.displacement);
  const FeatureStack f = e.featureStack();
  const PerspectiveCamera cam = p.scene().camera.camera();
  VecX s(2 * p.markerCount());
  for (int i = 0; i < p.markerCount(); ++i) s.segment<2>(2 * i) = cam.project(p.marker(i));
  const MatX J = f.dyds(s) * p.oraclePixelJacobian(o.oracle);
  const Eigen::JacobiSVD<MatX> svd(J);
  const VecX sv = svd.singularValues();
  EXPECT_NEAR(first.ratio3, sv(sv.size() - 1) / sv(0), 1e-6 * first.ratio3);
  EXPECT_NEAR(first.sigma_min3, sv(sv.size() - 1), 1e-6 * first.sigma_min3);
}

TEST(TwistStudy, RefusesWhatItCannotStudy) {
  TwistStudyOptions o;
  EXPECT_THROW(runTwistStudy(loadExperiment(kConfigDir + "/beam_curvature_angle_analytic.yaml"), o),
               std::invalid_argument);
  const ExperimentSpec beam = loadExperiment(kConfigDir + "/beam_curvature_angle.yaml");
  o.min_norm = 0.1;
  o.max_norm = 0.05;
  EXPECT_THROW(checkTwistStudy(beam, o), std::invalid_argument);
  o = {};
  o.lever = 0.0;
  EXPECT_THROW(checkTwistStudy(beam, o), std::invalid_argument);
  o = {};
  o.points = 0;
  EXPECT_THROW(checkTwistStudy(beam, o), std::invalid_argument);
}

}  // namespace
}  // namespace deformservo::runner
