#include <CLI/CLI.hpp>
#include <cmath>
#include <initializer_list>
#include <stdexcept>

#include <deformservo/core/check.hpp>
#include <deformservo/estimation/registry.hpp>
#include <deformservo/system/config.hpp>
#include <deformservo/transport/bus.hpp>
#include <deformservo/transport/translation.hpp>

namespace deformservo {

namespace {

bool oneOf(const std::string& v, std::initializer_list<const char*> values) {
  for (const char* s : values)
    if (v == s) return true;
  return false;
}

std::string number(double d) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", d);
  return buf;
}

}  // namespace

const char* toString(TimingMode mode) {
  return mode == TimingMode::kLockstep ? "lockstep" : "realtime";
}

void SystemConfig::validate() const {
  DS_REQUIRE(oneOf(scene, {"beam", "foam", "point"}), "SystemConfig.scene",
             describe("expected beam, foam or point, got '", scene, "'"));
  DS_REQUIRE(oneOf(law, {"dynamic", "static"}), "SystemConfig.law",
             describe("expected dynamic or static, got '", law, "'"));
  DS_REQUIRE(
      [&] {
        for (const EstimatorEntry& e : estimatorRegistry())
          if (e.name == estimator) return true;
        return false;
      }(),
      "SystemConfig.estimator", describe("expected ", estimatorNames(), ", got '", estimator, "'"));
  DS_REQUIRE(oneOf(tracker, {"ideal", "klt"}), "SystemConfig.tracker",
             describe("expected ideal or klt, got '", tracker, "'"));
  DS_REQUIRE(std::isfinite(period) && period > 0 && period <= 1.0, "SystemConfig.period",
             describe("expected 0 < period <= 1 s, got ", period));
  DS_REQUIRE(std::isfinite(duration) && duration > 0, "SystemConfig.duration",
             describe("expected a positive duration (s), got ", duration));
  DS_REQUIRE(std::isfinite(camera_fps) && camera_fps >= 0, "SystemConfig.camera_fps",
             describe("expected >= 0 frames/s, got ", camera_fps));
  DS_REQUIRE(std::isfinite(pixel_noise) && pixel_noise >= 0, "SystemConfig.pixel_noise",
             describe("expected >= 0 px, got ", pixel_noise));
  DS_REQUIRE(stale_ticks >= 1, "SystemConfig.stale_ticks",
             describe("expected >= 1, got ", stale_ticks));
  DS_REQUIRE(hold_ticks >= 1, "SystemConfig.hold_ticks",
             describe("expected >= 1, got ", hold_ticks));
  DS_REQUIRE(command_timeout_ms >= 1, "SystemConfig.command_timeout_ms",
             describe("expected >= 1 ms, got ", command_timeout_ms));
  DS_REQUIRE(lcm_url.empty() || lcmUrlError(lcm_url, false).empty(), "SystemConfig.lcm_url",
             lcmUrlError(lcm_url, false));
  DS_REQUIRE(log_images.every >= 1, "SystemConfig.log_images.every",
             describe("expected >= 1 (one frame in every N), got ", log_images.every));
}

