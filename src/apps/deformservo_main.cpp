// deformservo: command-line entry point.
//   deformservo run [--scene beam|foam|point] [--law dynamic|static|adaptive]
//                   [--estimator perspective|broyden|affine] [--noise PX] [--seed N]
// Runs a closed loop on the analytic plant (eqs 3, 6) and prints the error as it decreases.

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include <deformservo/core/check.hpp>
#include <deformservo/model/analytic_scenes.hpp>
#include <deformservo/servo/analytic_servo_plant.hpp>
#include <deformservo/servo/paper_setups.hpp>

namespace {

constexpr int kExitBadInput = 2;

struct Options {
  std::string scene = "foam";
  std::string law = "dynamic";
  std::string estimator = "perspective";
  double noise = 0.0;
  unsigned long seed = 1;
};

void usage(std::FILE* out) {
  std::fprintf(out,
               "usage: deformservo run [--scene beam|foam|point] [--law dynamic|static|adaptive]\n"
               "                       [--estimator perspective|broyden|affine] [--noise PX]"
               " [--seed N]\n");
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
      return argv[++i];
    };
    if (a == "--scene") {
      o.scene = value();
    } else if (a == "--law") {
      o.law = value();
    } else if (a == "--estimator") {
      o.estimator = value();
    } else if (a == "--noise") {
      o.noise = std::stod(value());
    } else if (a == "--seed") {
      o.seed = std::stoul(value());
    } else {
      throw std::invalid_argument("unknown option '" + a + "'");
    }
  }
  if (o.law != "dynamic" && o.law != "static" && o.law != "adaptive") {
    throw std::invalid_argument("--law must be dynamic, static or adaptive, got '" + o.law + "'");
  }
  return o;
}

void printRow(const char* phase, double t, const deformservo::VecX& dy,
              const deformservo::Vec3& v) {
  std::printf("%-6s t=%7.3f s  |dy|=%10.5f  dy=[", phase, t, dy.norm());
  for (Eigen::Index i = 0; i < dy.size(); ++i) std::printf(i ? " %9.4f" : "%9.4f", dy(i));
  std::printf("]  |v|=%.4f m/s\n", v.norm());
}

int run(const Options& o) {
  using namespace deformservo;
  AnalyticScene scene = makeAnalyticScene(o.scene);
  AnalyticServoPlant plant(scene.plant, scene.x0, o.noise, o.seed);
  std::printf("deformservo: analytic %s scene, %d markers, h = %d, law %s, estimator %s\n",
              scene.name.c_str(), scene.plant.markerCount(), scene.features.dimension(),
              o.law.c_str(), o.law == "adaptive" ? "(adaptive model)" : o.estimator.c_str());
  double next_print = 0.0;
  auto observer = [&](const TickRecord& r) {
    if (r.phase == ServoPhase::kServo && r.t + 1e-9 >= next_print) {
      printRow("servo", r.t, r.dy, r.v);
      next_print += 0.5;
    }
  };
  ServoResult res;
  if (o.law == "adaptive") {
    DS_REQUIRE(scene.features.dimension() == 2 && o.scene == "point", "--law adaptive",
               "the adaptive controller of section 5 is a point task: use --scene point");
    AdaptiveServoLoop loop(0, scene.y_star.head<2>(), paperAdaptiveConfig());
    res = loop.run(plant, observer);
  } else {
    auto estimator = makePaperEstimator(o.estimator, scene.plant.markerCount());
    const FlowLaw law = o.law == "static" ? FlowLaw::kStatic : FlowLaw::kDynamic;
    FlowServoLoop loop(scene.features, scene.y_star, *estimator,
                       paperFlowConfig(scene.features, law));
    res = loop.run(plant, observer);
  }
  printRow("final", res.settle_time, res.final_error, Vec3::Zero());
  std::printf(
      "%s after %.3f s (%ld servo ticks, %ld initialisation ticks); |dy(0)| = %.4f, "
      "|dy| = %.6f, max |v| = %.4f m/s\n",
      res.converged ? "converged" : "NOT converged", res.settle_time, res.ticks, res.init_ticks,
      res.initial_error.norm(), res.final_error_norm, res.max_speed);
  return res.converged ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]) != "run") {
    usage(argc < 2 ? stderr : stdout);
    return argc >= 2 && (std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h")
               ? 0
               : kExitBadInput;
  }
  try {
    return run(parse(argc, argv));
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "deformservo: %s\n", e.what());
    usage(stderr);
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "deformservo: run failed: %s\n", e.what());
    return 1;
  }
}
