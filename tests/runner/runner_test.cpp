// The experiment runner's checks before a run against independent truth: targets read on the
// analytic plant, meaningless materials refused with their reason, output directories decided
// before anything is written.

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <deformservo/model/analytic_scenes.hpp>
#include <deformservo/runner/runner.hpp>

#include "support/test_dir.hpp"

namespace deformservo::runner {
namespace {

namespace fs = std::filesystem;

const std::string kConfigDir = DEFORMSERVO_CONFIG_DIR;

/// Output directory of the current test.
std::string outDir(const std::string& suffix = "") {
  return deformservo::testing::testOutDir("deformservo_runner_test", suffix);
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

TEST(ExperimentTarget, ADisplacementTargetIsTheAnalyticPlantsFeaturesThere) {
  // The analytic file gives scene_target; replace it through a file of the test's own.
  const std::string src = slurp(kConfigDir + "/foam_three_angles_analytic.yaml");
  std::string text = src;
  text.replace(text.find("scene_target: true"), 18, "displacement: [0.01, -0.02, 0.005]");
  text.replace(text.find("../scenes/"), 10, std::string(DEFORMSERVO_SCENE_DIR) + "/");
  const std::string path = outDir() + ".yaml";
  fs::create_directories(fs::path(path).parent_path());
  std::ofstream(path) << text;
  const ExperimentSpec e = loadExperiment(path);
  VecX px;
  const VecX y_star = computeTarget(e, &px);
  const AnalyticScene scene = makeAnalyticScene("foam");
  const VecX s = scene.plant.pixels(scene.x0 + Vec3(0.01, -0.02, 0.005));
  EXPECT_LT((px - s).norm(), 1e-9);
  EXPECT_LT((y_star - scene.features.value(s)).norm(), 1e-12);
}

// Outputs are decided before the run: a symlinked output is refused (its target untouched), as
// is an output name that is a directory or an output directory that is a file.
TEST(OutputDirectory, RefusesSymlinksAndNonFilesBeforeTheRun) {
  const ExperimentSpec e =
      loadExperiment(kConfigDir + "/point_laws_comparison.yaml", {"plant=analytic"});
  const std::string dir = outDir();
  checkOutputDirectory(dir, e, false);
  EXPECT_TRUE(fs::is_directory(dir));
  EXPECT_TRUE(fs::is_directory(dir + "/" + e.members[0].name)) << "members are checked too";
  EXPECT_FALSE(fs::exists(dir + "/.deformservo-write-test"));
  const std::string target = outDir("_target.txt");
  std::ofstream(target) << "keep";
  fs::create_symlink(target, dir + "/summary.json");
  try {
    checkOutputDirectory(dir, e, true);
    FAIL() << "a symlinked summary.json must be refused, even when replacing";
  } catch (const std::invalid_argument& err) {
    EXPECT_NE(std::string(err.what()).find("summary.json: is a symlink"), std::string::npos)
        << err.what();
  }
  std::ifstream in(target);
  std::string text;
  in >> text;
  EXPECT_EQ(text, "keep");
  fs::remove(dir + "/summary.json");
  fs::create_directories(dir + "/" + e.members[1].name + "/trace.csv");
  EXPECT_THROW(checkOutputDirectory(dir, e, true), std::invalid_argument)
      << "trace.csv is a directory";
  const std::string file = outDir("_file");
  std::ofstream(file) << "x";
  EXPECT_THROW(checkOutputDirectory(file, e, true), std::invalid_argument) << "--out is a file";
}

// An earlier run's outputs are refused unless replaced; replacing removes those (in the
// members' directories too) and nothing else, and only once every directory passed.
TEST(OutputDirectory, AnEarlierRunsOutputsAreRefusedOrReplacedNeverMixed) {
  const ExperimentSpec e =
      loadExperiment(kConfigDir + "/point_laws_comparison.yaml", {"plant=analytic"});
  const std::string dir = outDir();
  checkOutputDirectory(dir, e, false);
  const std::string member = dir + "/" + e.members[0].name;
  std::ofstream(dir + "/summary.md") << "old";
  std::ofstream(member + "/error.png") << "old";
  std::ofstream(dir + "/notes.txt") << "the user's";
  try {
    checkOutputDirectory(dir, e, false);
    FAIL() << "an earlier run's outputs must be refused";
  } catch (const std::invalid_argument& err) {
    const std::string what = err.what();
    EXPECT_NE(what.find("earlier run (summary.md " + e.members[0].name + "/error.png)"),
              std::string::npos)
        << what;
    EXPECT_NE(what.find("--force"), std::string::npos) << what;
  }
  EXPECT_TRUE(fs::exists(dir + "/summary.md")) << "refusing removes nothing";
  const std::vector<std::string> removed = checkOutputDirectory(dir, e, true);
  EXPECT_EQ(removed.size(), 2u);
  EXPECT_FALSE(fs::exists(dir + "/summary.md"));
  EXPECT_FALSE(fs::exists(member + "/error.png"));
  EXPECT_TRUE(fs::exists(dir + "/notes.txt")) << "only a run's own outputs are replaced";
}

// Physically meaningless scenes are refused with a reason that names the scene, not run:
// a sheet too stiff to deform gives a target the features cannot tell from the start, and one
// too soft to carry its weight collapses while held (not "marker 0 is not in the image").
TEST(ExperimentTarget, MeaninglessMaterialsAreRefusedWithTheirReason) {
  const std::string file = kConfigDir + "/foam_three_angles.yaml";
  const std::vector<std::string> quick = {"controller.exploration.period=0.2"};
  std::vector<std::string> stiff = quick;
  stiff.push_back("scene_set=[material.young_modulus=1e300]");
  try {
    computeTarget(loadExperiment(file, stiff));
    FAIL() << "a target that does not deform the sheet must be refused";
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(e.key(), "target.displacement") << e.what();
    EXPECT_NE(std::string(e.what()).find("did not deform"), std::string::npos) << e.what();
  }
  std::vector<std::string> soft = quick;
  soft.push_back("scene_set=[material.density=1e9]");
  try {
    computeTarget(loadExperiment(file, soft));
    FAIL() << "a sheet that collapses under its weight must be refused";
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(e.key(), "material") << e.what();
    EXPECT_NE(std::string(e.what()).find("collapses under its own weight"), std::string::npos)
        << e.what();
  }
  EXPECT_NO_THROW(computeTarget(loadExperiment(file, quick))) << "the shipped scene is fine";
}

}  // namespace
}  // namespace deformservo::runner
