#include "track_process.hpp"

#include <deformservo/system/components.hpp>

#include "process.hpp"

namespace deformservo::apps {

int runTrackProcess(const ProcessArgs& args) {
  const SystemConfig& cfg = args.config;
  std::unique_ptr<Track> track = args.experiment ? makeTrack(*args.experiment) : makeTrack(cfg);
  apps::Process proc("track", cfg);
  Bus& bus = proc.bus();
  Publisher<FeaturePoints> points_pub(bus, std::string(channels::kFeaturePoints));
  // Inputs from the sim only; what does not fit this run (another k, another image size) is
  // dropped and counted.
  Subscriber<MarkersTruth> truth(
      bus, std::string(channels::kMarkersTruth), {}, [&](const MarkersTruth& m, std::string* why) {
        return proc.fromPeer("sim", m.header.source, why) && track->accepts(m, why);
      });
  Subscriber<CameraImage> images(
      bus, std::string(channels::kCameraImage), {}, [&](const CameraImage& m, std::string* why) {
        return proc.fromPeer("sim", m.header.source, why) && track->accepts(m, why);
      });
  FeaturePoints points;
  std::string error;
  Subscriber<RobotState> states(
      bus, std::string(channels::kRobotState),
      [&](const RobotState& s) {
        const MarkersTruth* tr =
            truth.latest() && truth.latest()->tick == s.tick ? truth.latest() : nullptr;
        const CameraImage* im =
            images.latest() && images.latest()->tick == s.tick ? images.latest() : nullptr;
        if (cfg.tracker == "ideal" && tr == nullptr) {
          proc.status().detail = "no truth for tick " + std::to_string(s.tick);
          return;
        }
        if (!track->step(s.tick, tr, im, points)) return;
        points.header.utime = s.header.utime;
        if (!points_pub.publish(points, &error)) proc.status().detail = error;
        proc.status().tick = s.tick;
      },
      [&](const RobotState& m, std::string* why) {
        return proc.fromPeer("sim", m.header.source, why);
      });
  proc.waitForPeers({"sim"});
  return proc.serve(std::string("tracker ") + cfg.tracker);
}

}  // namespace deformservo::apps
