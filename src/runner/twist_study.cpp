#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <random>
#include <stdexcept>

#include <Eigen/SVD>

#include <deformservo/control/pseudo_inverse.hpp>
#include <deformservo/runner/builders.hpp>
#include <deformservo/runner/twist_study.hpp>

#include "world.hpp"

namespace deformservo::runner {

namespace {

/// sigma_min / sigma_max and sigma_min (the h-th singular value) of an h x 6 J, h <= 3 (the
/// law's singularReport is for h x 3).
std::pair<double, double> rankRatio(const MatX& J) {
  const Eigen::JacobiSVD<MatX> svd(J);
  const VecX& sv = svd.singularValues();
  const double smax = sv(0), smin = sv(sv.size() - 1);
  return {smax > 0 ? smin / smax : 0.0, smin};
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

std::string g4(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.3g", v);
  return b;
}

}  // namespace

int TwistStudy::singular3() const {
  return static_cast<int>(std::count_if(samples.begin(), samples.end(), [&](const TwistSample& s) {
    return s.ratio3 < options.threshold;
  }));
}

int TwistStudy::singular6() const {
  return static_cast<int>(std::count_if(samples.begin(), samples.end(), [&](const TwistSample& s) {
    return s.ratio6 < options.threshold;
  }));
}

void checkTwistStudy(const ExperimentSpec& spec, const TwistStudyOptions& o) {
  DS_REQUIRE(spec.plant == PlantKind::kBullet, spec.file,
             "a twist study needs plant: bullet (the analytic scenes model no rotation)");
  DS_REQUIRE(spec.featureStack().dimension() <= 3, spec.file + ": features",
             "a twist study compares rank up to 3 features");
  DS_REQUIRE(o.targets >= 1, "--targets", describe("expected >= 1, got ", o.targets));
  DS_REQUIRE(o.points >= 1, "--points", describe("expected >= 1, got ", o.points));
  DS_REQUIRE(o.min_norm > 0 && o.min_norm <= o.max_norm, "--norm",
             describe("expected 0 < min <= max, got ", o.min_norm, ", ", o.max_norm));
  DS_REQUIRE(o.lever > 0 && std::isfinite(o.lever), "--lever",
             describe("expected a positive length (m/rad), got ", o.lever));
  DS_REQUIRE(o.threshold > 0 && o.threshold < 1, "--threshold",
             describe("expected (0, 1), got ", o.threshold));
}

TwistStudy runTwistStudy(const ExperimentSpec& spec, const TwistStudyOptions& o) {
  checkTwistStudy(spec, o);
  TwistStudy study;
  study.experiment = spec.name;
  study.options = o;
  const FeatureStack f = spec.featureStack();
  const Rig rig = makeRig(spec);
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::uniform_real_distribution<double> norm(o.min_norm, o.max_norm);
  std::vector<Vec3> r;
  VecX s(2 * f.markerCount());
  for (int t = 0; t < o.targets; ++t) {
    Vec3 d(n01(rng), n01(rng), n01(rng));
    d *= norm(rng) / d.norm();  // uniform direction, norm uniform in [min, max]
    BulletWorld w(spec.scene, o.oracle);
    settleAtRest(w, spec);
    ExperimentSpec leg = spec;
    leg.target.displacement = d / o.points;
    for (int p = 1; p <= o.points; ++p) {
      moveToTarget(w, leg);
      DS_REQUIRE(w.healthy(), spec.scene.file,
                 describe("the plant became unstable on the path to target ", t));
      w.markers(r);
      projectMarkers(rig, r, s);
      DS_REQUIRE(s.allFinite(), spec.file,
                 describe("a marker left the image on the path to target ", t));
      const plant::PixelTwistJacobian Js = w.plant().oraclePixelTwistJacobian(o.oracle);
      const MatX dyds = f.dyds(s);
      MatX J6(f.dimension(), 6);
      J6.leftCols(3) = dyds * Js.leftCols(3);
      J6.rightCols(3) = dyds * Js.rightCols(3) / o.lever;
      TwistSample sample;
      sample.target = t;
      sample.fraction = static_cast<double>(p) / o.points;
      sample.displacement = d * sample.fraction;
      const PseudoInverseReport law = singularReport(J6.leftCols(3), o.threshold);
      sample.sigma_min3 = law.sigma_min;
      sample.ratio3 = law.sigma_max > 0 ? law.sigma_min / law.sigma_max : 0.0;
      std::tie(sample.ratio6, sample.sigma_min6) = rankRatio(J6);
      study.samples.push_back(sample);
    }
  }
  return study;
}

std::string twistStudyMarkdown(const TwistStudy& study) {
  const TwistStudyOptions& o = study.options;
  std::vector<double> r3, r6, r6_where_singular3;
  for (const TwistSample& s : study.samples) {
    r3.push_back(s.ratio3);
    r6.push_back(s.ratio6);
    if (s.ratio3 < o.threshold) r6_where_singular3.push_back(s.ratio6);
  }
  const int n = static_cast<int>(study.samples.size());
  std::string md = "twist study of " + study.experiment + ": " + std::to_string(o.targets) +
                   " targets, tool moved " + g4(100 * o.min_norm) + "-" + g4(100 * o.max_norm) +
                   " cm, " + std::to_string(o.points) + " points per path, lever " + g4(o.lever) +
                   " m/rad, rank threshold " + g4(o.threshold) + "\n\n";
  md += "| end-effector | samples | sigma_min / sigma_max below " + g4(o.threshold) +
        " | min | p10 | median |\n| --- | ---: | ---: | ---: | ---: | ---: |\n";
  md += "| translation (h x 3) | " + std::to_string(n) + " | " + std::to_string(study.singular3()) +
        " | " + g4(quantile(r3, 0)) + " | " + g4(quantile(r3, 0.1)) + " | " +
        g4(quantile(r3, 0.5)) + " |\n";
  md += "| translation and rotation (h x 6) | " + std::to_string(n) + " | " +
        std::to_string(study.singular6()) + " | " + g4(quantile(r6, 0)) + " | " +
        g4(quantile(r6, 0.1)) + " | " + g4(quantile(r6, 0.5)) + " |\n";
  if (!r6_where_singular3.empty()) {
    md += "\nWhere the translation alone is below the threshold (" +
          std::to_string(r6_where_singular3.size()) + " samples), the twist's ratio: min " +
          g4(quantile(r6_where_singular3, 0)) + ", median " +
          g4(quantile(r6_where_singular3, 0.5)) + ", max " + g4(quantile(r6_where_singular3, 1)) +
          "\n";
  }
  return md;
}

std::string twistStudyJson(const TwistStudy& study) {
  using nlohmann::ordered_json;
  const TwistStudyOptions& o = study.options;
  ordered_json j;
  j["experiment"] = study.experiment;
  j["options"] = {{"targets", o.targets},    {"min_norm", o.min_norm}, {"max_norm", o.max_norm},
                  {"points", o.points},      {"lever", o.lever},       {"seed", o.seed},
                  {"threshold", o.threshold}};
  j["samples"] = ordered_json::array();
  for (const TwistSample& s : study.samples) {
    j["samples"].push_back(
        {{"target", s.target},
         {"fraction", s.fraction},
         {"displacement", {s.displacement.x(), s.displacement.y(), s.displacement.z()}},
         {"ratio3", s.ratio3},
         {"sigma_min3", s.sigma_min3},
         {"ratio6", s.ratio6},
         {"sigma_min6", s.sigma_min6}});
  }
  j["singular3"] = study.singular3();
  j["singular6"] = study.singular6();
  return j.dump(2) + "\n";
}

}  // namespace deformservo::runner
