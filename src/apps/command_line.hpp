#pragma once
// Every program's command line, on CLI11: --help and --version everywhere, the system flags
// (addSystemFlags), --experiment FILE [--set KEY=VALUE]... for the processes, and one exit
// code for bad input (2, the error naming the flag or file:line:key on stderr).

#include <CLI/CLI.hpp>
#include <cstdio>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <deformservo/config/yaml.hpp>
#include <deformservo/core/check.hpp>
#include <deformservo/system/config.hpp>
#include <deformservo/system/experiment.hpp>

namespace deformservo::apps {

constexpr int kExitFailed = 1;
constexpr int kExitBadInput = 2;

/// A CLI11 app named `program` with --version ("<program> <version>").
inline void addVersion(CLI::App& app) {
  app.set_version_flag("--version", app.get_name() + " " DEFORMSERVO_VERSION);
}

/// Parses argv into app. Returns the exit code when the program must stop now: 0 after --help
/// or --version (printed on stdout), kExitBadInput after a bad command line (the error and a
/// hint on stderr); nullopt to go on.
inline std::optional<int> parseCommandLine(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
    return std::nullopt;
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == static_cast<int>(CLI::ExitCodes::Success)) return app.exit(e);
    std::fprintf(stderr, "%s: %s\nRun with --help for more information.\n", app.get_name().c_str(),
                 e.what());
    return kExitBadInput;
  }
}

/// Runs body(); prints an error naming the program and returns kExitBadInput (bad input:
/// std::invalid_argument, which config::ConfigError is) or kExitFailed.
template <typename Body>
int guarded(const std::string& name, Body&& body) {
  try {
    return body();
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "%s: %s\n", name.c_str(), e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", name.c_str(), e.what());
    return kExitFailed;
  }
}

/// What a process runs with: the system flags, optionally an experiment.
struct ProcessArgs {
  /// With an experiment: the flags given, then the experiment's period, duration, law,
  /// estimator, tracker, arm and seed (systemConfigFor). Mode, URL, stale and hold ticks and
  /// timeouts are the flags'.
  SystemConfig config;
  std::optional<runner::ExperimentSpec> experiment;
  /// --experiment FILE and its --set KEY=VALUE flags, as given (for the launcher to forward).
  std::vector<std::string> experiment_flags;
};

/// The command line of a program on the system flags: `app` for the program's own flags,
/// then run() parses, validates and calls the program's body.
class ProcessCommandLine {
 public:
  /// with_experiment: accept --experiment FILE [--set KEY=VALUE]... (the four processes and
  /// the launcher).
  ProcessCommandLine(std::string program, std::string description, bool with_experiment = true)
      : app(std::move(description), std::move(program)) {
    addVersion(app);
    addSystemFlags(app, &args_.config);
    if (with_experiment) {
      app.add_option("--experiment", file_,
                     "experiment file (its period, duration, law, estimator, tracker, arm, seed)");
      app.add_option("--set", sets_, "KEY=VALUE: overrides a key of the experiment")
          ->allow_extra_args(false)
          ->needs("--experiment");
    }
  }

  CLI::App app;

  /// Parses argc/argv, loads the experiment and returns body(args) (guarded), or the exit
  /// code of --help, --version or bad input.
  template <typename Body>
  int run(int argc, char** argv, Body&& body) {
    if (const std::optional<int> code = parseCommandLine(app, argc, argv)) return *code;
    return guarded(app.get_name(), [&]() {
      args_.config.validate();
      if (!file_.empty()) {
        args_.experiment = runner::loadExperiment(file_, sets_);
        DS_REQUIRE(!args_.experiment->isComparison(), file_,
                   "a comparison runs embedded; give the processes one of its members");
        args_.config = systemConfigFor(*args_.experiment, args_.config);
        args_.experiment_flags = {"--experiment", file_};
        for (const std::string& s : sets_) {
          args_.experiment_flags.push_back("--set");
          args_.experiment_flags.push_back(s);
        }
      }
      return body(static_cast<const ProcessArgs&>(args_));
    });
  }

 private:
  ProcessArgs args_;
  std::string file_;
  std::vector<std::string> sets_;
};

}  // namespace deformservo::apps
