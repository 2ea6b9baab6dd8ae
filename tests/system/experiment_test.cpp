// The components built from an experiment file, as `deformservo run` drives them
// (runExperiment) and as the processes would: independent truth on the robot and eq 71 in every
// log, the run's log against the components' own values tick for tick, and the same log
// reported afterwards against the run's outputs.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <support/alloc_counter.hpp>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include <deformservo/model/analytic_scenes.hpp>
#include <deformservo/plant/soft_body_plant.hpp>
#include <deformservo/robot/kinematics.hpp>
#include <deformservo/runner/builders.hpp>
#include <deformservo/system/experiment.hpp>
#include <deformservo/system/run.hpp>
#include <deformservo/transport/bus.hpp>
#include <deformservo/transport/channels.hpp>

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

/// A directory of the current test's own: ctest runs the tests of this file in parallel, and
/// several run the same experiment.
std::string tempDir(const std::string& name) {
  const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string test = info ? std::string(info->name()) + "_" : std::string();
  const fs::path d = fs::temp_directory_path() / ("deformservo_experiment_test_" + test + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d.string();
}

struct Recorded {
  std::vector<Vec3> x, v;
  std::vector<VecX> dy, m, ydot;
  RunChannels channels;  ///< every tick's messages, as the processes would log them
  std::vector<long> oracle_ticks;
  std::vector<long> oracle_out_ticks;  ///< the tick at which each came out
};

/// Frames of a video file, decoded.
std::vector<cv::Mat> readFrames(const std::string& path) {
  cv::VideoCapture cap(path);
  std::vector<cv::Mat> frames;
  cv::Mat f;
  while (cap.isOpened() && cap.read(f)) frames.push_back(f.clone());
  return frames;
}

/// Relative tolerance of jacobian_rel_error: J-hat agrees to kTolerance, the oracle is the
/// same computation on the same state.
constexpr double kOracleTolerance = 1e-9;

Recorded runComponents(const runner::ExperimentSpec& spec, EmbeddedResult* result) {
  Recorded rec;
  *result = runExperimentEmbedded(spec, [&](const EmbeddedTick& t) {
    rec.x.push_back(t.state.x);
    rec.v.push_back(t.command.v);
    rec.dy.push_back(t.deformation.dy);
    rec.m.push_back(t.deformation.m);
    rec.ydot.push_back(t.deformation.ydot);
    LoggedTick lt;
    lt.have_state = lt.have_points = lt.have_jacobian = lt.have_command = lt.have_deformation =
        lt.have_truth = true;
    lt.state = t.state;
    lt.points = t.points;
    lt.jacobian = t.jacobian;
    lt.command = t.command;
    lt.deformation = t.deformation;
    lt.truth = t.truth;
    rec.channels.ticks.push_back(lt);
    if (t.oracle != nullptr) {  // the oracle of an earlier tick's state, finished now
      LoggedTick& of = rec.channels.ticks.at(static_cast<std::size_t>(t.oracle->tick));
      of.oracle = *t.oracle;
      of.have_oracle = true;
      rec.oracle_ticks.push_back(static_cast<long>(t.oracle->tick));
      rec.oracle_out_ticks.push_back(static_cast<long>(t.state.tick));
    }
  });
  return rec;
}

// The same arithmetic in the same order gives the same bits; 1e-9 (m, m/s, feature units)
// leaves room for a compiler's reordering, far below any difference of convention (one tick
// of exploration moves x by 4e-5 m).
constexpr double kTolerance = 1e-9;

/// Independent truth on a run's ROBOT_STATE and COMMAND, whatever produced them. Every field of
/// a ROBOT_STATE belongs to one instant: the tool is at x + base_offset, x-dot is the velocity
/// of the step into x, q and the tool pose agree (the tool point is fixed in the flange frame).
/// The ideal arm integrates the tick's command exactly, x[t+1] = x[t] + v[t] dt; the TX-60
/// integrates its joint command, q[t+1] = q[t] + omega[t] dt, and follows v to first order.
void expectPhysicalRobot(const runner::ExperimentSpec& spec, const RunChannels& ch,
                         const std::string& what) {
  SCOPED_TRACE(what);
  const double dt = spec.period;
  const bool tx60 = spec.robot.arm == ArmKind::kTx60;
  const ArmKinematics kin;  // flange pose only: the tool offset is what the test measures
  double worst_tool = 0, worst_xdot = 0, worst_step = 0, worst_follow = 0, worst_q = 0;
  Vec3 tool_in_flange = Vec3::Zero();
  long followed = 0;
  for (std::size_t t = 0; t < ch.ticks.size(); ++t) {
    const LoggedTick& l = ch.ticks[t];
    ASSERT_TRUE(l.have_state) << "tick " << t;
    const RobotState& st = l.state;
    worst_tool = std::max(worst_tool, (st.ee_position - spec.robot.base_offset - st.x).norm());
    const Vec3 fd = t == 0 ? Vec3::Zero() : Vec3((st.x - ch.ticks[t - 1].state.x) / dt);
    worst_xdot = std::max(worst_xdot, (st.xdot - fd).norm());
    if (tx60) {
      ASSERT_EQ(st.q.size(), 6) << "tick " << t;
      const Pose flange = kin.flangePose(JointVector(st.q));
      const Vec3 p = flange.inverse() * st.ee_position;
      if (t == 0) tool_in_flange = p;
      worst_tool = std::max(worst_tool, (p - tool_in_flange).norm());
      const Eigen::Quaterniond rot(flange.linear());
      worst_tool = std::max(worst_tool, rot.angularDistance(st.ee_orientation));
    } else {
      worst_tool =
          std::max(worst_tool, st.ee_orientation.angularDistance(Eigen::Quaterniond::Identity()));
    }
    if (t + 1 >= ch.ticks.size() || !l.have_command || !ch.ticks[t + 1].have_state) continue;
    const RobotState& next = ch.ticks[t + 1].state;
    const Command& c = l.command;
    if (!tx60) {
      worst_step = std::max(worst_step, (next.x - st.x - c.v * dt).norm());
      continue;
    }
    ASSERT_EQ(c.omega.size(), 6) << "tick " << t;
    worst_q = std::max(worst_q, (next.q - st.q - c.omega * dt).cwiseAbs().maxCoeff());
    if (c.v.norm() > 1e-3) {
      worst_follow = std::max(worst_follow, ((next.x - st.x) / dt - c.v).norm() / c.v.norm());
      ++followed;
    }
  }
  // Eq 71 with eq 70's filter written out: m[t] = J-hat[t] f[t], f the low-pass (gamma =
  // flow_gamma, exact for a held input) of the x-dot the estimator is given: the measured one
  // (ROBOT_STATE).
  const double blend = 1.0 - std::exp(-spec.controller.flow_gamma * dt);
  const bool adaptive = spec.controller.law == LawKind::kAdaptive;
  Vec3 f = Vec3::Zero();
  double worst_m = 0, worst_model_m = 0;
  long m_checked = 0, model_checked = 0;
  for (std::size_t t = 0; t < ch.ticks.size(); ++t) {
    const LoggedTick& l = ch.ticks[t];
    const Vec3& u = l.state.xdot;
    f = t == 0 ? u : Vec3(f + blend * (u - f));
    // Algorithm 2: DEFORMATION carries the law's own model J, m = J-hat v (after eq 2).
    if (adaptive && l.have_deformation && l.have_command &&
        l.deformation.phase == RunPhase::kServo) {
      ASSERT_EQ(l.deformation.J.rows(), 2) << "tick " << t;
      const VecX m = l.deformation.J * l.command.v;
      worst_model_m =
          std::max(worst_model_m, (l.deformation.m - m).norm() / std::max(1e-6, m.norm()));
      ++model_checked;
    }
    if (!l.have_deformation || !l.have_jacobian || adaptive) continue;
    const VecX m = l.jacobian.deformation * f;
    worst_m = std::max(worst_m, (l.deformation.m - m).norm() / std::max(1e-6, m.norm()));
    ++m_checked;
  }
  if (!adaptive) {
    EXPECT_GT(m_checked, 100);
    EXPECT_LT(worst_m, 1e-9) << "m is not J-hat times the filtered x-dot (eq 71)";
  } else {
    EXPECT_GT(model_checked, 10);
    EXPECT_LT(worst_model_m, 1e-9) << "DEFORMATION's J is not the adaptive model's";
  }
  // Section 6.6's path: in the servo phase the feed-forward law puts x on
  // x_s0 + a_j sin(2 pi t / T_j) (x_s0 where the servo starts), whatever the plant.
  if (spec.controller.law == LawKind::kFeedForward && !tx60) {
    long start = -1, on_path = 0;
    double worst_path = 0;
    for (std::size_t t = 0; t < ch.ticks.size(); ++t) {
      const LoggedTick& l = ch.ticks[t];
      if (!l.have_state || !l.have_deformation || l.deformation.phase == RunPhase::kInit) continue;
      if (start < 0) start = static_cast<long>(t);
      const double ts = static_cast<double>(static_cast<long>(t) - start) * dt;
      const Vec3& x0 = ch.ticks[static_cast<std::size_t>(start)].state.x;
      Vec3 path;
      for (int j = 0; j < 3; ++j) {
        path(j) = x0(j) + spec.controller.amplitude(j) *
                              std::sin(2.0 * M_PI * ts / spec.controller.path_period(j));
      }
      worst_path = std::max(worst_path, (l.state.x - path).norm());
      ++on_path;
    }
    std::printf("[  STATS   ] %s: feed-forward path followed to %.2g m over %ld ticks\n",
                what.c_str(), worst_path, on_path);
    EXPECT_GT(on_path, 100);
    EXPECT_LT(worst_path, 1e-12) << "x left section 6.6's path";
  }
  std::printf(
      "[  STATS   ] %s: %zu ticks, tool %.2g, xdot - finite difference %.2g m/s, ideal "
      "step %.2g m, q step %.2g rad, TX-60 follows v to %.2g (%ld ticks), eq 71 to %.2g (%ld "
      "ticks)\n",
      what.c_str(), ch.ticks.size(), worst_tool, worst_xdot, worst_step, worst_q, worst_follow,
      followed, worst_m, m_checked);
  EXPECT_LT(worst_tool, 1e-9) << "ROBOT_STATE's tool pose is not that of its x and q";
  EXPECT_LT(worst_xdot, 1e-9) << "x-dot is not the velocity of the step into x";
  EXPECT_LT(worst_step, 1e-12) << "the ideal arm did not move by v dt";
  EXPECT_LT(worst_q, 1e-12) << "the TX-60 did not move its joints by omega dt";
  if (tx60) {
    EXPECT_GT(followed, 100);
    EXPECT_LT(worst_follow, 1e-3) << "the TX-60 does not follow v";
  }
}

/// `deformservo run` (runExperiment) on `spec` against its own record: its run.lcmlog carries
/// a physical robot and, tick for tick, what the components computed (runExperimentEmbedded, to
/// kTolerance, as many ticks); and the same log reported afterwards (reportFromLog: the rule
/// of the multi-process runs) gives its summary, trace.csv byte for byte and, with the video
/// on, its frames pixel for pixel (the video written live against the one rendered from the
/// log on a replayed plant).
void expectRunIsItsLog(const runner::ExperimentSpec& spec, const std::string& file) {
  runner::RunOptions o;
  o.out_dir = tempDir(spec.name + "_run");
  const runner::RunOutcome run = runExperiment(spec, o);
  const RunChannels logged = readRunChannels(o.out_dir + "/run.lcmlog");
  expectPhysicalRobot(spec, logged, file + " (the run's log)");

  EmbeddedResult result;
  const Recorded rec = runComponents(spec, &result);
  expectPhysicalRobot(spec, rec.channels, file + " (the components)");
  ASSERT_EQ(logged.ticks.size(), rec.x.size());
  ASSERT_EQ(run.summary.ticks + run.summary.init_ticks + 1, static_cast<long>(rec.x.size()))
      << "the last tick is the final measurement";
  double dx = 0, dv = 0, ddy = 0, dflow = 0;
  for (std::size_t t = 0; t < rec.x.size(); ++t) {
    const LoggedTick& l = logged.ticks[t];
    ASSERT_TRUE(l.have_state && l.have_command && l.have_deformation && l.have_truth)
        << "tick " << t;
    dx = std::max(dx, (l.state.x - rec.x[t]).cwiseAbs().maxCoeff());
    dv = std::max(dv, (l.command.v - rec.v[t]).cwiseAbs().maxCoeff());
    ddy = std::max(ddy, (l.deformation.dy - rec.dy[t]).cwiseAbs().maxCoeff());
    // m = J-hat xdot and the measured flow, as DEFORMATION carries them.
    dflow = std::max({dflow, (l.deformation.m - rec.m[t]).cwiseAbs().maxCoeff(),
                      (l.deformation.ydot - rec.ydot[t]).cwiseAbs().maxCoeff()});
    ASSERT_EQ(l.deformation.phase, rec.channels.ticks[t].deformation.phase) << "tick " << t;
  }
  std::printf(
      "[  STATS   ] %s: %zu ticks, max |dx| %.3g m, |dv| %.3g m/s, |ddy| %.3g, |dm, dydot| "
      "%.3g; |dy| %.6g\n",
      file.c_str(), rec.x.size(), dx, dv, ddy, dflow, run.summary.final_error_norm);
  EXPECT_LE(std::max({dx, dv, ddy, dflow}), kTolerance);
  EXPECT_NEAR(result.final_error_norm, run.summary.final_error_norm, kTolerance);
  EXPECT_EQ(result.converged, run.summary.converged);
  // Some servo motion was compared, not only the exploration.
  EXPECT_GT(run.summary.ticks, 10);

  runner::RunOptions ro;
  ro.out_dir = tempDir(spec.name + "_report");
  const runner::RunOutcome report = reportFromLog(o.out_dir + "/run.lcmlog", spec, ro);
  EXPECT_EQ(report.summary.ticks, run.summary.ticks);
  EXPECT_EQ(report.summary.init_ticks, run.summary.init_ticks);
  EXPECT_EQ(report.summary.converged, run.summary.converged);
  EXPECT_EQ(report.summary.final_error_norm, run.summary.final_error_norm);
  EXPECT_EQ(report.summary.rank_deficient_ticks, run.summary.rank_deficient_ticks);
  EXPECT_EQ(report.summary.saturated_ticks, run.summary.saturated_ticks);
  EXPECT_EQ(report.summary.jacobian_rel_error, run.summary.jacobian_rel_error);
  EXPECT_EQ(report.ok, run.ok);
  if (spec.outputs.oracle_period > 0) {
    ASSERT_TRUE(run.summary.jacobian_rel_error.has_value());
    std::printf("[  STATS   ] %s: jacobian_rel_error %.12g over %ld oracle samples\n", file.c_str(),
                *run.summary.jacobian_rel_error, run.summary.oracle_samples);
  }
  if (spec.outputs.trace) {
    std::ifstream a(o.out_dir + "/trace.csv"), b(ro.out_dir + "/trace.csv");
    const std::string ta((std::istreambuf_iterator<char>(a)), {});
    const std::string tb((std::istreambuf_iterator<char>(b)), {});
    EXPECT_GT(ta.size(), 1000u);
    EXPECT_EQ(ta, tb) << "trace.csv of the run and of its log";
  }
  if (spec.outputs.video) {
    const std::vector<cv::Mat> a = readFrames(o.out_dir + "/video.avi");
    const std::vector<cv::Mat> b = readFrames(ro.out_dir + "/video.avi");
    ASSERT_GT(a.size(), 1u);
    ASSERT_EQ(a.size(), b.size());
    double worst = 0;
    for (std::size_t i = 0; i < a.size(); ++i)
      worst = std::max(worst, cv::norm(a[i], b[i], cv::NORM_INF));
    std::printf("[  STATS   ] %s: %zu video frames, max pixel difference %g\n", file.c_str(),
                a.size(), worst);
    // Same markers, surface, overlays and noise: the same pixels.
    EXPECT_EQ(worst, 0.0);
  }
}

void expectRunIsItsLog(const std::string& file, const std::vector<std::string>& overrides) {
  expectRunIsItsLog(runner::loadExperiment(configFile(file), overrides), file);
}

/// One member of a comparison file, with the overrides on top.
runner::ExperimentSpec member(const std::string& file, const std::string& name,
                              const std::vector<std::string>& overrides) {
  const runner::ExperimentSpec base = runner::loadExperiment(configFile(file), overrides);
  for (const runner::MemberSpec& m : base.members)
    if (m.name == name) return runner::loadMember(base, m);
  ADD_FAILURE() << file << " has no member " << name;
  return base;
}

/// A run's outputs with the oracle and the video, for the comparison.
std::vector<std::string> withOracleAndVideo(std::vector<std::string> o, const std::string& period) {
  o.push_back("outputs.oracle_period=" + period);
  o.push_back("outputs.video=true");
  return o;
}

TEST(ExperimentComponents, AnalyticFoamRunIsItsLog) {
  expectRunIsItsLog("foam_three_angles_analytic.yaml", shortRun("3"));
}

TEST(ExperimentComponents, BulletFoamRunIsItsLog) {
  std::vector<std::string> o = shortRun("1");
  o.push_back("controller.exploration.period=0.5");
  expectRunIsItsLog("foam_three_angles.yaml", o);
}

TEST(ExperimentComponents, AnalyticRunToConvergenceIsItsLog) {
  expectRunIsItsLog("beam_curvature_angle_analytic.yaml", shortRun("30"));
}

TEST(ExperimentComponents, AnalyticKltRunIsItsLog) {
  std::vector<std::string> o = shortRun("1");
  o.push_back("tracker.type=klt");
  o.push_back("tracker.image_noise=2");
  expectRunIsItsLog("foam_three_angles_analytic.yaml", o);

  // The components' KLT measurements against the projected markers (MARKERS_TRUTH) at the
  // ticks of a new frame: within the tracker's budget on noisy images (tracking_test: RMS
  // 0.3 px), every marker tracked.
  const runner::ExperimentSpec spec =
      runner::loadExperiment(configFile("foam_three_angles_analytic.yaml"), o);
  EmbeddedResult result;
  const Recorded rec = runComponents(spec, &result);
  double sq = 0, worst = 0;
  long n = 0, frames = 0;
  for (const LoggedTick& l : rec.channels.ticks) {
    if (l.points.capture_utime != l.state.header.utime) continue;  // a held measurement
    ++frames;
    for (std::size_t i = 0; i < l.points.valid.size(); ++i) {
      ASSERT_TRUE(l.points.valid[i]) << "marker " << i << " lost at tick " << l.state.tick;
      const double e = (l.points.s.segment<2>(2 * static_cast<Eigen::Index>(i)) -
                        l.truth.s.segment<2>(2 * static_cast<Eigen::Index>(i)))
                           .norm();
      sq += e * e;
      worst = std::max(worst, e);
      ++n;
    }
  }
  const double rms = std::sqrt(sq / static_cast<double>(std::max(1L, n)));
  std::printf("[  STATS   ] KLT on the components: %ld frames, RMS %.3f px, worst %.3f px\n",
              frames, rms, worst);
  EXPECT_GT(frames, 20);
  EXPECT_LT(rms, 0.3);
  EXPECT_LT(worst, 1.0);
}

// Through the TX-60 (the estimator's x-dot is the arm's measured one, ROBOT_STATE's).
TEST(ExperimentComponents, Tx60RunIsItsLog) {
  std::vector<std::string> o = shortRun("30");
  o.push_back("robot.arm=tx60");
  expectRunIsItsLog("beam_curvature_angle_analytic.yaml", o);
}

TEST(ExperimentComponents, AnalyticOracleAndVideoAreItsLog) {
  expectRunIsItsLog("foam_three_angles_analytic.yaml", withOracleAndVideo(shortRun("3"), "0.5"));
}

TEST(ExperimentComponents, BulletOracleAndVideoAreItsLog) {
  std::vector<std::string> o = withOracleAndVideo(shortRun("1"), "0.2");
  o.push_back("controller.exploration.period=0.5");
  expectRunIsItsLog("foam_three_angles.yaml", o);
}

// outputs.oracle_settle=settled holds each displaced state until the markers settle
// (OracleConfig::settled); on the foam, whose fixed 75 ticks
// leave it creeping, it is another oracle than the fixed one, on the same trajectory.
TEST(ExperimentComponents, SettledOracleIsItsLogAndNotTheFixedOne) {
  std::vector<std::string> o = shortRun("1");
  o.push_back("controller.exploration.period=0.5");
  o.push_back("outputs.oracle_period=0.5");
  std::vector<std::string> settled = o;
  settled.push_back("outputs.oracle_settle=settled");
  const runner::ExperimentSpec spec =
      runner::loadExperiment(configFile("foam_three_angles.yaml"), settled);
  ASSERT_TRUE(spec.outputs.oracle_settled);
  expectRunIsItsLog(spec, "foam_three_angles.yaml (settled oracle)");
  runner::RunOptions a, b;
  a.out_dir = tempDir("fixed");
  b.out_dir = tempDir("settled");
  const runner::RunOutcome fixed =
      runExperiment(runner::loadExperiment(configFile("foam_three_angles.yaml"), o), a);
  const runner::RunOutcome held = runExperiment(spec, b);
  ASSERT_TRUE(fixed.summary.jacobian_rel_error && held.summary.jacobian_rel_error);
  EXPECT_EQ(fixed.summary.oracle_samples, held.summary.oracle_samples);
  EXPECT_GT(held.summary.oracle_samples, 0);
  EXPECT_NE(*fixed.summary.jacobian_rel_error, *held.summary.jacobian_rel_error);
  EXPECT_EQ(fixed.summary.final_error_norm, held.summary.final_error_norm) << "same trajectory";
}

// With KLT the renderer also draws the tracker's noisy frames: the video's noise is the
// embedded run's only if the two draw in the same order.
TEST(ExperimentComponents, KltVideoIsItsLog) {
  std::vector<std::string> o = withOracleAndVideo(shortRun("1"), "0.5");
  o.push_back("tracker.type=klt");
  o.push_back("tracker.image_noise=2");
  expectRunIsItsLog("foam_three_angles_analytic.yaml", o);
}

// The oracle (on a second plant, on its own thread) leaves the run as it is, bit for bit; it is
// taken at multiples of oracle_period / dt after the first servo tick and comes out
// oracle_period / dt - 1 ticks later, or with the run's last tick.
TEST(ExperimentComponents, OracleLeavesTheTrajectoryAsItIs) {
  std::vector<std::string> o = shortRun("1");
  o.push_back("controller.exploration.period=0.5");
  const runner::ExperimentSpec without =
      runner::loadExperiment(configFile("foam_three_angles.yaml"), o);
  o.push_back("outputs.oracle_period=0.1");
  const runner::ExperimentSpec with =
      runner::loadExperiment(configFile("foam_three_angles.yaml"), o);
  EmbeddedResult ra, rb;
  const Recorded a = runComponents(without, &ra);
  const Recorded b = runComponents(with, &rb);
  EXPECT_TRUE(a.oracle_ticks.empty());
  ASSERT_EQ(a.x.size(), b.x.size());
  for (std::size_t t = 0; t < a.x.size(); ++t) {
    ASSERT_EQ(a.x[t], b.x[t]) << "tick " << t;
    ASSERT_EQ(a.v[t], b.v[t]) << "tick " << t;
    ASSERT_EQ(a.dy[t], b.dy[t]) << "tick " << t;
  }
  const long every = std::lround(0.1 / with.period);
  const long first = runner::explorationTicks(with) + 1;
  std::vector<long> expected;
  for (long t = first; t < static_cast<long>(b.x.size()); ++t)
    if (t % every == 0) expected.push_back(t);
  EXPECT_FALSE(expected.empty());
  EXPECT_EQ(b.oracle_ticks, expected);
  const long last = static_cast<long>(b.x.size()) - 1;
  std::vector<long> out;
  for (long t : expected) out.push_back(std::min(t + every - 1, last));
  EXPECT_EQ(b.oracle_out_ticks, out);
}

// jacobian_rel_error against independent truth: on the analytic plant the deformation
// Jacobian at a logged state is the features' dy/ds times the plant's exact ds/dx (eq 10) at x.
// The summary's value must be the mean of ||J-hat - J|| / ||J|| over the oracle's ticks, from
// the run's log and from the components' channels alike.
TEST(ExperimentComponents, JacobianErrorIsJHatAgainstTheAnalyticJacobian) {
  std::vector<std::string> o = shortRun("10");
  o.back() = "outputs.oracle_period=0.5";
  const runner::ExperimentSpec spec =
      runner::loadExperiment(configFile("foam_three_angles_analytic.yaml"), o);
  const AnalyticScene scene = makeAnalyticScene(spec.scene.name);
  const FeatureStack features = spec.featureStack();
  const long every = std::lround(0.5 / spec.period);
  const long first = runner::explorationTicks(spec) + 1;
  auto meanError = [&](const RunChannels& ch, long last) {
    double sum = 0;
    long n = 0;
    VecX y(features.dimension());
    DeformationJacobian J(features.dimension(), kDof);
    for (long t = first; t <= last; ++t) {
      if (t % every != 0) continue;
      const LoggedTick& l = ch.ticks[static_cast<std::size_t>(t)];
      EXPECT_TRUE(l.have_state && l.have_points && l.have_jacobian) << "tick " << t;
      features.evaluate(l.points.s, scene.plant.pointJacobian(l.state.x), y, J);
      sum += (l.jacobian.deformation - J).norm() / J.norm();
      ++n;
    }
    EXPECT_GE(n, 5);
    return sum / static_cast<double>(n);
  };
  runner::RunOptions ro;
  ro.out_dir = tempDir("single");
  const runner::RunOutcome single = runExperiment(spec, ro);
  const RunChannels logged = readRunChannels(ro.out_dir + "/run.lcmlog");
  const long servo_end = single.summary.init_ticks + single.summary.ticks - 1;
  ASSERT_TRUE(single.summary.jacobian_rel_error.has_value());
  const double from_log = meanError(logged, servo_end);
  std::printf("[  STATS   ] jacobian_rel_error: the run %.12g, from its log %.12g\n",
              *single.summary.jacobian_rel_error, from_log);
  EXPECT_NEAR(*single.summary.jacobian_rel_error, from_log, 1e-9 * from_log);

  EmbeddedResult result;
  const Recorded rec = runComponents(spec, &result);
  runner::RunOptions mo;
  mo.out_dir = tempDir("components");
  const runner::RunOutcome multi = outputsFromChannels(spec, rec.channels, mo, 0.0);
  ASSERT_TRUE(multi.summary.jacobian_rel_error.has_value());
  const double from_channels = meanError(rec.channels, servo_end);
  EXPECT_NEAR(*multi.summary.jacobian_rel_error, from_channels, 1e-9 * from_channels);
}

// Algorithm 2 on the components: the sample visits and the return (init), then eqs 53 and 58
// until ||ds|| < small_val.
TEST(ExperimentComponents, AnalyticAdaptiveRunIsItsLog) {
  std::vector<std::string> o = shortRun("20");
  o.push_back("plant=analytic");
  expectRunIsItsLog("point_adaptive.yaml", o);
}

// A partitioned trajectory on the components, and the adaptive oracle's schedule: both start
// when the sampling ends, which the sim learns from DEFORMATION (Sim::lawPhase).
TEST(ExperimentComponents, AnalyticAdaptiveWaypointsAndOracleAreItsLog) {
  std::vector<std::string> o = shortRun("30");
  o.insert(o.end(), {"plant=analytic", "controller.waypoints=2", "controller.theta0=fit",
                     "controller.approach_gain=10", "outputs.oracle_period=0.05"});
  expectRunIsItsLog("point_adaptive.yaml", o);
}

TEST(ExperimentComponents, BulletAdaptiveRunIsItsLog) {
  expectRunIsItsLog("point_adaptive.yaml", shortRun("2"));
}

TEST(ExperimentComponents, AdaptiveInitIsTheSampleVisits) {
  std::vector<std::string> o = shortRun("2");
  o.push_back("plant=analytic");
  const runner::ExperimentSpec spec = runner::loadExperiment(configFile("point_adaptive.yaml"), o);
  EmbeddedResult result;
  const Recorded rec = runComponents(spec, &result);
  // Each of the six samples and the return take ticks of P-control at 2/s from >= 1 cm away.
  ASSERT_GT(result.init_ticks, 6 * 100);
  // The run starts and its init phase ends at x(0) (within the approach tolerance, 0.1 mm).
  const Vec3 x0 = rec.x.front();
  EXPECT_LT((rec.x[static_cast<std::size_t>(result.init_ticks)] - x0).norm(), 1e-4);
  EXPECT_GT((rec.x[static_cast<std::size_t>(result.init_ticks / 2)] - x0).norm(), 5e-3);
  for (std::size_t t = 0; t < rec.channels.ticks.size(); ++t) {
    const RunPhase p = rec.channels.ticks[t].deformation.phase;
    ASSERT_EQ(p == RunPhase::kInit, static_cast<long>(t) < result.init_ticks) << "tick " << t;
  }
  // Algorithm 2 step 1 against the file: x passes within the approach tolerance of every
  // configured sample x(0) + o_j, in the file's order, before the init phase ends.
  ASSERT_EQ(spec.controller.samples.size(), 6u);
  std::size_t next = 0;
  for (long t = 0; t < result.init_ticks && next < spec.controller.samples.size(); ++t) {
    if ((rec.x[static_cast<std::size_t>(t)] - (x0 + spec.controller.samples[next])).norm() < 1e-4)
      ++next;
  }
  EXPECT_EQ(next, spec.controller.samples.size()) << "visited " << next << " samples in order";
}

TEST(ExperimentComponents, AnalyticFeedForwardRunIsItsLog) {
  std::vector<std::string> o = shortRun("2");
  o.push_back("plant=analytic");
  o.push_back("controller.exploration.period=0.5");
  expectRunIsItsLog(member("point_estimators_comparison.yaml", "broyden", o),
                    "point_estimators_comparison.yaml (broyden)");
}

TEST(ExperimentComponents, BulletFeedForwardRunIsItsLog) {
  std::vector<std::string> o = shortRun("1");
  o.push_back("controller.exploration.period=0.5");
  expectRunIsItsLog(member("point_estimators_comparison.yaml", "affine", o),
                    "point_estimators_comparison.yaml (affine)");
}

TEST(ExperimentComponents, EveryLawBuildsComponents) {
  for (const char* file : {"point_adaptive.yaml", "beam_curvature_angle_analytic.yaml"}) {
    const runner::ExperimentSpec spec = runner::loadExperiment(configFile(file));
    EXPECT_NO_THROW(requireComponentLaw(spec)) << file;
    EXPECT_NO_THROW(systemConfigFor(spec)) << file;
    EXPECT_NE(makeCommandLaw(spec), nullptr) << file;
    EXPECT_NE(makeEstimate(spec), nullptr) << file;
  }
}

// The command's step allocates nothing in either phase of the adaptive and feed-forward laws
// (the adaptive model is built once, at the end of step 1, and that tick is not counted).
TEST(ExperimentComponents, AdaptiveAndFeedForwardTicksAllocateNothing) {
  if (!testing::allocationCountingAvailable()) GTEST_SKIP() << "allocations not countable here";
  std::vector<std::string> o = shortRun("2");
  o.push_back("plant=analytic");
  const std::vector<runner::ExperimentSpec> specs = {
      runner::loadExperiment(configFile("point_adaptive.yaml"), o),
      member("point_estimators_comparison.yaml", "perspective", o)};
  for (const runner::ExperimentSpec& spec : specs) {
    ComponentLoop loop = makeLoop(spec);
    const Sim& sim = *loop.sim;
    long counted[2] = {0, 0}, allocs[2] = {0, 0};
    RunPhase last = RunPhase::kInit;
    for (long i = 0; i < runTicks(spec) && last != RunPhase::kFinal; ++i) {
      const std::int64_t t = sim.tick();
      ASSERT_TRUE(loop.track->step(t, &sim.truth(), sim.image(), loop.points));
      loop.estimate->step(loop.points, sim.state(), loop.jacobian);
      long n = 0;
      {
        testing::AllocationCounter count;
        loop.law->step(t, &sim.state(), &loop.points, &loop.jacobian, loop.command,
                       loop.deformation);
        n = count.count();
      }
      // Skip the first ticks of each phase (first use) and the tick the phase changes.
      const RunPhase phase_now = loop.deformation.phase;
      const int phase = phase_now == RunPhase::kInit ? 0 : 1;
      if (phase_now == last && i > 3 && phase_now != RunPhase::kFinal) {
        allocs[phase] += n;
        ++counted[phase];
      }
      last = phase_now;
      loop.advance();
    }
    EXPECT_GT(counted[0], 100) << spec.name;
    EXPECT_GT(counted[1], 100) << spec.name;
    EXPECT_EQ(allocs[0], 0) << spec.name << ": init";
    EXPECT_EQ(allocs[1], 0) << spec.name << ": servo";
  }
}

// The whole default pipeline per tick once warm: the Bullet sheet (through the plant's
// recycling pool), the TX-60, the rendered noisy 640 x 480 frames, the estimator and the law
// allocate nothing, each counted alone, but for OpenCV's polygon fill of the object's facets
// (cv::fillConvexPoly copies its vertices): at most one per facet. The KLT tracker (OpenCV's
// calcOpticalFlowPyrLK builds its pyramids per call) runs before the control tick and is only
// counted.
TEST(ExperimentComponents, DefaultPipelineTickAllocatesNothing) {
  if (!testing::allocationCountingAvailable()) GTEST_SKIP() << "allocations not countable here";
  // A camera frame every tick (the scene's is 30 fps): every tick renders, tracks and encodes.
  std::vector<std::string> o = shortRun("1");
  o.push_back("scene_set=[\"camera.frame_rate=250\"]");
  ComponentLoop loop = makeLoop(runner::loadExperiment(configFile("default.yaml"), o));
  Sim& sim = *loop.sim;
  long parts[4] = {0, 0, 0, 0};
  long frames = 0;
  for (int i = 0; i < 60; ++i) {
    const std::int64_t t = sim.tick();
    ASSERT_NE(sim.image(), nullptr) << "tick " << t;  // a frame every tick (above)
    long n[4] = {0, 0, 0, 0};
    bool have = false;
    {
      testing::AllocationCounter a;
      have = loop.track->step(t, &sim.truth(), sim.image(), loop.points);
      n[0] = a.count();
    }
    ASSERT_TRUE(have) << "tick " << t;
    {
      testing::AllocationCounter a;
      loop.estimate->step(loop.points, sim.state(), loop.jacobian);
      n[1] = a.count();
    }
    {
      testing::AllocationCounter a;
      loop.law->step(t, &sim.state(), &loop.points, &loop.jacobian, loop.command, loop.deformation);
      n[2] = a.count();
    }
    {
      testing::AllocationCounter a;
      loop.advance();
      n[3] = a.count();
    }
    if (i < 20) continue;  // warm-up
    ++frames;
    for (int j = 0; j < 4; ++j) parts[j] += n[j];
  }
  EXPECT_EQ(frames, 40);
  ::testing::Test::RecordProperty("track_allocations_per_frame",
                                  std::to_string(static_cast<double>(parts[0]) / frames));
  EXPECT_EQ(parts[1], 0) << "estimate";
  EXPECT_EQ(parts[2], 0) << "command";
  const runner::ExperimentSpec spec = runner::loadExperiment(configFile("default.yaml"));
  const plant::SoftBodyPlant plant(spec.scene);
  std::vector<Facet> facets;
  runner::sceneFacets(plant, facets);
  ::testing::Test::RecordProperty("sim_allocations_per_frame",
                                  std::to_string(static_cast<double>(parts[3]) / frames));
  EXPECT_LE(parts[3], frames * static_cast<long>(facets.size()))
      << "sim (Bullet, TX-60, renderer): more than one allocation per facet";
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

// The log reader keeps each tick's first message (a stale zero command may follow the real
// one) and the sim's deadline misses, not another process's.
TEST(ExperimentComponents, ReadRunChannelsKeepsFirstMessagesAndSimMisses) {
  const std::string path = tempDir("channels") + "/run.lcmlog";
  {
    LcmBus memq("memq://");
    LogWriter log(path);
    RecordingBus bus(memq, log, [] { return std::int64_t{0}; });
    Publisher<RobotState> states(bus, std::string(channels::kRobotState));
    Publisher<Command> commands(bus, std::string(channels::kCommand));
    Publisher<ProcessStatus> status(bus, std::string(channels::kStatus));
    for (int t = 0; t < 2; ++t) {
      RobotState s;
      s.tick = t;
      s.x = Vec3::Constant(t);
      ASSERT_TRUE(states.publish(s));
      Command c;
      c.tick = t;
      c.v = Vec3::Constant(0.01 * (t + 1));
      ASSERT_TRUE(commands.publish(c));
      c.v.setZero();
      c.status = CommandStatus::kStaleInput;
      ASSERT_TRUE(commands.publish(c));
    }
    ProcessStatus sim, command;
    sim.process = "sim";
    sim.deadline_misses = 3;
    command.process = "command";
    command.deadline_misses = 7;
    ASSERT_TRUE(status.publish(sim));
    ASSERT_TRUE(status.publish(command));
    log.flush();
  }
  const RunChannels ch = readRunChannels(path);
  ASSERT_EQ(ch.ticks.size(), 2u);
  EXPECT_EQ(ch.deadline_misses, 3);
  EXPECT_EQ(ch.dropped, 0);
  for (int t = 0; t < 2; ++t) {
    const LoggedTick& lt = ch.ticks[static_cast<std::size_t>(t)];
    EXPECT_TRUE(lt.have_state && lt.have_command);
    EXPECT_FALSE(lt.have_points || lt.have_jacobian || lt.have_deformation);
    EXPECT_EQ(lt.state.x, Vec3::Constant(t));
    EXPECT_EQ(lt.command.status, CommandStatus::kOk);
    EXPECT_EQ(lt.command.v, Vec3::Constant(0.01 * (t + 1)));
  }
}

// The run's own estimator replayed over its channels is its estimate, tick for tick, and is
// judged as summary.json judges it: the same flow RMS and Jacobian error. Other estimators get
// the same data and their own numbers.
TEST(ExperimentReplay, TheRunsEstimatorReplayedIsTheRunsAndOthersAreJudgedAlike) {
  std::vector<std::string> o = shortRun("10");
  o.back() = "outputs.oracle_period=0.5";
  const runner::ExperimentSpec spec =
      runner::loadExperiment(configFile("foam_three_angles_analytic.yaml"), o);
  EmbeddedResult result;
  const Recorded rec = runComponents(spec, &result);
  runner::RunOptions ro;
  ro.out_dir = tempDir("components");
  const runner::RunOutcome run = outputsFromChannels(spec, rec.channels, ro, 0.0);
  ASSERT_TRUE(run.summary.flow_rms && run.summary.jacobian_rel_error);

  long estimates = 0;
  const std::vector<EstimatorReplay> r =
      replayExperiment(rec.channels, spec, {spec.estimator.type, "broyden", "affine"},
                       [&](const JacobianEstimate&) { ++estimates; });
  ASSERT_EQ(r.size(), 3u);
  const EstimatorReplay& own = r[0];
  EXPECT_EQ(own.estimator, spec.estimator.type);
  EXPECT_EQ(estimates, 3 * own.updates);
  EXPECT_EQ(own.updates, static_cast<long>(rec.channels.ticks.size()) - 1) << "up to FINAL";
  ASSERT_TRUE(own.online_max_difference.has_value());
  EXPECT_LE(*own.online_max_difference, 1e-12);
  ASSERT_TRUE(own.flow_rms && own.jacobian_rel_error);
  EXPECT_NEAR(*own.flow_rms, *run.summary.flow_rms, 1e-9 * *run.summary.flow_rms);
  EXPECT_NEAR(*own.jacobian_rel_error, *run.summary.jacobian_rel_error,
              1e-9 * *run.summary.jacobian_rel_error);
  for (std::size_t i = 1; i < r.size(); ++i) {
    SCOPED_TRACE(r[i].estimator);
    EXPECT_FALSE(r[i].online_max_difference.has_value()) << "the run logged another's J-hat";
    ASSERT_TRUE(r[i].flow_rms && r[i].jacobian_rel_error);
    EXPECT_NE(*r[i].jacobian_rel_error, *own.jacobian_rel_error);
    EXPECT_GT(*r[i].flow_rms, 0.0);
  }
  std::printf(
      "[  STATS   ] replay: J rel error %s %.4g, broyden %.4g, affine %.4g; flow rms "
      "%.4g, %.4g, %.4g\n",
      own.estimator.c_str(), *own.jacobian_rel_error, *r[1].jacobian_rel_error,
      *r[2].jacobian_rel_error, *own.flow_rms, *r[1].flow_rms, *r[2].flow_rms);
  EXPECT_THROW(replayExperiment(rec.channels, spec, {"kalman"}), std::invalid_argument);
}

// A real-time log may lack a message of a tick: kGaps leaves such ticks out and says how
// many; a lockstep reading refuses them. A log that stops before its FINAL ends at its last
// DEFORMATION.
TEST(ExperimentReport, GapsOfARealTimeLogAreLeftOutAndCounted) {
  const runner::ExperimentSpec spec =
      runner::loadExperiment(configFile("foam_three_angles_analytic.yaml"), shortRun("3"));
  EmbeddedResult result;
  Recorded rec = runComponents(spec, &result);
  const long n = static_cast<long>(rec.channels.ticks.size());
  ASSERT_GT(n, 100);
  RunChannels gaps = rec.channels;
  gaps.ticks[static_cast<std::size_t>(n - 20)].have_command = false;
  gaps.ticks[static_cast<std::size_t>(n - 10)].have_points = false;
  // The first servo tick incomplete too: the servo clock still starts there.
  const auto first_servo = static_cast<std::size_t>(runner::explorationTicks(spec));
  ASSERT_NE(gaps.ticks[first_servo].deformation.phase, RunPhase::kInit);
  ASSERT_EQ(gaps.ticks[first_servo - 1].deformation.phase, RunPhase::kInit);
  gaps.ticks[first_servo].have_jacobian = false;
  runner::RunOptions ro, ro_full;
  ro.out_dir = tempDir("gaps");
  ro_full.out_dir = tempDir("full");
  EXPECT_THROW(outputsFromChannels(spec, gaps, ro, 0.0), std::runtime_error);
  const runner::RunOutcome full = outputsFromChannels(spec, rec.channels, ro_full, 0.0);
  const runner::RunOutcome left = outputsFromChannels(spec, gaps, ro, 0.0, LogCompleteness::kGaps);
  EXPECT_EQ(left.summary.ticks, full.summary.ticks - 3);
  EXPECT_EQ(left.summary.final_error_norm, full.summary.final_error_norm);
  const auto last_t = [](const std::string& dir) {
    std::ifstream f(dir + "/trace.csv");
    std::string line, last;
    while (std::getline(f, line)) last = line;
    return last.substr(0, last.find(','));
  };
  EXPECT_EQ(last_t(ro.out_dir), last_t(ro_full.out_dir)) << "one servo clock";
  const auto noted = [](const runner::RunOutcome& r, const std::string& what) {
    return std::any_of(r.notes.begin(), r.notes.end(),
                       [&](const std::string& s) { return s.find(what) != std::string::npos; });
  };
  EXPECT_TRUE(noted(left, "3 ticks of the log lack one of their messages"));

  RunChannels cut = rec.channels;
  cut.ticks.resize(static_cast<std::size_t>(n - 5));  // no FINAL
  EXPECT_THROW(outputsFromChannels(spec, cut, ro, 0.0), std::runtime_error);
  const runner::RunOutcome ended = outputsFromChannels(spec, cut, ro, 0.0, LogCompleteness::kGaps);
  EXPECT_TRUE(noted(ended, "the log has no FINAL"));
  EXPECT_EQ(ended.summary.final_error_norm, cut.ticks.back().deformation.dy.norm());
}

}  // namespace
}  // namespace deformservo
