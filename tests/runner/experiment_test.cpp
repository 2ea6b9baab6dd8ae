// Experiment files: every file in config/ loads, and every kind of bad input is an error that
// names the file, the line and the key path.

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include <deformservo/runner/experiment.hpp>

namespace deformservo::runner {
namespace {

namespace fs = std::filesystem;
using config::ConfigError;

const std::string kConfigDir = DEFORMSERVO_CONFIG_DIR;
const std::string kSceneDir = DEFORMSERVO_SCENE_DIR;

/// A minimal valid experiment on the analytic point scene; `extra` is appended at top level.
std::string pointExperiment(const std::string& extra = "",
                            const std::string& controller = "  law: dynamic\n") {
  return "name: t\n"
         "scene: " +
         kSceneDir +
         "/point.yaml\n"
         "plant: analytic\n"
         "duration: 20\n"
         "small_val: 1.0\n"
         "features:\n"
         "  - {type: point, marker: 0}\n"
         "target:\n"
         "  scene_target: true\n"
         "estimator:\n"
         "  type: perspective\n"
         "controller:\n" +
         controller + extra;
}

/// Writes text to a file of the test's own and returns its path.
std::string writeFile(const std::string& text) {
  const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir = fs::temp_directory_path() / "deformservo_experiment_test";
  fs::create_directories(dir);
  const fs::path p = dir / (std::string(info->name()) + ".yaml");
  std::ofstream(p) << text;
  return p.string();
}

/// Loads and returns the error (fails the test when the load succeeds).
ConfigError loadError(const std::string& text, const std::vector<std::string>& overrides = {}) {
  const std::string path = writeFile(text);
  try {
    loadExperiment(path, overrides);
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file().rfind(path, 0), 0u) << e.what();
    return e;
  }
  ADD_FAILURE() << "loading was expected to fail:\n" << text;
  return ConfigError("", 0, "", "");
}

TEST(ExperimentFiles, EveryConfigFileLoads) {
  int n = 0;
  for (const auto& entry : fs::directory_iterator(kConfigDir)) {
    if (entry.path().extension() != ".yaml") continue;
    SCOPED_TRACE(entry.path().string());
    const ExperimentSpec e = loadExperiment(entry.path().string());
    EXPECT_EQ(e.name + ".yaml", entry.path().filename().string())
        << "the experiment is named after its file (results/<name>/)";
    for (const MemberSpec& m : e.members) {
      const ExperimentSpec member = loadMember(e, m);
      EXPECT_EQ(member.name, e.name + "/" + m.name);
      EXPECT_FALSE(member.isComparison());
    }
    ++n;
  }
  EXPECT_GE(n, 8) << "default + one file per experiment of section 6";
}

TEST(ExperimentFiles, ThePaperGainsAreInTheFiles) {
  const ExperimentSpec beam = loadExperiment(kConfigDir + "/beam_curvature_angle.yaml");
  EXPECT_EQ(beam.controller.law, LawKind::kDynamic);
  EXPECT_EQ(beam.controller.Ky, 3.0);
  EXPECT_EQ(beam.controller.D, 10.0);
  EXPECT_EQ(loadExperiment(writeFile(pointExperiment())).controller.D, std::nullopt)
      << "no D: the paper's for the task (5 for a point, section 6.5)";
  EXPECT_EQ(beam.featureDimension(), 2);
  EXPECT_EQ(beam.period, 0.004);
  const ExperimentSpec point = loadExperiment(kConfigDir + "/point_adaptive.yaml");
  EXPECT_EQ(point.controller.law, LawKind::kAdaptive);
  EXPECT_EQ(point.controller.samples.size(), 6u);
  EXPECT_EQ(point.controller.ks, 3e-5);
  EXPECT_EQ(point.controller.K2, 300.0);
  EXPECT_EQ(point.controller.Gamma2(0), 0.5);
  EXPECT_EQ(point.controller.Gamma2(10), 1e-4);
  const ExperimentSpec laws = loadExperiment(kConfigDir + "/point_laws_comparison.yaml");
  ASSERT_EQ(laws.members.size(), 3u);
  const ExperimentSpec stat = loadMember(laws, laws.members[2]);
  EXPECT_EQ(stat.controller.law, LawKind::kStatic);
  EXPECT_EQ(stat.controller.lambda, 0.4);
  EXPECT_EQ(stat.controller.D, 5.0);
  const ExperimentSpec adaptive = loadMember(laws, laws.members[0]);
  EXPECT_EQ(adaptive.controller.law, LawKind::kAdaptive);
  EXPECT_EQ(adaptive.estimator.type, "none");
}

TEST(ExperimentFiles, AValidFileLoadsWithItsDefaults) {
  const ExperimentSpec e = loadExperiment(writeFile(pointExperiment()));
  EXPECT_EQ(e.name, "t");
  EXPECT_EQ(e.plant, PlantKind::kAnalytic);
  EXPECT_EQ(e.tracker.type, TrackerKind::kIdeal);
  EXPECT_EQ(e.robot.arm, ArmKind::kIdeal);
  EXPECT_EQ(e.period, 0.004);
  EXPECT_EQ(e.scene.simulation.tick, e.period) << "the plant steps once per control tick";
  EXPECT_TRUE(e.target.scene_target);
  EXPECT_TRUE(e.outputs.video && e.outputs.plots && e.outputs.log && e.outputs.trace);
}

TEST(ExperimentFiles, UnknownKeysAreErrorsWithTheirLine) {
  const ConfigError top = loadError(pointExperiment("colour: red\n"));
  EXPECT_EQ(top.key(), "colour");
  EXPECT_EQ(top.line(), 14);
  EXPECT_NE(std::string(top.what()).find("unknown key"), std::string::npos) << top.what();
  const ConfigError nested = loadError(pointExperiment("", "  law: dynamic\n  Kyy: 3\n"));
  EXPECT_EQ(nested.key(), "controller.Kyy");
  EXPECT_EQ(nested.line(), 14);
  const ConfigError feature =
      loadError(pointExperiment("tracker:\n  type: ideal\n  noise: 0.1\n  jitter: 2\n"));
  EXPECT_EQ(feature.key(), "tracker.jitter");
  EXPECT_EQ(feature.line(), 17);
}

TEST(ExperimentFiles, MissingWrongAndOutOfRangeValuesAreErrors) {
  std::string no_duration = pointExperiment();
  no_duration.erase(no_duration.find("duration: 20\n"), 13);
  EXPECT_EQ(loadError(no_duration).key(), "duration");
  const ConfigError type = loadError(pointExperiment("period: fast\n"));
  EXPECT_EQ(type.key(), "period");
  EXPECT_EQ(type.line(), 14);
  const ConfigError range = loadError(pointExperiment("period: 0\n"));
  EXPECT_EQ(range.key(), "period");
  EXPECT_NE(std::string(range.what()).find("expected"), std::string::npos) << range.what();
  EXPECT_EQ(loadError(pointExperiment("", "  law: sideways\n")).key(), "controller.law");
  EXPECT_EQ(loadError(pointExperiment("", "  law: dynamic\n  D: -1\n")).key(), "controller.D");
  EXPECT_EQ(loadError(pointExperiment("robot:\n  velocity_limits: [0.05, 0, 0.05]\n")).key(),
            "robot.velocity_limits");
  // Re-excitation and occlusion keys: strict, each error names its key.
  const std::string point = pointExperiment();
  EXPECT_EQ(loadError(point, {"controller.reexcite.shape=sideways"}).key(),
            "controller.reexcite.shape");
  EXPECT_EQ(loadError(point, {"controller.reexcite.after=-1"}).key(), "controller.reexcite.after");
  EXPECT_EQ(loadError(point, {"controller.reexcite.speed=0"}).key(), "controller.reexcite.speed");
  EXPECT_EQ(loadError(point, {"controller.reexcite.bogus=1"}).key(), "controller.reexcite.bogus");
  EXPECT_EQ(loadError(point, {"controller.reexcite.trigger=often"}).key(),
            "controller.reexcite.trigger");
  EXPECT_EQ(loadError(point, {"controller.reexcite.window=0"}).key(), "controller.reexcite.window");
  EXPECT_EQ(loadError(point, {"controller.reexcite.min_excitation=1.5"}).key(),
            "controller.reexcite.min_excitation");
  const ConfigError hidden = loadError(
      point,
      {"tracker.occlusion.marker=1", "tracker.occlusion.start=1", "tracker.occlusion.duration=1"});
  EXPECT_EQ(hidden.key(), "tracker.occlusion.marker") << "the point scene has one marker";
  EXPECT_NE(std::string(hidden.what()).find("1 markers"), std::string::npos) << hidden.what();
  EXPECT_EQ(loadError(point, {"tracker.occlusion.marker=0", "tracker.occlusion.start=1"}).key(),
            "tracker.occlusion.duration");
  const ExperimentSpec ok = loadExperiment(
      writeFile(point), {"controller.reexcite.after=2", "tracker.occlusion.marker=0",
                         "tracker.occlusion.start=3", "tracker.occlusion.duration=1"});
  EXPECT_EQ(ok.controller.reexcite.after, 2.0);
  EXPECT_EQ(ok.controller.reexcite.shape, ReexcitationConfig::Shape::kExploration);
  EXPECT_EQ(ok.controller.reexcite.trigger, ReexcitationConfig::Trigger::kDamped);
  const ExperimentSpec monitored =
      loadExperiment(writeFile(point),
                     {"controller.reexcite.after=2", "controller.reexcite.trigger=excitation",
                      "controller.reexcite.window=3.5", "controller.reexcite.min_excitation=0.25"});
  EXPECT_EQ(monitored.controller.reexcite.trigger, ReexcitationConfig::Trigger::kExcitation);
  EXPECT_EQ(monitored.controller.reexcite.window, 3.5);
  EXPECT_EQ(monitored.controller.reexcite.min_excitation, 0.25);
  EXPECT_TRUE(ok.tracker.occlusion.covers(0, 3.5));
  EXPECT_FALSE(ok.tracker.occlusion.covers(0, 4.0));
  // The adaptive law's Gamma_2 and theta-hat(0).
  EXPECT_EQ(loadError(point, {"controller.Gamma2=diagonal"}).key(), "controller.Gamma2");
  const ConfigError scalar = loadError(point, {"controller.Gamma2=0.5"});
  EXPECT_EQ(scalar.key(), "controller.Gamma2");
  EXPECT_NE(std::string(scalar.what()).find("11 of eq 72"), std::string::npos) << scalar.what();
  EXPECT_EQ(loadError(point, {"controller.Gamma2=[0.5, 0]"}).key(), "controller.Gamma2");
  const ConfigError rate = loadError(point, {"controller.adaptation_rate=2"});
  EXPECT_EQ(rate.key(), "controller.adaptation_rate");
  EXPECT_NE(std::string(rate.what()).find("preconditioned"), std::string::npos) << rate.what();
  EXPECT_EQ(
      loadError(point, {"controller.Gamma2=preconditioned", "controller.adaptation_rate=0"}).key(),
      "controller.adaptation_rate");
  EXPECT_EQ(loadError(point, {"controller.theta0=ones"}).key(), "controller.theta0");
  const ExperimentSpec pre =
      loadExperiment(writeFile(point), {"controller.Gamma2=preconditioned",
                                        "controller.adaptation_rate=5", "controller.theta0=fit"});
  EXPECT_TRUE(pre.controller.Gamma2_preconditioned);
  EXPECT_EQ(pre.controller.adaptation_rate, 5.0);
  EXPECT_TRUE(pre.controller.theta0_fit);
  EXPECT_FALSE(ok.controller.Gamma2_preconditioned || ok.controller.theta0_fit);
}

TEST(ExperimentFiles, InconsistentChoicesAreErrors) {
  std::string bad_marker = pointExperiment();
  bad_marker.replace(bad_marker.find("marker: 0"), 9, "marker: 3");
  const ConfigError m = loadError(bad_marker);
  EXPECT_EQ(m.key(), "features[0].marker");
  EXPECT_NE(std::string(m.what()).find("1 markers"), std::string::npos) << m.what();
  // The adaptive law adapts its own model: no estimator, a point feature and P >= 6 samples.
  EXPECT_EQ(loadError(pointExperiment("", "  law: adaptive\n")).key(), "controller.samples");
  std::string adaptive =
      pointExperiment("",
                      "  law: adaptive\n  samples: [[0.01,0,0],[0,0.01,0],[0,0,0.01],[-0.01,0,0],"
                      "[0,-0.01,0],[0,0,-0.01]]\n");
  EXPECT_EQ(loadError(adaptive).key(), "estimator");
  // Two targets at once.
  std::string two = pointExperiment();
  two.replace(two.find("  scene_target: true\n"), 20,
              "  scene_target: true\n  displacement: [0, 0.01, 0]\n");
  EXPECT_EQ(loadError(two).key(), "target.y_star");
  // A y* of the wrong size.
  std::string ystar = pointExperiment();
  ystar.replace(ystar.find("  scene_target: true\n"), 20, "  y_star: [1, 2, 3]\n");
  EXPECT_EQ(loadError(ystar).key(), "target.y_star");
  // A missing scene file names the key and the resolved path.
  std::string scene = pointExperiment();
  scene.replace(scene.find(kSceneDir + "/point.yaml"), kSceneDir.size() + 11, "nowhere.yaml");
  const ConfigError s = loadError(scene);
  EXPECT_EQ(s.key(), "scene");
  EXPECT_NE(std::string(s.what()).find("nowhere.yaml"), std::string::npos);
}

TEST(ExperimentFiles, MalformedDocumentsAreConfigErrors) {
  EXPECT_EQ(loadError("? [a, b]\n: 1\n").key(), "");
  EXPECT_EQ(loadError(pointExperiment("controller2: {law: static}\n")).key(), "controller2");
  EXPECT_THROW(loadExperiment(kConfigDir), ConfigError) << "a directory is not a file";
  EXPECT_EQ(loadError(pointExperiment(), {"features.99999999999999999999.marker=0"}).key(),
            "features.99999999999999999999.marker");
  std::string planar =
      pointExperiment("",
                      "  law: adaptive\n  samples: [[0.01,0,0],[0,0.01,0],[-0.01,0,0],[0,-0.01,0],"
                      "[0.01,0.01,0],[-0.01,0.01,0]]\n");
  planar.replace(planar.find("type: perspective"), 17, "type: none");
  const ConfigError p = loadError(planar);
  EXPECT_EQ(p.key(), "controller.samples");
  EXPECT_NE(std::string(p.what()).find("plane"), std::string::npos) << p.what();
}

TEST(ExperimentFiles, OverridesAreValidatedLikeTheFile) {
  const std::string path = writeFile(pointExperiment());
  const ExperimentSpec e = loadExperiment(path, {"controller.Ky=5", "duration=7.5"});
  EXPECT_EQ(e.controller.Ky, 5.0);
  EXPECT_EQ(e.duration, 7.5);
  const ConfigError neg = loadError(pointExperiment(), {"controller.Ky=-5"});
  EXPECT_EQ(neg.key(), "controller.Ky");
  EXPECT_NE(std::string(neg.what()).find("override"), std::string::npos) << neg.what();
  EXPECT_EQ(loadError(pointExperiment(), {"controller.gain=1"}).key(), "controller.gain");
  const ConfigError nested = loadError(pointExperiment(), {"controller.foo.bar=1"});
  EXPECT_NE(std::string(nested.what()).find("override"), std::string::npos) << nested.what();
  EXPECT_THROW(loadExperiment(path, {"no equals sign"}), ConfigError);
}

// One camera reader: an experiment's camera keys are the scene file's with the same bounds, and
// the keys it does not give keep the scene's values.
TEST(ExperimentFiles, TheCameraOverrideIsReadByTheScenesReader) {
  std::string text = pointExperiment();
  text.replace(text.find("plant: analytic"), 15, "plant: bullet");
  text.replace(text.find("scene_target: true"), 18, "displacement: [0, 0, 0.01]");
  const std::string path = writeFile(text);
  const ExperimentSpec base = loadExperiment(path);
  const ExperimentSpec e = loadExperiment(path, {"camera.fx=700", "camera.frame_rate=30"});
  EXPECT_EQ(e.scene.camera.fx, 700.0);
  EXPECT_EQ(e.scene.camera.frame_rate, 30.0);
  EXPECT_EQ(e.scene.camera.fy, base.scene.camera.fy);
  EXPECT_EQ(e.scene.camera.eye, base.scene.camera.eye);
  EXPECT_EQ(e.scene.camera.width, base.scene.camera.width);
  // Values that used to pass the check and fail in the run.
  for (const char* bad : {"camera.fx=1e20", "camera.fx=1e-300", "camera.width=100000"}) {
    const ConfigError err = loadError(text, {bad});
    const std::string key = std::string(bad).substr(0, std::string(bad).find('='));
    EXPECT_EQ(err.key(), key) << err.what();
  }
  EXPECT_EQ(loadError(text, {"camera.distortion=[0.1, 0.2]"}).key(), "camera.distortion");
  EXPECT_EQ(loadError(text, {"camera.target=[0, 0, 0]", "camera.eye=[0, 0, 0]"}).key(),
            "camera.target");
}

// scene_set changes the scene's keys as the scene file would, validated by the scene's rules.
TEST(ExperimentFiles, SceneSetOverridesTheSceneFile) {
  const std::string path = writeFile(pointExperiment());
  const ExperimentSpec plain = loadExperiment(path);
  const ExperimentSpec stiff =
      loadExperiment(path, {"scene_set=[material.young_modulus=3.5e5, material.density=40]"});
  EXPECT_NE(plain.scene.material.young_modulus, 3.5e5);
  EXPECT_EQ(stiff.scene.material.young_modulus, 3.5e5);
  EXPECT_EQ(stiff.scene.material.density, 40.0);
  EXPECT_EQ(stiff.scene.object.nodes, plain.scene.object.nodes);
  const ConfigError bad = loadError(pointExperiment(), {"scene_set=[material.density=-1]"});
  EXPECT_EQ(bad.key(), "scene_set.material.density");
  EXPECT_NE(std::string(bad.what()).find("override"), std::string::npos) << bad.what();
  EXPECT_EQ(loadError(pointExperiment(), {"scene_set=[material.colour=red]"}).key(),
            "scene_set.material.colour");
  EXPECT_EQ(loadError(pointExperiment(), {"scene_set=3"}).key(), "scene_set");
}

// The written experiment file runs exactly the experiment of the file and its overrides.
TEST(ExperimentFiles, WrittenExperimentFileLoadsAsTheFileWithItsOverrides) {
  const std::string path = writeFile(pointExperiment());
  const std::vector<std::string> o = {"controller.Ky=5", "scene_set=[material.density=40]"};
  const ExperimentSpec a = loadExperiment(path, o);
  const std::string out = (fs::temp_directory_path() / "deformservo_written.yaml").string();
  writeExperimentFile(path, o, "written", out);
  const ExperimentSpec b = loadExperiment(out);
  EXPECT_EQ(b.name, "written");
  EXPECT_EQ(b.controller.Ky, 5.0);
  EXPECT_EQ(b.scene.material.density, 40.0);
  EXPECT_EQ(fs::path(b.scene_file), fs::absolute(a.scene_file).lexically_normal());
  EXPECT_EQ(b.duration, a.duration);
}

TEST(ExperimentFiles, ComparisonMembersAreCheckedBeforeAnythingRuns) {
  const std::string base = pointExperiment(
      "compare:\n  by: controller\n  members:\n"
      "    - {name: a, set: [controller.law=static]}\n"
      "    - {name: b, set: [controller.lambda=-1]}\n");
  const ConfigError e = loadError(base);
  EXPECT_EQ(e.key(), "controller.lambda");
  EXPECT_NE(std::string(e.what()).find("compare member 'b'"), std::string::npos) << e.what();
  const ConfigError by = loadError(pointExperiment(
      "compare:\n  by: controller\n  members:\n    - {name: a, set: [compare.by=estimator]}\n"
      "    - {name: b}\n"));
  EXPECT_EQ(by.key(), "compare.by");
  const ConfigError dup = loadError(pointExperiment(
      "compare:\n  by: controller\n  members:\n    - {name: a}\n    - {name: a}\n"));
  EXPECT_EQ(dup.key(), "compare.members[1].name");
}

}  // namespace
}  // namespace deformservo::runner
