// deformservo: runs servo experiments.
//   deformservo run [EXPERIMENT.yaml] [--out DIR] [--set KEY=VALUE]... [--multiprocess
//                   [--lcm-url URL]] [--mode lockstep|realtime] [--view] [--quiet] [--force]
//   deformservo report RUN.lcmlog [--experiment EXPERIMENT.yaml] [--set KEY=VALUE]... [--out DIR]
//                      [--force] [--quiet]
//   deformservo check EXPERIMENT.yaml [--set KEY=VALUE]...
//   deformservo sweep SWEEP.yaml ...   (tools/sweep.py)
//   deformservo mesh-study EXPERIMENT.yaml [--levels 1,2,4] [--tolerance 0.05] [--json FILE]
//   deformservo twist-study EXPERIMENT.yaml [--targets N] [--points P] [--lever L] [--json FILE]
// Without a file, `run` runs config/default.yaml. Exit status: 0 when every run converged (or
// ran its course, for a feed-forward run) or the mesh study is within its tolerance, 1 when a
// run failed or the mesh is not converged, 2 on bad input.

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <memory>
#include <string>
#include <unistd.h>
#include <vector>

#include <deformservo/config/yaml.hpp>
#include <deformservo/runner/child_process.hpp>
#include <deformservo/runner/mesh_study.hpp>
#include <deformservo/runner/runner.hpp>
#include <deformservo/runner/twist_study.hpp>
#include <deformservo/system/experiment.hpp>
#include <deformservo/system/run.hpp>
#include <deformservo/transport/bus.hpp>
#include <deformservo/view/live_view.hpp>

#include "command_line.hpp"
#include "multiprocess.hpp"
#include "progress.hpp"
#include "signals.hpp"

