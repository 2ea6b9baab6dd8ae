// The components built from an experiment file against the embedded runner (runSingle) on the
// same file: the runner's log is the independent record of the trajectory, tick for tick.

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <deformservo/system/experiment.hpp>

namespace deformservo {
namespace {

namespace fs = std::filesystem;

std::string configFile(const std::string& name) {
  return std::string(DEFORMSERVO_CONFIG_DIR) + "/" + name;
}

/// Outputs the comparison needs (trace and log), none of the slow ones.
std::vector<std::string> shortRun(const std::string& duration) {
  return {"duration=" + duration, "outputs.plots=false", "outputs.video=false",
          "outputs.oracle_period=0"};
}

std::string tempDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("deformservo_experiment_test_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d.string();
}

struct Recorded {
  std::vector<Vec3> x, v;
  std::vector<VecX> dy;
  RunChannels channels;  ///< every tick's messages, as the processes would log them
};

Recorded runComponents(const runner::ExperimentSpec& spec, EmbeddedResult* result) {
  Recorded rec;
  *result = runExperimentEmbedded(spec, [&](const EmbeddedTick& t) {
    rec.x.push_back(t.state.x);
    rec.v.push_back(t.command.v);
    rec.dy.push_back(t.deformation.dy);
    LoggedTick lt;
    lt.have_state = lt.have_points = lt.have_jacobian = lt.have_command = lt.have_deformation =
        true;
    lt.state = t.state;
    lt.points = t.points;
    lt.jacobian = t.jacobian;
    lt.command = t.command;
    lt.deformation = t.deformation;
    rec.channels.ticks.push_back(lt);
  });
  return rec;
}

// The same arithmetic in the same order gives the same bits; 1e-9 (m, m/s, feature units)
// leaves room for a compiler's reordering, far below any difference of convention (one tick
// of exploration moves x by 4e-5 m).
constexpr double kTolerance = 1e-9;

void expectSameAsRunSingle(const std::string& file, const std::vector<std::string>& overrides) {
  const runner::ExperimentSpec spec = runner::loadExperiment(configFile(file), overrides);
  runner::RunOptions o;
  o.out_dir = tempDir(spec.name + "_embedded");
  const runner::RunOutcome single = runner::runSingle(spec, o);
  const RunChannels logged = readRunChannels(o.out_dir + "/run.lcmlog");

  EmbeddedResult result;
  const Recorded rec = runComponents(spec, &result);
  // runSingle logs every commanded tick; the components also answer its final measurement.
  ASSERT_EQ(rec.x.size(), logged.ticks.size() + 1);
  ASSERT_EQ(single.summary.ticks + single.summary.init_ticks,
            static_cast<long>(logged.ticks.size()));
  double dx = 0, dv = 0, ddy = 0;
  for (std::size_t t = 0; t < logged.ticks.size(); ++t) {
    const LoggedTick& l = logged.ticks[t];
    ASSERT_TRUE(l.have_state && l.have_command && l.have_deformation) << "tick " << t;
    dx = std::max(dx, (l.state.x - rec.x[t]).cwiseAbs().maxCoeff());
    dv = std::max(dv, (l.command.v - rec.v[t]).cwiseAbs().maxCoeff());
    ddy = std::max(ddy, (l.deformation.dy - rec.dy[t]).cwiseAbs().maxCoeff());
  }
  std::printf(
      "[  STATS   ] %s: %zu ticks, max |dx| %.3g m, |dv| %.3g m/s, |ddy| %.3g; "
      "runSingle |dy| %.6g, components %.6g\n",
      file.c_str(), logged.ticks.size(), dx, dv, ddy, single.summary.final_error_norm,
      result.final_error_norm);
  EXPECT_LE(dx, kTolerance);
  EXPECT_LE(dv, kTolerance);
  EXPECT_LE(ddy, kTolerance);
  // Some servo motion was compared, not only the exploration.
  EXPECT_GT(single.summary.ticks, 10);

  // The components' messages turned into outputs give runSingle's summary.
  runner::RunOptions mo;
  mo.out_dir = tempDir(spec.name + "_components");
  const runner::RunOutcome multi = outputsFromChannels(spec, rec.channels, mo, 0.0);
  EXPECT_EQ(multi.summary.ticks, single.summary.ticks);
  EXPECT_EQ(multi.summary.init_ticks, single.summary.init_ticks);
  EXPECT_EQ(multi.summary.converged, single.summary.converged);
  EXPECT_NEAR(multi.summary.final_error_norm, single.summary.final_error_norm, kTolerance);
  EXPECT_NEAR(multi.summary.max_ee_speed, single.summary.max_ee_speed, kTolerance);
  EXPECT_EQ(multi.summary.rank_deficient_ticks, single.summary.rank_deficient_ticks);
  EXPECT_EQ(multi.summary.saturated_ticks, single.summary.saturated_ticks);
  EXPECT_TRUE(fs::exists(mo.out_dir + "/summary.json"));
  EXPECT_TRUE(fs::exists(mo.out_dir + "/trace.csv"));
}

TEST(ExperimentComponents, AnalyticFoamRunIsRunSingle) {
  expectSameAsRunSingle("foam_three_angles_analytic.yaml", shortRun("3"));
}

TEST(ExperimentComponents, BulletFoamRunIsRunSingle) {
  std::vector<std::string> o = shortRun("1");
  o.push_back("controller.exploration.period=0.5");
  expectSameAsRunSingle("foam_three_angles.yaml", o);
}

TEST(ExperimentComponents, AnalyticRunToConvergenceIsRunSingle) {
  expectSameAsRunSingle("beam_curvature_angle_analytic.yaml", shortRun("30"));
}

TEST(ExperimentComponents, AnalyticKltRunIsRunSingle) {
  std::vector<std::string> o = shortRun("1");
  o.push_back("tracker.type=klt");
  o.push_back("tracker.image_noise=2");
  expectSameAsRunSingle("foam_three_angles_analytic.yaml", o);
}

TEST(ExperimentComponents, AdaptiveLawIsRejectedByName) {
  const runner::ExperimentSpec spec = runner::loadExperiment(configFile("point_adaptive.yaml"));
  try {
    makeCommandLaw(spec);
    FAIL() << "an adaptive law built a command component";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("point_adaptive.yaml"), std::string::npos) << what;
    EXPECT_NE(what.find("controller.law"), std::string::npos) << what;
    EXPECT_NE(what.find("flow-based"), std::string::npos) << what;
  }
  EXPECT_THROW(makeSim(spec), std::invalid_argument);
  EXPECT_THROW(systemConfigFor(spec), std::invalid_argument);
}

TEST(ExperimentComponents, OutputsRefuseATruncatedLog) {
  const runner::ExperimentSpec spec =
      runner::loadExperiment(configFile("foam_three_angles_analytic.yaml"), shortRun("1"));
  EmbeddedResult result;
  Recorded rec = runComponents(spec, &result);
  rec.channels.ticks.resize(rec.channels.ticks.size() / 2);
  runner::RunOptions o;
  o.out_dir = tempDir("truncated");
  EXPECT_THROW(outputsFromChannels(spec, rec.channels, o, 0.0), std::runtime_error);
}

}  // namespace
}  // namespace deformservo
