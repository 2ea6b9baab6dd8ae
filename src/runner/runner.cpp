#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <deformservo/core/check.hpp>
#include <deformservo/robot/arm.hpp>
#include <deformservo/runner/builders.hpp>
#include <deformservo/runner/child_process.hpp>
#include <deformservo/runner/runner.hpp>

#include "world.hpp"

namespace deformservo::runner {

namespace fs = std::filesystem;

namespace {

constexpr double kPi = 3.14159265358979323846;

/// A target the features do not tell from the start "converges" at tick 0 and says nothing:
/// the object did not deform (too stiff, too damped, too light) or the motion does not show in
/// them. (A feed-forward run has no convergence to judge: its y* is only for the record.)
void requireTargetChange(const ExperimentSpec& e, const FeatureStack& f, const VecX& y0,
                         const VecX& y_star, const char* key) {
  VecX dy(y_star.size());
  f.error(y0, y_star, dy);
  if (e.controller.law != LawKind::kFeedForward && dy.allFinite() && dy.norm() < e.small_val) {
    throw config::ConfigError(
        e.file, 0, key,
        describe("the target changes the features by ", dy.norm(), ", less than small_val (",
                 e.small_val, "): the run would end at its first tick. The object did not ",
                 "deform (check the scene's material: young_modulus, damping, density), the ",
                 "motion does not show in the features, or y* is the start"));
  }
}

}  // namespace

JointVector startJoints(const ExperimentSpec& e, const Vec3& x) {
  Pose target = Pose::Identity();
  target.linear() = Eigen::AngleAxisd(kPi, Vec3::UnitX()).matrix();
  target.translation() = x + e.robot.base_offset;
  JointVector seed;
  seed << 0.2, 0.3, 1.6, 0.0, 1.2, 0.0;
  const IkResult ik = solveInverseKinematics(armKinematics(e), target, seed);
  if (!ik.converged) {
    throw config::ConfigError(e.file, 0, "robot.base_offset",
                              describe("the TX-60 cannot reach the start position ",
                                       (x + e.robot.base_offset).transpose(),
                                       " m (base frame), IK error ", ik.position_error, " m"));
  }
  return ik.q;
}

VecX computeTarget(const ExperimentSpec& e, VecX* target_pixels) {
  const FeatureStack f = e.featureStack();
  const Rig rig = makeRig(e);
  std::unique_ptr<World> w = makeWorld(e);
  std::vector<Vec3> r;
  settleAtRest(*w, e);
  VecX s(2 * w->markerCount());
  w->markers(r);
  projectMarkers(rig, r, s);
  const VecX y0 = f.value(s);
  for (int i = 0; i < w->markerCount(); ++i) {
    if (!s.segment<2>(2 * i).allFinite()) {
      throw config::ConfigError(
          e.file, 0, e.plant == PlantKind::kBullet ? "camera" : "scene",
          describe("marker ", i, " is not in the camera's image at the start"));
    }
  }
  if (e.robot.arm == ArmKind::kTx60) startJoints(e, w->x());  // throws when out of reach
  // A given y* is checked against the start as a computed one is.
  const bool given = e.target.y_star.has_value();
  if (given) {
    if (target_pixels) target_pixels->resize(0);
    requireTargetChange(e, f, y0, *e.target.y_star, "target.y_star");
    return *e.target.y_star;
  }
  moveToTarget(*w, e);
  DS_REQUIRE(w->healthy(), e.file, "the plant became unstable while its target was computed");
  w->markers(r);
  projectMarkers(rig, r, s);
  DS_REQUIRE(s.allFinite(), e.file + ": target",
             "a marker leaves the image at the target: choose a smaller displacement");
  if (target_pixels) *target_pixels = s;
  const VecX y_star = f.value(s);
  requireTargetChange(e, f, y0, y_star,
                      e.target.scene_target ? "target.scene_target" : "target.displacement");
  return y_star;
}

const std::vector<std::string>& runOutputNames() {
  static const std::vector<std::string> names = {"summary.json",
                                                 "trace.csv",
                                                 "run.lcmlog",
                                                 "video.avi",
                                                 "experiment.yaml",
                                                 "plots.txt",
                                                 "summary.md",
                                                 "summary.csv",
                                                 "error.png",
                                                 "error_norm.png",
                                                 "image_trajectory.png",
                                                 "ee_position.png",
                                                 "velocity.png",
                                                 "flow.png",
                                                 "error_norm_compare.png",
                                                 "flow_compare.png"};
  return names;
}

namespace {

void checkOneOutputDirectory(const std::string& dir, const std::vector<std::string>& keep,
                             std::vector<std::string>& earlier) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    throw std::invalid_argument(describe(dir, ": cannot create the output directory (",
                                         ec ? ec.message() : std::string("not a directory"), ")"));
  }
  for (const std::string& name : runOutputNames()) {
    const fs::path p = fs::path(dir) / name;
    const fs::file_status st = fs::symlink_status(p, ec);
    if (ec || st.type() == fs::file_type::not_found) continue;
    if (std::any_of(keep.begin(), keep.end(),
                    [&](const std::string& k) { return fs::equivalent(k, p, ec); })) {
      continue;
    }
    if (st.type() == fs::file_type::symlink) {
      throw std::invalid_argument(
          describe(p.string(), ": is a symlink; a run does not write through one"));
    }
    if (st.type() != fs::file_type::regular) {
      throw std::invalid_argument(describe(p.string(), ": exists and is not a regular file"));
    }
    std::ofstream probe(p, std::ios::app);  // opening to append changes nothing
    if (!probe) throw std::invalid_argument(describe(p.string(), ": cannot be written"));
    earlier.push_back(p.string());
  }
  const fs::path probe_path = fs::path(dir) / ".deformservo-write-test";
  {
    std::ofstream probe(probe_path);
    if (!probe) {
      throw std::invalid_argument(describe(dir, ": the output directory is not writable"));
    }
  }
  fs::remove(probe_path, ec);
}

}  // namespace