namespace {

namespace fs = std::filesystem;
using namespace deformservo;
using namespace deformservo::runner;

using apps::kExitBadInput;
using apps::kExitFailed;
using apps::ProgressPrinter;

/// A malformed command line found after parsing (exit 2, with a hint).
class UsageError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

struct Options {
  std::string command;
  std::string file;
  std::string out;
  std::vector<std::string> overrides;
  bool multiprocess = false;
  std::string lcm_url;
  std::string mode = "lockstep";  ///< run: realtime runs the processes on the wall clock
  std::string experiment;         ///< report: the run's experiment (default: beside the log)
  bool quiet = false;
  bool force = false;           ///< run: replace an earlier run's outputs in --out
  bool view = false;            ///< run: a live view (X display)
  std::string view_screenshot;  ///< run --view: the windows as PNG files at the end
  MeshStudyOptions study;
  TwistStudyOptions twist;
  bool twist_threshold_given = false;
  double tolerance = 0.05;
  std::string json;
};

/// ../share/deformservo/<what> of an installed binary, else the source tree's.
std::string dataDir(const char* what, const char* source_dir) {
  const fs::path installed = fs::path(executableDir()) / ".." / "share" / "deformservo" / what;
  if (fs::exists(installed)) return fs::weakly_canonical(installed).string();
  return source_dir;
}

/// The Python that runs tools/ (plots, the sweep): $DEFORMSERVO_PYTHON, else the build's.
std::string toolsPython() {
  const char* env = std::getenv("DEFORMSERVO_PYTHON");
  return env ? env : DEFORMSERVO_DEFAULT_PYTHON;
}

/// `deformservo sweep ...` is tools/sweep.py (Python: the distributed engine, the statistics and
/// the plots live there), given this binary to run each experiment with.
int sweep(const std::vector<std::string>& rest) {
  const std::string python = toolsPython();
  const std::string script = dataDir("tools", DEFORMSERVO_SOURCE_TOOLS_DIR) + "/sweep.py";
  const std::string self = executableDir() + "/deformservo";
  std::vector<std::string> args = {python, script, "--deformservo", self};
  args.insert(args.end(), rest.begin(), rest.end());
  std::vector<char*> cargs;
  for (std::string& a : args) cargs.push_back(a.data());
  cargs.push_back(nullptr);
  std::fflush(stdout);
  execvp(python.c_str(), cargs.data());
  std::fprintf(stderr, "deformservo sweep: cannot run %s %s: %s\n", python.c_str(), script.c_str(),
               std::strerror(errno));
  return kExitBadInput;
}

/// The default experiment when `run` names none; the checks CLI11 cannot express.
void finish(Options& o) {
  if (o.command == "report") {
    const fs::path dir = fs::path(o.file).parent_path();
    if (o.experiment.empty()) {
      o.experiment = (dir / "experiment.yaml").string();
      if (!fs::exists(o.experiment)) {
        throw UsageError(o.file +
                         ": no experiment.yaml beside the log; name the run's "
                         "experiment with --experiment");
      }
    }
    if (o.out.empty()) o.out = dir.empty() ? "." : dir.string();
    return;
  }
  if (o.mode == "realtime") o.multiprocess = true;  // real time is the processes' mode
  if (!o.view_screenshot.empty()) o.view = true;
  if (o.view && !view::LiveView::available()) {
    throw UsageError(
        "--view needs an X display and $DISPLAY is not set (headless: xvfb-run "
        "deformservo run ... --view)");
  }
  if (!o.lcm_url.empty() && !o.multiprocess) {
    throw UsageError("--lcm-url requires --multiprocess (or --mode realtime)");
  }
  if (const std::string why = lcmUrlError(o.lcm_url, true); !o.lcm_url.empty() && !why.empty()) {
    throw UsageError("--lcm-url: " + why);
  }
  if (o.file.empty()) o.file = dataDir("config", DEFORMSERVO_SOURCE_CONFIG_DIR) + "/default.yaml";
}

/// "-" for none, else %.4g (or %.2f with fixed).
std::string fmt(const std::optional<double>& v, bool fixed = false) {
  if (!v || !std::isfinite(*v)) return "-";
  char b[32];
  if (fixed) {
    std::snprintf(b, sizeof b, "%.2f", *v);
  } else {
    std::snprintf(b, sizeof b, "%.4g", *v);
  }
  return b;
}

void printTable(const std::vector<RunOutcome>& outs) {
  std::printf("\n%-34s %-11s %-11s %-9s %9s %10s %10s %9s %9s %9s %8s\n", "experiment",
              "controller", "estimator", "converged", "settle s", "|dy(0)|", "|dy|", "flow rms",
              "J rel err", "max |v|", "wall s");
  for (const RunOutcome& o : outs) {
    const RunSummary& s = o.summary;
    std::printf("%-34s %-11s %-11s %-9s %9s %10.4g %10.4g %9s %9s %9.4f %8s\n",
                s.experiment.c_str(), s.controller.c_str(), s.estimator.c_str(),
                s.controller == "feedforward" ? "n/a" : (s.converged ? "yes" : "NO"),
                fmt(s.settle_time_s, true).c_str(), s.initial_error_norm, s.final_error_norm,
                fmt(s.flow_rms).c_str(), fmt(s.jacobian_rel_error).c_str(), s.max_ee_speed,
                fmt(s.wall_time_s, true).c_str());  // unknown (-) in a report
  }
}

/// `deformservo mesh-study`: the experiment's target on the refined meshes (runner/mesh_study).
int meshStudy(const Options& o) {
  const ExperimentSpec spec = loadExperiment(o.file, o.overrides);
  MeshStudyOptions so = o.study;
  so.oracle.settle_ticks = std::min(so.oracle.settle_ticks, so.oracle.max_settle_ticks);
  try {
    checkMeshStudy(spec, so);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  const MeshStudy study = runMeshStudy(spec, so, [&](const MeshLevel& L) {
    std::fprintf(stderr, "deformservo mesh-study: %d x %d x %d nodes done (%.2f ms per tick)\n",
                 L.nodes[0], L.nodes[1], L.nodes[2], L.plant_ms_per_tick);
  });
  std::printf("%s", meshStudyMarkdown(study, o.tolerance).c_str());
  if (!o.json.empty()) saveTextFile(o.json, meshStudyJson(study, o.tolerance));
  for (const MeshChange& c : study.changes) {
    if (!(c.worst() <= o.tolerance)) return kExitFailed;
  }
  return 0;
}

/// `deformservo twist-study`: the oracle's rank with and without tool rotations along paths to
/// random targets (runner/twist_study).
int twistStudy(const Options& o) {
  const ExperimentSpec spec = loadExperiment(o.file, o.overrides);
  TwistStudyOptions to = o.twist;
  if (!o.twist_threshold_given) to.threshold = spec.controller.pinv.singular_threshold;
  try {
    checkTwistStudy(spec, to);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  const TwistStudy study = runTwistStudy(spec, to);
  std::printf("%s", twistStudyMarkdown(study).c_str());
  if (!o.json.empty()) saveTextFile(o.json, twistStudyJson(study));
  return 0;
}

/// The run options every command shares: the directory and the plotting tools.
RunOptions runOptions(const Options& o, const std::string& dir) {
  RunOptions ro;
  ro.out_dir = dir;
  ro.python = toolsPython();
  ro.tools_dir = dataDir("tools", DEFORMSERVO_SOURCE_TOOLS_DIR);
  ro.lcm_url = o.lcm_url;
  return ro;
}

/// Decided before anything runs, one behaviour for every unwritable destination
/// (checkOutputDirectory); `keep`: the inputs of a report, never removed.
void prepareOutput(const Options& o, const ExperimentSpec& spec, const std::string& dir,
                   const std::vector<std::string>& keep, bool replace) {
  try {
    const std::vector<std::string> removed = checkOutputDirectory(dir, spec, replace, keep);
    if (!removed.empty() && !o.quiet) {
      std::printf("deformservo: replacing the %zu output files of an earlier run in %s/\n",
                  removed.size(), dir.c_str());
    }
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--out: ") + e.what());
  }
}

/// The table, the files, the notes and the verdict of the runs; the exit status.
int conclude(const Options& o, const std::string& dir, const std::vector<RunOutcome>& outs,
             const std::vector<std::string>& files) {
  if (!o.quiet) {
    printTable(outs);
    std::printf("\nresults in %s/:", dir.c_str());
    for (const std::string& f : files) std::printf(" %s", f.c_str());
    for (const RunOutcome& r : outs) {
      const std::string rel = r.dir == dir ? "" : r.dir.substr(dir.size() + 1) + "/";
      std::printf("\n  %s{", rel.c_str());
      for (std::size_t i = 0; i < r.files.size(); ++i) {
        std::printf("%s%s", i ? ", " : "", r.files[i].c_str());
      }
      std::printf("}");
    }
    std::printf("\n");
  }
  bool ok = true;
  for (const RunOutcome& r : outs) {
    for (const std::string& n : r.notes)
      std::fprintf(stderr, "deformservo: %s: %s\n", r.summary.experiment.c_str(), n.c_str());
    if (!r.ok) {  // said even with --quiet: the exit status alone does not say which or why
      const RunSummary& s = r.summary;
      std::fprintf(stderr,
                   "deformservo: %s: FAILED: |dy| = %.4g at the end (threshold %.4g) after %.2f s "
                   "of servo\n",
                   s.experiment.c_str(), s.final_error_norm, s.threshold,
                   static_cast<double>(s.ticks) * s.dt);
    }
    ok = ok && r.ok;
  }
  return ok ? 0 : kExitFailed;
}

int report(const Options& o);

int run(const Options& o) {
  if (o.command == "mesh-study") return meshStudy(o);
  if (o.command == "twist-study") return twistStudy(o);
  if (o.command == "report") return report(o);
  const ExperimentSpec spec = loadExperiment(o.file, o.overrides);
  if (o.multiprocess) {
    requireComponentLaw(spec);
    for (const MemberSpec& m : spec.members) requireComponentLaw(loadMember(spec, m));
  }
  if (o.command == "check") {
    // Everything the run decides before its first tick: the plant at rest, the markers in
    // the image, the arm's start, the target and how much it changes the features.
    if (spec.isComparison()) {
      for (const MemberSpec& m : spec.members) computeTarget(loadMember(spec, m));
    } else {
      computeTarget(spec);
    }
    std::printf(
        "%s: experiment %s, %s plant on scene %s, %zu feature(s) (h = %d), law %s, "
        "estimator %s%s\n",
        o.file.c_str(), spec.name.c_str(), toString(spec.plant), spec.scene_file.c_str(),
        spec.features.size(), spec.featureDimension(), toString(spec.controller.law),
        spec.estimator.type.c_str(),
        spec.isComparison()
            ? (", comparison of " + std::to_string(spec.members.size()) + " members").c_str()
            : "");
    return 0;
  }
  RunOptions ro = runOptions(o, o.out.empty() ? "results/" + spec.name : o.out);
  // The default directory is ours: an earlier run's outputs there are replaced. A directory
  // the user named is reused only with --force.
  prepareOutput(o, spec, ro.out_dir, {}, o.force || o.out.empty());
  ro.realtime = o.mode == "realtime";
  // Ctrl-C or SIGTERM stops any run cleanly: the processes first, the logs closed whole.
  const apps::StopSignals signals;
  ro.stop = &apps::g_stop;
  ProgressPrinter printer(o.quiet);
  ro.progress = [&](const Progress& p) { printer(p); };
  // The view opens with the first tick, at the camera's size; a comparison's members share it.
  std::unique_ptr<view::LiveView> live;
  if (o.view) {
    ro.live = [&](const runner::LiveTick& t) {
      if (!live) live = std::make_unique<view::LiveView>(t.width, t.height, spec.name);
      live->show(t);
    };
  }
  if (!o.quiet) {
    // A comparison's members differ in law or estimator: name what they compare.
    const std::string methods = spec.isComparison()
                                    ? "comparison of " + std::to_string(spec.members.size()) +
                                          " members by " + spec.compare_by
                                    : std::string("law ") + toString(spec.controller.law) +
                                          ", estimator " + spec.estimator.type;
    std::printf("deformservo: %s (%s)\n  %s plant, scene %s, %s, %s\n", spec.name.c_str(),
                o.file.c_str(), toString(spec.plant), spec.scene.name.c_str(), methods.c_str(),
                !o.multiprocess ? "embedded"
                : ro.realtime   ? "four processes over LCM udpm, real time"
                                : "four processes over LCM udpm, lockstep");
    std::fflush(stdout);
  }
  std::vector<RunOutcome> outs;
  std::vector<std::string> files;
  if (o.multiprocess && spec.isComparison()) {
    const std::string bin = executableDir();
    outs = runComparison(spec, ro, &files, [&](const ExperimentSpec& m, const RunOptions& mo) {
      return runMemberMultiprocess(m, mo, bin);
    });
  } else if (o.multiprocess) {
    outs.push_back(runMultiprocess(spec, ro, executableDir()));
  } else if (spec.isComparison()) {
    outs = runComparison(spec, ro, &files, runExperiment);
  } else {
    outs.push_back(runExperiment(spec, ro));
  }
  if (!spec.isComparison()) {
    // The run alone, reproducible with `deformservo run DIR/experiment.yaml`.
    writeExperimentFile(o.file, o.overrides, spec.name, ro.out_dir + "/experiment.yaml");
    outs.front().files.push_back("experiment.yaml");
  }
  printer.finish();
  if (live && !o.view_screenshot.empty()) live->screenshot(o.view_screenshot);
  const int code = conclude(o, ro.out_dir, outs, files);
  // A signal after the last tick (the video, the plots) still means: stopped.
  if (apps::g_stop != 0) throw Interrupted(describe("stopped by ", strsignal(apps::g_stop)));
  return code;
}

/// `deformservo report`: a run's outputs from its LCM log, as the run would have written them.
int report(const Options& o) {
  const ExperimentSpec spec = loadExperiment(o.experiment, o.overrides);
  if (spec.isComparison()) {
    throw UsageError(o.experiment +
                     ": is a comparison, and a log holds one run: give the "
                     "member's experiment.yaml (in the member's directory)");
  }
  requireComponentLaw(spec);
  prepareOutput(o, spec, o.out, {o.file, o.experiment}, o.force);
  const RunOptions ro = runOptions(o, o.out);
  std::vector<RunOutcome> outs{reportFromLog(o.file, spec, ro)};
  // The experiment beside the outputs, with the overrides applied (in place: through a
  // temporary file, as the source may be that file).
  const fs::path copy = fs::path(o.out) / "experiment.yaml";
  std::error_code ec;
  const bool same = fs::equivalent(copy, o.experiment, ec);
  if (!same || !o.overrides.empty()) {
    const fs::path tmp = copy.string() + ".tmp";
    writeExperimentFile(o.experiment, o.overrides, spec.name, tmp.string());
    fs::rename(tmp, copy);
    outs.front().files.push_back("experiment.yaml");
  }
  return conclude(o, o.out, outs, {});
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("Runs servo experiments: deformation servoing of elastic objects.", "deformservo");
  apps::addVersion(app);
  app.require_subcommand(1);
  Options o;
  CLI::App* run_cmd = app.add_subcommand("run", "runs an experiment and writes its results to DIR");
  run_cmd->add_option("experiment", o.file, "EXPERIMENT.yaml (default: config/default.yaml)");
  run_cmd->add_option("--out", o.out, "the output directory (default: results/<experiment>)");
  run_cmd
      ->add_option("--set", o.overrides,
                   "KEY=VALUE: overrides a key by its dotted path, e.g. controller.Ky=5")
      ->allow_extra_args(false);
  run_cmd->add_flag(
      "--multiprocess", o.multiprocess,
      "runs the four LCM processes (udpm, lockstep) instead of one process (a comparison "
      "runs its members one after the other)");
  run_cmd->add_option("--lcm-url", o.lcm_url,
                      "the processes' LCM URL (default: a udpm port of the run's own)");
  run_cmd->add_flag("--quiet", o.quiet, "no progress, table or file list");
  run_cmd->add_flag("--force", o.force,
                    "replace the outputs of an earlier run in --out (the default directory "
                    "results/<experiment> is always replaced)");
  run_cmd->add_flag("--view", o.view,
                    "a live view: the camera image with the tracked and target markers, and "
                    "||dy|| as it goes (ViSP's X display; needs $DISPLAY)");
  run_cmd->add_option("--view-screenshot", o.view_screenshot,
                      "with the view: writes STEM.png and STEM_plot.png of its windows at the end");
  run_cmd
      ->add_option("--mode", o.mode,
                   "lockstep (the sim waits for each command) or realtime (the processes on "
                   "the wall clock; implies --multiprocess)")
      ->check(CLI::IsMember({"lockstep", "realtime"}))
      ->capture_default_str();
  CLI::App* report_cmd = app.add_subcommand(
      "report",
      "writes a run's summary.json, trace.csv, plots and video from its LCM log (embedded, "
      "multi-process or real-time)");
  report_cmd->add_option("log", o.file, "RUN.lcmlog")->required()->check(CLI::ExistingFile);
  report_cmd->add_option("--experiment", o.experiment,
                         "the run's EXPERIMENT.yaml (default: experiment.yaml beside the log)");
  report_cmd->add_option("--set", o.overrides, "KEY=VALUE: overrides a key by its dotted path")
      ->allow_extra_args(false);
  report_cmd->add_option("--out", o.out, "the output directory (default: the log's)");
  report_cmd->add_flag("--force", o.force, "replace the outputs of an earlier run in --out");
  report_cmd->add_flag("--quiet", o.quiet, "no table or file list");
  CLI::App* check_cmd =
      app.add_subcommand("check", "validates an experiment file and prints what it would run");
  check_cmd->add_option("experiment", o.file, "EXPERIMENT.yaml")->required();
  check_cmd->add_option("--set", o.overrides, "KEY=VALUE: overrides a key by its dotted path")
      ->allow_extra_args(false);
  // Everything after `sweep` is tools/sweep.py's, --help included.
  CLI::App* sweep_cmd =
      app.add_subcommand("sweep",
                         "runs an experiment over sampled targets, cameras, materials, ... "
                         "(docs/sweeps.md; deformservo sweep --help)");
  sweep_cmd->set_help_flag();
  CLI::App* study_cmd = app.add_subcommand(
      "mesh-study",
      "computes an experiment's target on refined meshes and prints how much the markers, the "
      "features and the oracle Jacobian change (docs/scenes.md)");
  study_cmd->add_option("experiment", o.file, "EXPERIMENT.yaml (plant: bullet)")->required();
  study_cmd->add_option("--set", o.overrides, "KEY=VALUE: overrides a key by its dotted path")
      ->allow_extra_args(false);
  study_cmd
      ->add_option("--levels", o.study.refinements,
                   "increasing refinements r: cells of h / r, nodes r (n - 1) + 1 per axis")
      ->delimiter(',')
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  study_cmd
      ->add_option("--tolerance", o.tolerance,
                   "largest relative change on refinement that counts as converged")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  study_cmd
      ->add_option("--oracle-max-settle", o.study.oracle.max_settle_ticks,
                   "the most plant ticks the oracle holds a displaced state for its markers to "
                   "settle")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  study_cmd->add_option("--json", o.json, "also writes every level's values to FILE");
  CLI::App* twist_cmd = app.add_subcommand(
      "twist-study",
      "compares the oracle deformation Jacobian's rank with the tool translating and with it "
      "turning too, along paths to random targets (docs/scenes.md)");
  twist_cmd->add_option("experiment", o.file, "EXPERIMENT.yaml (plant: bullet)")->required();
  twist_cmd->add_option("--set", o.overrides, "KEY=VALUE: overrides a key by its dotted path")
      ->allow_extra_args(false);
  twist_cmd->add_option("--targets", o.twist.targets, "random reachable targets")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  twist_cmd->add_option("--points", o.twist.points, "samples along each straight path")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  twist_cmd->add_option("--min-norm", o.twist.min_norm, "m, the shortest tool displacement")
      ->capture_default_str();
  twist_cmd->add_option("--max-norm", o.twist.max_norm, "m, the longest tool displacement")
      ->capture_default_str();
  twist_cmd
      ->add_option("--lever", o.twist.lever,
                   "m/rad: a tool rotation of 1 rad weighs as this much translation")
      ->capture_default_str();
  twist_cmd->add_option("--seed", o.twist.seed, "of the targets")->capture_default_str();
  twist_cmd
      ->add_option("--threshold", o.twist.threshold,
                   "sigma_min / sigma_max below which J counts as rank-deficient (default: the "
                   "experiment's controller.pinv.singular_threshold)")
      ->each([&](const std::string&) { o.twist_threshold_given = true; });
  twist_cmd->add_option("--json", o.json, "also writes every sample to FILE");
  sweep_cmd->prefix_command();
  if (const std::optional<int> code = apps::parseCommandLine(app, argc, argv)) return *code;
  if (sweep_cmd->parsed()) return sweep(sweep_cmd->remaining());
  o.command = run_cmd->parsed()      ? "run"
              : report_cmd->parsed() ? "report"
              : study_cmd->parsed()  ? "mesh-study"
              : twist_cmd->parsed()  ? "twist-study"
                                     : "check";
  try {
    finish(o);
    return run(o);
  } catch (const config::ConfigError& e) {
    std::fprintf(stderr, "deformservo: %s\n", e.what());
    return kExitBadInput;
  } catch (const Interrupted& e) {
    std::fprintf(stderr, "\ndeformservo: %s\n", e.what());
    return 130;
  } catch (const UsageError& e) {
    std::fprintf(stderr, "deformservo: %s\nRun with --help for more information.\n", e.what());
    return kExitBadInput;
  } catch (const std::invalid_argument& e) {  // bad input found late (a URL, a log's sizes)
    std::fprintf(stderr, "deformservo: %s\n", e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {  // the input was valid: the run failed
    std::fprintf(stderr, "deformservo: run failed: %s\n", e.what());
    return kExitFailed;
  }
}
