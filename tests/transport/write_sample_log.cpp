// Writes one sample of every message type (samples.hpp), each on its channel, to the LCM log
// named on the command line, through a RecordingBus as a run would. read_log.py checks it.

#include <cstdio>
#include <exception>
#include <string>

#include <deformservo/transport/bus.hpp>
#include <deformservo/transport/channels.hpp>

#include "transport/samples.hpp"

namespace {

template <typename T>
bool send(deformservo::Bus& bus, std::string_view channel, const T& value) {
  deformservo::Publisher<T> pub(bus, std::string(channel));
  std::string error;
  if (!pub.publish(value, &error)) {
    std::fprintf(stderr, "write_sample_log: %s\n", error.c_str());
    return false;
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: write_sample_log <file.lcmlog>\n");
    return 2;
  }
  try {
    using namespace deformservo;
    using namespace deformservo::testing;
    LcmBus memq("memq://");
    LogWriter log(argv[1]);
    std::int64_t t = 0;
    RecordingBus bus(memq, log, [&] { return t += 4000; });
    const bool ok = send(bus, channels::kTick, sampleTick()) &&
                    send(bus, channels::kRobotState, sampleRobotState()) &&
                    send(bus, channels::kCameraImage, sampleCameraImage()) &&
                    send(bus, channels::kMarkersTruth, sampleMarkersTruth()) &&
                    send(bus, channels::kFeaturePoints, sampleFeaturePoints()) &&
                    send(bus, channels::kJacobian, sampleJacobian()) &&
                    send(bus, channels::kCommand, sampleCommand()) &&
                    send(bus, channels::kDeformation, sampleDeformation()) &&
                    send(bus, channels::kStatus, sampleStatus());
    return ok ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "write_sample_log: %s\n", e.what());
    return 1;
  }
}
