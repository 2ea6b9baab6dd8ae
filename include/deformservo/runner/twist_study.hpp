#pragma once
// Whether end-effector rotations (the paper's future work) would remove the singular
// configurations of a Bullet experiment: at points along straight paths to random reachable
// targets, the plant's oracle deformation Jacobian with the translation alone (h x 3, the
// controllers' today) against the one with the tool's rotations too (h x 6), by the law's rank
// rule sigma_min / sigma_max.

#include <cstdint>
#include <string>
#include <vector>

#include <deformservo/core/types.hpp>
#include <deformservo/plant/soft_body_plant.hpp>
#include <deformservo/runner/experiment.hpp>

namespace deformservo::runner {

struct TwistStudyOptions {
  int targets = 20;        ///< random reachable targets
  double min_norm = 0.02;  ///< m, the tool displacement's norm is uniform in [min, max]
  double max_norm = 0.08;  ///< m
  int points = 4;          ///< samples per path, at 1/points, 2/points, ..., 1 of it
  double lever = 0.1;      ///< m/rad: a rotation of 1 rad weighs as `lever` m of motion
  std::uint64_t seed = 1;  ///< of the targets' directions and norms
  /// The rank rule's threshold (the law's controller.pinv.singular_threshold by default).
  double threshold = 0.02;
  plant::OracleConfig oracle = plant::OracleConfig{};
};

/// One configuration on a path: sigma_min / sigma_max (sigma_min the h-th singular value,
/// h <= 3) of the h x 3 translational and of the h x 6 twist deformation Jacobian, the
/// rotation columns divided by the lever.
struct TwistSample {
  int target = 0;
  double fraction = 0.0;             ///< of the path
  Vec3 displacement = Vec3::Zero();  ///< m, tool from rest
  double sigma_min3 = 0.0, ratio3 = 0.0;
  double sigma_min6 = 0.0, ratio6 = 0.0;
};

struct TwistStudy {
  std::string experiment;
  TwistStudyOptions options;
  std::vector<TwistSample> samples;
  int singular3() const;  ///< samples with ratio3 < threshold
  int singular6() const;  ///< samples with ratio6 < threshold
};

/// Throws std::invalid_argument, naming the file or option, for an analytic plant, h > 3 or
/// options out of range.
void checkTwistStudy(const ExperimentSpec& spec, const TwistStudyOptions& options);
/// Runs the study: per target, a fresh plant held still for the experiment's hold, then moved
/// along the path in `points` legs, each ramped and settled as computeTarget does, with the
/// oracle after each.
TwistStudy runTwistStudy(const ExperimentSpec& spec, const TwistStudyOptions& options);
/// The study as Markdown: the counts and quantiles, and where the translation is singular, how
/// the twist fares there.
std::string twistStudyMarkdown(const TwistStudy& study);
/// Every sample as JSON.
std::string twistStudyJson(const TwistStudy& study);

}  // namespace deformservo::runner
