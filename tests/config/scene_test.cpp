// Scene files: the three paper scenes load, and each kind of invalid entry is reported with the
// file, the line and the key.

#include <algorithm>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include <deformservo/config/scene.hpp>

namespace deformservo::config {
namespace {

std::string scenePath(const std::string& name) {
  return std::string(DEFORMSERVO_SCENE_DIR) + "/" + name + ".yaml";
}

std::string readText(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// 1-based line of the first occurrence of needle in text.
int lineOf(const std::string& text, const std::string& needle) {
  const auto pos = text.find(needle);
  if (pos == std::string::npos) return -1;
  return 1 +
         static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(pos), '\n'));
}

// Writes beam.yaml with `from` replaced by `to` and returns the new file's path.
std::string writeVariant(const std::string& tag, const std::string& from, const std::string& to) {
  std::string text = readText(scenePath("beam"));
  const auto pos = text.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  if (pos != std::string::npos) text.replace(pos, from.size(), to);
  const std::string path = ::testing::TempDir() + "/beam_" + tag + ".yaml";
  std::ofstream(path) << text;
  return path;
}

ConfigError loadError(const std::string& path, const std::vector<std::string>& overrides = {}) {
  try {
    loadScene(path, overrides);
  } catch (const ConfigError& e) {
    return e;
  }
  ADD_FAILURE() << path << " loaded without error";
  return ConfigError("", 0, "", "");
}

TEST(Scene, PaperScenesLoad) {
  for (const char* name : {"beam", "foam", "point"}) {
    SCOPED_TRACE(name);
    const SceneSpec s = loadScene(scenePath(name));
    EXPECT_EQ(s.name, name);
    EXPECT_EQ(s.file, scenePath(name));
    EXPECT_GT(s.material.young_modulus, 0.0);
    EXPECT_FALSE(s.fixtures.empty());
    EXPECT_EQ(s.camera.width, 640);
    EXPECT_EQ(s.camera.height, 480);
    // Every marker and x0 are in front of the camera and inside the image.
    const PerspectiveCamera cam = s.camera.camera();
    for (const MarkerSpec& m : s.markers) {
      const Vec3 r = s.object.centre + m.position;
      EXPECT_GT(cam.depth(r), 0.3);
      const Vec2 p = cam.project(r);
      EXPECT_GT(p.x(), 0);
      EXPECT_LT(p.x(), 640);
      EXPECT_GT(p.y(), 0);
      EXPECT_LT(p.y(), 480);
    }
  }
  EXPECT_EQ(loadScene(scenePath("beam")).markerCount(), 3);
  EXPECT_EQ(loadScene(scenePath("foam")).markerCount(), 6);
  EXPECT_EQ(loadScene(scenePath("point")).markerCount(), 1);
  EXPECT_EQ(loadScene(scenePath("foam")).effector.type, EffectorType::kRod);
  EXPECT_EQ(loadScene(scenePath("beam")).effector.type, EffectorType::kGripper);
}

TEST(Scene, RigBuildsTheLookAtCamera) {
  const SceneSpec s = loadScene(scenePath("beam"));
  const PerspectiveCamera cam = s.camera.camera();
  // The target projects onto the principal point, at the eye-target distance.
  EXPECT_NEAR((cam.project(s.camera.target) - Vec2(s.camera.cx, s.camera.cy)).norm(), 0.0, 1e-9);
  EXPECT_NEAR(cam.depth(s.camera.target), (s.camera.target - s.camera.eye).norm(), 1e-9);
}

TEST(Scene, OverridesApplyBeforeValidation) {
  const SceneSpec s =
      loadScene(scenePath("beam"), {"material.young_modulus=2e5", "simulation.substeps=3",
                                    "markers.1.position=[0.02, 0.0, 0.0]"});
  EXPECT_DOUBLE_EQ(s.material.young_modulus, 2e5);
  EXPECT_EQ(s.simulation.substeps, 3);
  EXPECT_EQ(s.markers[1].position, Vec3(0.02, 0.0, 0.0));
  const ConfigError e = loadError(scenePath("beam"), {"material.poisson_ratio=0.7"});
  EXPECT_EQ(e.key(), "material.poisson_ratio");
  EXPECT_NE(std::string(e.what()).find("beam.yaml"), std::string::npos) << e.what();
  EXPECT_NE(std::string(e.what()).find("override"), std::string::npos) << e.what();
}

struct BadCase {
  const char* tag;
  const char* from;
  const char* to;
  const char* key;          // expected dotted key path
  const char* line_needle;  // text on the expected line (of the variant)
  const char* expected;     // part of the message
};

class InvalidScene : public ::testing::TestWithParam<BadCase> {};

TEST_P(InvalidScene, NamesFileLineAndKey) {
  const BadCase& c = GetParam();
  const std::string path = writeVariant(c.tag, c.from, c.to);
  const ConfigError e = loadError(path);
  EXPECT_EQ(e.file(), path);
  EXPECT_EQ(e.key(), c.key) << e.what();
  EXPECT_EQ(e.line(), lineOf(readText(path), c.line_needle)) << e.what();
  EXPECT_NE(std::string(e.what()).find(c.expected), std::string::npos) << e.what();
  EXPECT_NE(std::string(e.what()).find(path + ":"), std::string::npos) << e.what();
}

INSTANTIATE_TEST_SUITE_P(
    Kinds, InvalidScene,
    ::testing::Values(
        BadCase{"unknown", "  density: 200", "  density: 200\n  colour: red", "material.colour",
                "colour: red", "unknown key"},
        BadCase{"unknown_top", "name: beam", "name: beam\nspeed: 3", "speed", "speed: 3",
                "unknown key"},
        // A missing key is reported at its map's first line, before the misspelt one.
        BadCase{"missing", "  young_modulus: 1.0e5", "  young_modulus_typo: 1.0e5",
                "material.young_modulus", "model: neo_hookean", "missing required key"},
        BadCase{"missing_size", "  size: [0.04, 0.05, 0.40]", "", "object.size",
                "centre:", "missing required key"},
        BadCase{"type", "  nodes: [3, 3, 11]", "  nodes: [3, three, 11]", "object.nodes",
                "nodes: [3, three", "3 integers"},
        BadCase{"type_number", "  density: 200", "  density: heavy", "material.density",
                "density: heavy", "expected a number"},
        BadCase{"range", "  poisson_ratio: 0.3", "  poisson_ratio: 0.6", "material.poisson_ratio",
                "poisson_ratio: 0.6", "in [0, 0.49]"},
        BadCase{"range_tick", "  tick: 0.004", "  tick: -0.004", "simulation.tick", "tick: -0.004",
                "expected a number in (0, 1]"},
        BadCase{"choice", "  model: neo_hookean", "  model: rubber", "material.model",
                "model: rubber", "neo_hookean, linear_elastic"},
        BadCase{"surface", "    position: [0.02, 0, 0.06]", "    position: [0.0, 0, 0.06]",
                "markers[1].position", "position: [0.0, 0, 0.06]", "surface"},
        BadCase{"region", "    max: [0.02, 0.025, 0.20]", "    max: [0.02, 0.025, 0.10]",
                "fixtures[0].max", "max: [0.02, 0.025, 0.10]", "max >= min"},
        BadCase{"camera", "  fx: 600", "  fx: 0", "camera.fx", "fx: 0", "in [1, 100000]"},
        // Meshes and substeps this machine cannot run in useful time are refused up front.
        BadCase{"mesh_cost", "  nodes: [3, 3, 11]", "  nodes: [200, 200, 200]", "object.nodes",
                "nodes: [200, 200, 200]", "limit is 0.5 s"},
        BadCase{"substep_cost", "  substeps: 1", "  substeps: 1000", "object.nodes",
                "nodes: [3, 3, 11]", "1000 substep(s)"},
        BadCase{"distortion", "  noise: 0.0", "  noise: 0.0\n  distortion: [0.1, 0.2]",
                "camera.distortion", "distortion:", "5 coefficients"}),
    [](const ::testing::TestParamInfo<BadCase>& p) { return std::string(p.param.tag); });

}  // namespace
}  // namespace deformservo::config