std::vector<std::string> checkOutputDirectory(const std::string& dir, const ExperimentSpec& spec,
                                              bool replace, const std::vector<std::string>& keep) {
  std::vector<std::string> earlier;
  checkOneOutputDirectory(dir, keep, earlier);
  for (const MemberSpec& m : spec.members)
    checkOneOutputDirectory(dir + "/" + m.name, keep, earlier);
  if (!earlier.empty() && !replace) {
    std::string names;
    for (const std::string& f : earlier)
      names += " " + fs::path(f).lexically_relative(dir).string();
    throw std::invalid_argument(describe(dir, ": holds the outputs of an earlier run (",
                                         names.substr(1),
                                         "); --force replaces them, or give another --out"));
  }
  for (const std::string& f : earlier) fs::remove(f);  // only once every directory passed
  return earlier;
}

ProgressMeter::ProgressMeter(const ProgressCallback& callback, const std::string& experiment,
                             double duration, double small_val, double servo_start)
    : callback_(callback),
      experiment_(experiment),
      duration_(duration),
      small_val_(small_val),
      servo_start_(servo_start) {}

void ProgressMeter::report(const char* phase, double t, double err, long ticks) {
  if (!callback_) return;
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0_).count();
  // No ticks yet (the target phase): nothing to measure; a new count restarts the windows.
  if (ticks > 0 && (window_.wall < 0 || ticks < window_.ticks)) window_ = previous_ = {wall, ticks};
  if (ticks > 0 && wall - window_.wall >= 0.2) {
    previous_ = window_;
    window_ = {wall, ticks};
  }
  const Anchor& from = previous_.wall < window_.wall ? previous_ : window_;
  const double rate = ticks > 0 && wall > from.wall && ticks > from.ticks
                          ? static_cast<double>(ticks - from.ticks) / (wall - from.wall)
                          : 0.0;
  const double total = (std::isfinite(servo_start_) ? servo_start_ : t) + duration_;
  callback_({experiment_, phase, t, total, err, rate, small_val_, servo_start_});
}

std::vector<RunOutcome> runComparison(const ExperimentSpec& e, const RunOptions& o,
                                      std::vector<std::string>* files, const MemberRunner& run) {
  DS_REQUIRE(e.isComparison(), "runComparison", "the experiment has no compare section");
  DS_REQUIRE(static_cast<bool>(run), "runComparison", "needs a member runner");
  fs::create_directories(o.out_dir);
  std::vector<RunOutcome> outs;
  std::vector<RunSummary> summaries;
  std::vector<std::string> dirs;
  for (const MemberSpec& m : e.members) {
    const ExperimentSpec member = loadMember(e, m);
    RunOptions mo = o;
    mo.out_dir = o.out_dir + "/" + m.name;
    outs.push_back(run(member, mo));
    summaries.push_back(outs.back().summary);
    dirs.push_back(mo.out_dir);
  }
  saveSummaryTables(summaries, o.out_dir + "/summary");
  if (files) {
    files->push_back("summary.md");
    files->push_back("summary.csv");
  }
  if (e.outputs.plots && !o.python.empty() && !o.tools_dir.empty()) {
    std::vector<std::string> args = {o.tools_dir + "/plot_compare.py",
                                     "--by",
                                     e.compare_by,
                                     "--title",
                                     e.name,
                                     "--out",
                                     o.out_dir};
    args.insert(args.end(), dirs.begin(), dirs.end());
    if (!runChild(o.python, args, {o.out_dir + "/plots.txt"})) {
      outs.front().notes.push_back("tools/plot_compare.py failed; see " + o.out_dir + "/plots.txt");
    } else if (files) {
      for (const auto& entry : fs::directory_iterator(o.out_dir)) {
        if (entry.path().extension() == ".png") files->push_back(entry.path().filename().string());
      }
    }
  }
  return outs;
}

}  // namespace deformservo::runner