void addSystemFlags(CLI::App& app, SystemConfig* c) {
  // Strings stay strings (validate() names the field); the enums and 0|1 are checked here.
  const auto member = [](std::initializer_list<const char*> values) {
    return CLI::IsMember(std::vector<std::string>(values.begin(), values.end()));
  };
  app.add_option("--scene", c->scene, "analytic scene")->check(member({"beam", "foam", "point"}));
  app.add_option("--law", c->law, "control law (eqs 34-36 or eq 73)")
      ->check(member({"dynamic", "static"}));
  std::vector<std::string> estimators;
  for (const EstimatorEntry& e : estimatorRegistry()) estimators.push_back(e.name);
  app.add_option("--estimator", c->estimator, "deformation Jacobian estimator")
      ->check(CLI::IsMember(estimators));
  app.add_option("--tracker", c->tracker, "ideal (truth pixels) or klt (rendered images)")
      ->check(member({"ideal", "klt"}));
  app.add_option_function<std::string>(
         "--arm",
         [c](const std::string& v) { c->arm = v == "tx60" ? ArmKind::kTx60 : ArmKind::kIdeal; },
         "tx60 (joint velocities) or ideal (x integrates v; 'kinematic' is the same)")
      ->check(member({"tx60", "ideal", "kinematic"}));
  app.add_option_function<std::string>(
         "--mode",
         [c](const std::string& v) {
           c->mode = v == "lockstep" ? TimingMode::kLockstep : TimingMode::kRealtime;
         },
         "lockstep or realtime")
      ->check(member({"lockstep", "realtime"}));
  app.add_option("--period", c->period, "s, control tick");
  app.add_option("--duration", c->duration, "s, longest servo phase");
  app.add_option("--camera-fps", c->camera_fps, "camera frames/s (0: one per tick)");
  app.add_option("--pixel-noise", c->pixel_noise, "px, ideal tracker noise");
  app.add_option("--seed", c->seed, "seed of the tracker noise");
  app.add_option("--stale-ticks", c->stale_ticks,
                 "command: zero velocity after this many stale ticks");
  app.add_option("--hold-ticks", c->hold_ticks,
                 "sim: hold the arm after this many ticks without command");
  app.add_option("--command-timeout-ms", c->command_timeout_ms,
                 "lockstep: ms the sim waits for a tick's command");
  app.add_option_function<std::string>(
         "--stop-on-convergence", [c](const std::string& v) { c->stop_on_convergence = v == "1"; },
         "0|1: stop at ||dy|| < small_val")
      ->check(member({"0", "1"}));
  app.add_option("--lcm-url", c->lcm_url, "LCM URL (default: udpm on 239.255.76.67:7667)");
  app.add_option("--log", c->log_path, "LCM log of every channel");
  app.add_option_function<std::string>(
         "--log-images", [c](const std::string& v) { parseImageLog(v, &c->log_images); },
         "camera frames in the log: jpeg, png (lossless), raw or none")
      ->check(member({"jpeg", "png", "raw", "none"}));
  app.add_option("--log-image-every", c->log_images.every, "log one camera frame in every N");
  app.add_option("--run-id", c->run_id,
                 "the run's id in every header (default: the launcher picks one; 0 by hand)");
}

void parseSystemFlags(const std::vector<std::string>& args, SystemConfig* c) {
  CLI::App app("system flags");
  addSystemFlags(app, c);
  std::vector<std::string> reversed(args.rbegin(), args.rend());  // CLI11 takes them reversed
  try {
    app.parse(std::move(reversed));
  } catch (const CLI::ParseError& e) {
    throw std::invalid_argument(e.what());
  }
  c->validate();
}

std::vector<std::string> toFlags(const SystemConfig& c) {
  std::vector<std::string> f = {"--scene",
                                c.scene,
                                "--law",
                                c.law,
                                "--estimator",
                                c.estimator,
                                "--tracker",
                                c.tracker,
                                "--arm",
                                toString(c.arm),
                                "--mode",
                                toString(c.mode),
                                "--period",
                                number(c.period),
                                "--duration",
                                number(c.duration),
                                "--camera-fps",
                                number(c.camera_fps),
                                "--pixel-noise",
                                number(c.pixel_noise),
                                "--seed",
                                std::to_string(c.seed),
                                "--stale-ticks",
                                std::to_string(c.stale_ticks),
                                "--hold-ticks",
                                std::to_string(c.hold_ticks),
                                "--command-timeout-ms",
                                std::to_string(c.command_timeout_ms),
                                "--stop-on-convergence",
                                c.stop_on_convergence ? "1" : "0",
                                "--log-images",
                                imageLogName(c.log_images),
                                "--log-image-every",
                                std::to_string(c.log_images.every)};
  if (!c.lcm_url.empty()) {
    f.push_back("--lcm-url");
    f.push_back(c.lcm_url);
  }
  if (c.run_id != 0) {
    f.push_back("--run-id");
    f.push_back(std::to_string(c.run_id));
  }
  return f;
}

}  // namespace deformservo
