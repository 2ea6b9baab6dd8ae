#include "estimate_process.hpp"

#include <deformservo/system/components.hpp>

#include "process.hpp"

namespace deformservo::apps {

int runEstimateProcess(const ProcessArgs& args) {
  const SystemConfig& cfg = args.config;
  std::unique_ptr<Estimate> estimate =
      args.experiment ? makeEstimate(*args.experiment) : makeEstimate(cfg);
  apps::Process proc("estimate", cfg);
  Bus& bus = proc.bus();
  Publisher<JacobianEstimate> jac_pub(bus, std::string(channels::kJacobian));
  JacobianEstimate J;
  std::int64_t done = -1;
  std::string error;
  std::unique_ptr<Subscriber<RobotState>> states;
  std::unique_ptr<Subscriber<FeaturePoints>> points;
  auto tryStep = [&]() {
    const RobotState* s = states->latest();
    const FeaturePoints* p = points->latest();
    if (s == nullptr || p == nullptr || s->tick != p->tick || p->tick <= done) return;
    estimate->step(*p, *s, J);
    J.header.utime = p->header.utime;
    if (!jac_pub.publish(J, &error)) proc.status().detail = error;
    done = p->tick;
    proc.status().tick = done;
  };
  // Inputs from the sim and the tracker only, points of the features' k markers.
  states = std::make_unique<Subscriber<RobotState>>(
      bus, std::string(channels::kRobotState), [&](const RobotState&) { tryStep(); },
      [&](const RobotState& m, std::string* why) {
        return proc.fromPeer("sim", m.header.source, why);
      });
  points = std::make_unique<Subscriber<FeaturePoints>>(
      bus, std::string(channels::kFeaturePoints), [&](const FeaturePoints&) { tryStep(); },
      [&](const FeaturePoints& p, std::string* why) {
        return proc.fromPeer("track", p.header.source, why) && estimate->accepts(p, why);
      });
  proc.waitForPeers({"sim", "track"});
  return proc.serve(std::string("estimator ") + cfg.estimator);
}

}  // namespace deformservo::apps
