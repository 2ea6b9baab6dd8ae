// `deformservo run` embedded (runExperiment) against independent truth: the paper's initial
// errors and convergence, eq 2, bit-identical reruns of a Bullet experiment, rank loss against
// the oracle, lost markers, the video's overlays, comparisons, and a failed run reported as such.

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/videoio.hpp>

#include <deformservo/model/analytic_scenes.hpp>
#include <deformservo/runner/runner.hpp>
#include <deformservo/system/run.hpp>

#include "support/alloc_counter.hpp"
#include "support/test_dir.hpp"

namespace deformservo::runner {
namespace {

namespace fs = std::filesystem;

const std::string kConfigDir = DEFORMSERVO_CONFIG_DIR;

/// Output directory of the current test.
std::string outDir(const std::string& suffix = "") {
  return deformservo::testing::testOutDir("deformservo_run_test", suffix);
}

RunOptions options(const std::string& dir) {
  RunOptions o;
  o.out_dir = dir;
  return o;  // no python: plots are the CLI tests' business
}

std::vector<std::string> quiet() { return {"outputs.video=false", "outputs.plots=false"}; }

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

struct PaperCase {
  const char* file;
  Vec3 dy0;  ///< |Delta y(0)| per row (zero-padded), as Fig 8 gives it
};

class PaperInitialErrors : public ::testing::TestWithParam<PaperCase> {};

// Figs 8a, 8b: the analytic stand-ins start from the paper's initial errors and converge.
TEST_P(PaperInitialErrors, ConvergeFromThePapersInitialError) {
  const PaperCase& c = GetParam();
  const ExperimentSpec e = loadExperiment(kConfigDir + "/" + c.file, quiet());
  const RunOutcome out = runExperiment(e, options(outDir()));
  const RunSummary& s = out.summary;
  ASSERT_TRUE(out.ok) << "|dy| = " << s.final_error_norm;
  EXPECT_TRUE(s.converged);
  for (Eigen::Index i = 0; i < s.initial_error.size(); ++i) {
    EXPECT_NEAR(std::abs(s.initial_error(i)), c.dy0(i), 0.1) << "row " << i;
  }
  EXPECT_LT(s.final_error_norm, e.small_val);
  ASSERT_TRUE(s.settle_time_s.has_value());
  std::printf("[ PAPER    ] %s: |dy(0)| %.3f, settles in %.1f s\n", c.file, s.initial_error_norm,
              *s.settle_time_s);
  ASSERT_TRUE(s.jacobian_rel_error.has_value()) << "the analytic oracle is exact and cheap";
}

std::vector<Vec3> traceVelocities(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  std::vector<Vec3> out;
  while (std::getline(in, line)) {
    std::vector<std::string> cols;
    std::size_t p = 0;
    for (int i = 0; i < 8; ++i) {
      const std::size_t q = line.find(',', p);
      cols.push_back(line.substr(p, q - p));
      p = q + 1;
    }
    out.emplace_back(std::stod(cols[5]), std::stod(cols[6]), std::stod(cols[7]));
  }
  return out;
}

// Eq 2 on a run where it binds: the Bullet beam saturates for a while, and no axis of any
// command (exploration included) exceeds its limit c_i.
TEST(ExperimentRun, VelocityLimitsHoldOnEveryAxisWhereTheyBind) {
  const ExperimentSpec e = loadExperiment(kConfigDir + "/beam_curvature_angle.yaml", quiet());
  const RunOutcome out = runExperiment(e, options(outDir()));
  EXPECT_TRUE(out.ok) << out.summary.final_error_norm;
  EXPECT_GT(out.summary.saturated_ticks, 10) << "the limit must bind for the test to mean much";
  const std::vector<Vec3> v = traceVelocities(out.dir + "/trace.csv");
  ASSERT_GT(v.size(), 1000u);
  double worst = 0;
  for (const Vec3& vi : v) {
    worst = std::max(worst, (vi.cwiseAbs().array() / e.robot.velocity_limits.array()).maxCoeff());
  }
  EXPECT_LE(worst, 1.0 + 1e-12);
  EXPECT_GT(worst, 0.999) << "saturated commands sit at the limit";
}

INSTANTIATE_TEST_SUITE_P(
    Fig8, PaperInitialErrors,
    ::testing::Values(PaperCase{"beam_curvature_angle_analytic.yaml", Vec3(0.7, 0.4, 0)},
                      PaperCase{"foam_three_angles_analytic.yaml", Vec3(1.0, 0.8, 0.5)}),
    [](const auto& param) { return param.index == 0 ? std::string("beam") : std::string("foam"); });

/// Allocations of the runner's servo ticks, counted between consecutive progress reports (one
/// every 0.25 s of simulated time); returns the number of windows counted.
long servoWindowAllocations(const ExperimentSpec& e, const std::string& dir, long* allocations) {
  std::optional<deformservo::testing::AllocationCounter> counter;
  bool servo_window = false;
  long windows = 0, total = 0, reports = 0;
  RunOptions o = options(dir);
  o.progress = [&](const Progress& p) {
    const bool servo = std::string_view(p.phase) == "servo";
    // The first two servo windows warm up (first use of the law and the outputs' buffers).
    if (counter && servo_window && servo && reports > 2) {
      total += counter->count();
      ++windows;
    }
    counter.reset();
    reports += servo ? 1 : 0;
    servo_window = servo;
    if (servo) counter.emplace();
  };
  runExperiment(e, o);
  *allocations = total;
  return windows;
}

// The runner's whole tick once warm: plant, estimator, law, eq 2, the summary, trace.csv and
// the LCM log write nothing to the heap. The default experiment is the main job's path (Bullet,
// TX-60) with the ideal tracker: the KLT's OpenCV pyramids and the video encoder allocate per
// frame, outside the control tick (ExperimentComponents.DefaultPipelineTickAllocatesNothing
// counts the rendered frames).
TEST(ExperimentRun, ServoTicksAllocateNothingWithTraceAndLog) {
  if (!deformservo::testing::allocationCountingAvailable()) GTEST_SKIP() << "not countable here";
  const std::vector<std::pair<std::string, std::vector<std::string>>> cases = {
      {"foam_three_angles_analytic.yaml", {}},
      {"point_adaptive.yaml", {"plant=analytic"}},
      {"default.yaml", {"controller.exploration.period=0.5", "tracker.type=ideal"}}};
  for (const auto& [file, extra] : cases) {
    std::vector<std::string> o = quiet();
    o.insert(o.end(), {"duration=4", "outputs.oracle_period=0"});
    o.insert(o.end(), extra.begin(), extra.end());
    const ExperimentSpec e = loadExperiment(kConfigDir + "/" + file, o);
    long allocations = -1;
    const long windows = servoWindowAllocations(e, outDir("_" + file), &allocations);
    EXPECT_GE(windows, 5) << file;
    EXPECT_EQ(allocations, 0) << file << ": over " << windows << " windows of 0.25 s";
  }
}

TEST(ExperimentRun, TheTx60ArmServoesAsTheIdealArm) {
  std::vector<std::string> o = quiet();
  o.push_back("robot.arm=tx60");
  const ExperimentSpec e = loadExperiment(kConfigDir + "/beam_curvature_angle_analytic.yaml", o);
  const RunOutcome tx = runExperiment(e, options(outDir("_tx60")));
  const RunOutcome ideal =
      runExperiment(loadExperiment(kConfigDir + "/beam_curvature_angle_analytic.yaml", quiet()),
                    options(outDir("_ideal")));
  ASSERT_TRUE(tx.ok) << tx.summary.final_error_norm;
  // The resolver follows v closely away from singularities: the settle times agree.
  EXPECT_NEAR(*tx.summary.settle_time_s, *ideal.summary.settle_time_s, 0.5);
}

TEST(ExperimentRun, ABulletRunIsBitIdenticalWhenRepeated) {
  std::vector<std::string> o = quiet();
  o.insert(o.end(), {"duration=1.5", "controller.exploration.period=0.2", "tracker.noise=0.2"});
  const ExperimentSpec e = loadExperiment(kConfigDir + "/foam_three_angles.yaml", o);
  const std::string a = outDir("_a"), b = outDir("_b");
  const RunOutcome ra = runExperiment(e, options(a));
  const RunOutcome rb = runExperiment(e, options(b));
  EXPECT_EQ(ra.summary.ticks, rb.summary.ticks);
  const std::string ta = slurp(a + "/trace.csv");
  EXPECT_GT(ta.size(), 1000u);
  EXPECT_EQ(ta, slurp(b + "/trace.csv"));
  const std::string la = slurp(a + "/run.lcmlog");
  EXPECT_GT(la.size(), 1000u);
  EXPECT_EQ(la, slurp(b + "/run.lcmlog")) << "the log is stamped with simulated time";
  EXPECT_FALSE(ra.ok) << "1.5 s is too short to converge: a failed run";
  EXPECT_FALSE(ra.summary.converged);
}

// A beam target of the beam_targets sweep (sample 0) where the paper's Algorithm 1 stalls: the
// oracle's singular values say the plant is well conditioned all along while J-hat is rank
// deficient at every oracle sample (the estimate drifted, it is not the plant); re-excitation
// (controller.reexcite) gives the estimator the motion it lacks, and the run converges.
TEST(ExperimentRun, ReexcitationCuresADriftedJacobianThatTheOracleShowsIsNotThePlant) {
  std::vector<std::string> o = quiet();
  o.insert(o.end(), {"target.displacement=[-0.011971061057012546, -0.004870098942885074, "
                     "0.025398053826416214]",
                     "outputs.oracle_period=2.0", "outputs.log=false", "outputs.trace=false"});
  const ExperimentSpec paper = loadExperiment(kConfigDir + "/beam_curvature_angle.yaml", o);
  ASSERT_FALSE(paper.controller.reexcite.enabled()) << "the shipped file runs Algorithm 1";
  const RunOutcome off = runExperiment(paper, options(outDir("_off")));
  EXPECT_FALSE(off.summary.converged) << off.summary.final_error_norm;
  ASSERT_GE(off.summary.oracle_samples, 15);
  EXPECT_GE(off.summary.rank_loss_samples, off.summary.oracle_samples - 1) << "J-hat deficient";
  EXPECT_EQ(off.summary.rank_loss_plant_singular, 0) << "the plant is not";
  ASSERT_TRUE(off.summary.oracle_condition_min.has_value());
  EXPECT_GT(*off.summary.oracle_condition_min, paper.controller.pinv.singular_threshold);

  o.push_back("controller.reexcite.after=1.0");
  const RunOutcome on = runExperiment(loadExperiment(kConfigDir + "/beam_curvature_angle.yaml", o),
                                      options(outDir("_on")));
  EXPECT_TRUE(on.summary.converged) << on.summary.final_error_norm;
  EXPECT_LT(on.summary.rank_loss_samples, off.summary.rank_loss_samples / 2);
}

// The paper's perspective estimator identifies J only along the motion it sees, and its model
// (9 parameters per marker for 6 entries of J) learns slowly: on the analytic foam, whose model
// is exactly the estimator's and whose oracle is exact, its J-hat is 0.75 off (mean over the
// servo) after step 1's 6 s. The persistent-excitation monitor (reexcite.trigger: excitation)
// re-excites the directions the servo leaves out and brings it within 0.3; the task still
// converges.
TEST(ExperimentRun, TheExcitationMonitorBringsThePerspectiveEstimateToThePlant) {
  std::vector<std::string> o = quiet();
  o.insert(o.end(), {"outputs.oracle_period=0.5", "outputs.log=false", "outputs.trace=false"});
  const std::string file = kConfigDir + "/foam_three_angles_analytic.yaml";
  const RunOutcome paper = runExperiment(loadExperiment(file, o), options(outDir("_paper")));
  // The damped trigger with the same bursts: nothing is damped here, so it never fires.
  o.push_back("controller.reexcite.after=1");
  const RunOutcome damped = runExperiment(loadExperiment(file, o), options(outDir("_damped")));
  o.push_back("controller.reexcite.trigger=excitation");
  const RunOutcome monitored = runExperiment(loadExperiment(file, o), options(outDir("_pe")));
  ASSERT_TRUE(paper.summary.converged && monitored.summary.converged);
  ASSERT_TRUE(paper.summary.jacobian_rel_error && monitored.summary.jacobian_rel_error &&
              damped.summary.jacobian_rel_error);
  std::printf(
      "[  STATS   ] J-hat error: paper %.3f, damped trigger %.3f, excitation monitor %.3f\n",
      *paper.summary.jacobian_rel_error, *damped.summary.jacobian_rel_error,
      *monitored.summary.jacobian_rel_error);
  EXPECT_EQ(paper.summary.rank_deficient_ticks, 0);
  EXPECT_EQ(*damped.summary.jacobian_rel_error, *paper.summary.jacobian_rel_error);
  EXPECT_GT(*paper.summary.jacobian_rel_error, 0.6);
  EXPECT_LT(*monitored.summary.jacobian_rel_error, 0.4);
}

// Algorithm 2's model J (T-hat / z-hat) against the analytic plant's oracle (exact): from
// section 5.4's small theta-hat(0) with the paper's Gamma_2 the point converges on a model
// whose J is far off; started from the samples' fit (Remark 8) the model is the plant's.
TEST(ExperimentRun, TheAdaptiveModelsJacobianIsJudgedByTheOracle) {
  std::vector<std::string> o = quiet();
  o.insert(o.end(), {"plant=analytic", "outputs.oracle_period=0.1", "outputs.log=false"});
  const RunOutcome paper =
      runExperiment(loadExperiment(kConfigDir + "/point_adaptive.yaml", o), options(outDir("_p")));
  ASSERT_TRUE(paper.summary.converged);
  ASSERT_GE(paper.summary.oracle_samples, 10);
  ASSERT_TRUE(paper.summary.jacobian_rel_error.has_value());
  EXPECT_GT(*paper.summary.jacobian_rel_error, 0.5);
  o.push_back("controller.theta0=fit");
  const RunOutcome fit =
      runExperiment(loadExperiment(kConfigDir + "/point_adaptive.yaml", o), options(outDir("_f")));
  ASSERT_TRUE(fit.summary.converged);
  ASSERT_TRUE(fit.summary.jacobian_rel_error.has_value());
  EXPECT_LT(*fit.summary.jacobian_rel_error, 0.02);
  ASSERT_TRUE(fit.summary.settle_time_s && paper.summary.settle_time_s);
  EXPECT_LT(*fit.summary.settle_time_s, *paper.summary.settle_time_s);
}

// Lost markers on the analytic foam task (its oracle is exact): with 30 % of the markers
// dropped per frame, or one marker hidden for 1 s, no NaN reaches the trace (pixels, y, y-dot,
// m, v) and the run ends with a verdict. The Kalman observer, which predicts a lost marker instead
// of differencing its held pixel, converges through 30 % dropout; a 1 s occlusion holds the
// hidden marker's pixel and the run converges.
TEST(ExperimentRun, LostMarkersNeverPutNaNInTheRunAndTheObserverConvergesThroughThem) {
  const std::string file = kConfigDir + "/foam_three_angles_analytic.yaml";
  std::string dir;  // the last run's
  auto runWith = [&](const std::vector<std::string>& extra, const std::string& tag) {
    std::vector<std::string> o = quiet();
    o.push_back("outputs.log=false");
    o.insert(o.end(), extra.begin(), extra.end());
    dir = outDir(tag);
    const RunOutcome out = runExperiment(loadExperiment(file, o), options(dir));
    const std::string trace = slurp(dir + "/trace.csv");
    EXPECT_GT(trace.size(), 1000u) << tag;
    EXPECT_EQ(trace.find("nan"), std::string::npos) << tag << ": a NaN in trace.csv";
    EXPECT_TRUE(out.summary.flow_rms.has_value()) << tag;
    EXPECT_TRUE(std::isfinite(out.summary.final_error_norm)) << tag;
    return out;
  };
  const RunOutcome kalman =
      runWith({"tracker.dropout=0.3", "controller.sdot_observer.type=kalman"}, "_kalman");
  EXPECT_TRUE(kalman.summary.converged) << kalman.summary.final_error_norm;
  EXPECT_LT(*kalman.summary.jacobian_rel_error, 0.6);
  const RunOutcome diff = runWith({"tracker.dropout=0.3"}, "_difference");
  EXPECT_LT(diff.summary.final_error_norm, 0.1 * diff.summary.initial_error_norm)
      << "the filtered difference is slower through dropout, but it makes progress";
  const RunOutcome hidden = runWith(
      {"tracker.occlusion.marker=0", "tracker.occlusion.start=7", "tracker.occlusion.duration=1"},
      "_occluded");
  EXPECT_TRUE(hidden.summary.converged) << hidden.summary.final_error_norm;
  // The hidden marker holds its pixel over [7, 8) s of run time (one trace row per 4 ms tick
  // from t = 0), and moves before and after.
  std::istringstream rows(slurp(dir + "/trace.csv"));
  std::string line;
  std::getline(rows, line);
  std::vector<std::string> header;
  for (std::istringstream h(line); std::getline(h, line, ',');) header.push_back(line);
  const auto col = std::find(header.begin(), header.end(), "s_0") - header.begin();
  ASSERT_LT(col, static_cast<long>(header.size()));
  std::vector<double> s0;
  while (std::getline(rows, line)) {
    std::istringstream cells(line);
    std::string cell;
    for (long c = 0; c <= col; ++c) std::getline(cells, cell, ',');
    s0.push_back(std::stod(cell));
  }
  auto distinct = [&](double from, double to) {
    std::vector<double> v(s0.begin() + std::lround(from / 0.004),
                          s0.begin() + std::lround(to / 0.004));
    std::sort(v.begin(), v.end());
    return std::unique(v.begin(), v.end()) - v.begin();
  };
  ASSERT_GT(s0.size(), 2500u);
  EXPECT_EQ(distinct(7.05, 7.95), 1) << "held while hidden";
  EXPECT_GT(distinct(6.1, 6.95), 5) << "moving before";
  EXPECT_GT(distinct(8.1, 8.95), 5) << "moving after";
}

TEST(ExperimentRun, TheVideoShowsFeaturesInRedAndTargetsInGreen) {
  std::vector<std::string> o = {"outputs.plots=false", "tracker.type=klt", "tracker.image_noise=2",
                                "duration=2"};
  const ExperimentSpec e = loadExperiment(kConfigDir + "/foam_three_angles.yaml", o);
  const std::string dir = outDir();
  const RunOutcome out = runExperiment(e, options(dir));
  cv::VideoCapture cap(dir + "/video.avi");
  ASSERT_TRUE(cap.isOpened());
  const double frames = cap.get(cv::CAP_PROP_FRAME_COUNT);
  const double sim = out.summary.sim_time_s;
  EXPECT_NEAR(frames, sim * e.outputs.video_fps, 2.0) << "sim " << sim << " s";
  cv::Mat frame;
  ASSERT_TRUE(cap.read(frame));
  int red = 0, green = 0;
  for (int r = 0; r < frame.rows; ++r) {
    for (int c = 0; c < frame.cols; ++c) {
      const cv::Vec3b p = frame.at<cv::Vec3b>(r, c);
      if (p[2] > 180 && p[1] < 90 && p[0] < 90) ++red;
      if (p[1] > 180 && p[2] < 90 && p[0] < 90) ++green;
    }
  }
  EXPECT_GT(red, 50) << "tracked markers and lines";
  EXPECT_GT(green, 50) << "targets of the displacement";
}

TEST(ExperimentRun, AComparisonWritesOneSummaryPerMemberAndATable) {
  std::vector<std::string> o = quiet();
  o.push_back("duration=3");
  o.push_back("plant=analytic");
  o.push_back("target.displacement=[0, 0.03, 0.02]");
  const ExperimentSpec e = loadExperiment(kConfigDir + "/point_laws_comparison.yaml", o);
  const std::string dir = outDir();
  std::vector<std::string> files;
  const std::vector<RunOutcome> outs = runComparison(e, options(dir), &files, runExperiment);
  ASSERT_EQ(outs.size(), 3u);
  for (const RunOutcome& r : outs) {
    EXPECT_TRUE(fs::exists(r.dir + "/summary.json")) << r.dir;
    EXPECT_TRUE(fs::exists(r.dir + "/trace.csv")) << r.dir;
  }
  EXPECT_EQ(outs[0].summary.controller, "adaptive");
  EXPECT_EQ(outs[0].summary.estimator, "none");
  EXPECT_EQ(outs[2].summary.controller, "static");
  const std::string md = slurp(dir + "/summary.md");
  for (const char* name : {"point_laws_comparison/adaptive", "point_laws_comparison/dynamic",
                           "point_laws_comparison/static"}) {
    EXPECT_NE(md.find(name), std::string::npos) << md;
  }
  EXPECT_TRUE(fs::exists(dir + "/summary.csv"));
}

// Figs 22-24: the dynamic law starts from zero velocity, the static law from its largest.
TEST(ExperimentRun, TheDynamicLawStartsFromRestAndTheStaticFromItsLargest) {
  std::vector<std::string> o = quiet();
  o.insert(o.end(), {"plant=analytic", "target.displacement=[0, 0.03, 0.02]"});
  const ExperimentSpec base = loadExperiment(kConfigDir + "/point_laws_comparison.yaml", o);
  auto speeds = [&](const MemberSpec& m) {
    const RunOutcome r = runExperiment(loadMember(base, m), options(outDir("_" + m.name)));
    EXPECT_TRUE(r.ok) << m.name;
    std::ifstream in(r.dir + "/trace.csv");
    std::string line;
    std::getline(in, line);
    std::vector<double> v;
    while (std::getline(in, line)) {
      if (line.find(",servo,") == std::string::npos) continue;
      std::vector<double> cols;
      std::size_t p = 0;
      for (int i = 0; i < 8; ++i) {
        const std::size_t q = line.find(',', p);
        cols.push_back(i == 1 ? 0.0 : std::stod(line.substr(p, q - p)));
        p = q + 1;
      }
      v.push_back(std::sqrt(cols[5] * cols[5] + cols[6] * cols[6] + cols[7] * cols[7]));
    }
    return v;
  };
  const std::vector<double> dyn = speeds(base.members[1]);
  const std::vector<double> stat = speeds(base.members[2]);
  ASSERT_GT(dyn.size(), 10u);
  ASSERT_GT(stat.size(), 10u);
  const double dyn_max = *std::max_element(dyn.begin(), dyn.end());
  const double stat_max = *std::max_element(stat.begin(), stat.end());
  EXPECT_LT(dyn.front(), 0.05 * dyn_max);
  EXPECT_GT(stat.front(), 0.9 * stat_max);
}

}  // namespace
}  // namespace deformservo::runner
