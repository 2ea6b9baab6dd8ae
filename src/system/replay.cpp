#include <deformservo/system/components.hpp>
#include <deformservo/system/replay.hpp>
#include <deformservo/transport/bus.hpp>
#include <deformservo/transport/channels.hpp>

namespace deformservo {

ReplayResult replayEstimates(const std::string& path, const SystemConfig& config,
                             const std::function<void(const JacobianEstimate&)>& out) {
  std::unique_ptr<Estimate> estimate = makeEstimate(config);
  LogReplayBus bus(path);
  ReplayResult result;
  JacobianEstimate J;
  Subscriber<RobotState> states(bus, std::string(channels::kRobotState));
  Subscriber<FeaturePoints> points(
      bus, std::string(channels::kFeaturePoints), [&](const FeaturePoints& p) {
        // The sim publishes a tick's ROBOT_STATE before the tracker answers it.
        if (states.latest() == nullptr || states.latest()->tick != p.tick) {
          ++result.unpaired;
          return;
        }
        estimate->step(p, *states.latest(), J);
        J.header.utime = p.header.utime;
        ++result.updates;
        if (out) out(J);
      });
  while (bus.handle(std::chrono::milliseconds(0)) >= 0) {
  }
  result.dropped = bus.droppedCount();
  return result;
}

}  // namespace deformservo
