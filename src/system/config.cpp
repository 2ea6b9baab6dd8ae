#include <cmath>
#include <stdexcept>

#include <deformservo/core/check.hpp>
#include <deformservo/system/config.hpp>

namespace deformservo {

namespace {

bool oneOf(const std::string& v, std::initializer_list<const char*> values) {
  for (const char* s : values)
    if (v == s) return true;
  return false;
}

double toDouble(const std::string& flag, const std::string& v) {
  std::size_t used = 0;
  double d = 0.0;
  try {
    d = std::stod(v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  DS_REQUIRE(used == v.size() && !v.empty(), flag, describe("expected a number, got '", v, "'"));
  return d;
}

long toLong(const std::string& flag, const std::string& v) {
  std::size_t used = 0;
  long n = 0;
  try {
    n = std::stol(v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  DS_REQUIRE(used == v.size() && !v.empty(), flag, describe("expected an integer, got '", v, "'"));
  return n;
}

std::string number(double d) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", d);
  return buf;
}

}  // namespace

const char* toString(ArmMode mode) { return mode == ArmMode::kTx60 ? "tx60" : "kinematic"; }
const char* toString(TimingMode mode) {
  return mode == TimingMode::kLockstep ? "lockstep" : "realtime";
}

void SystemConfig::validate() const {
  DS_REQUIRE(oneOf(scene, {"beam", "foam", "point"}), "SystemConfig.scene",
             describe("expected beam, foam or point, got '", scene, "'"));
  DS_REQUIRE(oneOf(law, {"dynamic", "static"}), "SystemConfig.law",
             describe("expected dynamic or static, got '", law, "'"));
  DS_REQUIRE(oneOf(estimator, {"perspective", "broyden", "affine"}), "SystemConfig.estimator",
             describe("expected perspective, broyden or affine, got '", estimator, "'"));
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
}

void parseSystemFlags(const std::vector<std::string>& args, SystemConfig* c,
                      std::vector<std::string>* rest, const std::vector<std::string>& extra) {
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& f = args[i];
    DS_REQUIRE(i + 1 < args.size(), f, "needs a value");
    const std::string& v = args[++i];
    if (f == "--scene") {
      c->scene = v;
    } else if (f == "--law") {
      c->law = v;
    } else if (f == "--estimator") {
      c->estimator = v;
    } else if (f == "--tracker") {
      c->tracker = v;
    } else if (f == "--arm") {
      DS_REQUIRE(oneOf(v, {"tx60", "kinematic"}), f,
                 describe("expected tx60 or kinematic, got '", v, "'"));
      c->arm = v == "tx60" ? ArmMode::kTx60 : ArmMode::kKinematic;
    } else if (f == "--mode") {
      DS_REQUIRE(oneOf(v, {"lockstep", "realtime"}), f,
                 describe("expected lockstep or realtime, got '", v, "'"));
      c->mode = v == "lockstep" ? TimingMode::kLockstep : TimingMode::kRealtime;
    } else if (f == "--period") {
      c->period = toDouble(f, v);
    } else if (f == "--duration") {
      c->duration = toDouble(f, v);
    } else if (f == "--camera-fps") {
      c->camera_fps = toDouble(f, v);
    } else if (f == "--pixel-noise") {
      c->pixel_noise = toDouble(f, v);
    } else if (f == "--seed") {
      const long n = toLong(f, v);
      DS_REQUIRE(n >= 0, f, "expected a non-negative seed");
      c->seed = static_cast<std::uint64_t>(n);
    } else if (f == "--stale-ticks") {
      c->stale_ticks = static_cast<int>(toLong(f, v));
    } else if (f == "--hold-ticks") {
      c->hold_ticks = static_cast<int>(toLong(f, v));
    } else if (f == "--command-timeout-ms") {
      c->command_timeout_ms = static_cast<int>(toLong(f, v));
    } else if (f == "--stop-on-convergence") {
      DS_REQUIRE(v == "0" || v == "1", f, describe("expected 0 or 1, got '", v, "'"));
      c->stop_on_convergence = v == "1";
    } else if (f == "--lcm-url") {
      c->lcm_url = v;
    } else if (f == "--log") {
      c->log_path = v;
    } else {
      bool known = false;
      for (const std::string& e : extra) known = known || e == f;
      DS_REQUIRE(known && rest != nullptr, f, "unknown flag (see --help)");
      rest->push_back(f);
      rest->push_back(v);
    }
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
                                c.stop_on_convergence ? "1" : "0"};
  if (!c.lcm_url.empty()) {
    f.push_back("--lcm-url");
    f.push_back(c.lcm_url);
  }
  return f;
}

}  // namespace deformservo
