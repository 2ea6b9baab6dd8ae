// Writes one sample of every message type (samples.hpp), each on its channel, to the LCM log
// named on the command line, through a RecordingBus as a run would. read_log.py checks it.
// With --faults it writes instead a log with a lost FEATURE_POINTS message (seq 0, 1, 3), two
// COMMAND events that do not decode (junk, truncated), STATUS from two processes whose seqs
// interleave (no loss) and an LCM_SELF_TEST event, for tools/log-summary.py.

#include <cstdio>
#include <exception>
#include <string>
#include <vector>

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

int writeFaults(const char* path) {
  using namespace deformservo;
  LogWriter log(path);
  feature_points_t msg;
  std::vector<std::uint8_t> bytes;
  FeaturePoints f = testing::sampleFeaturePoints();
  std::int64_t t = 0;
  for (std::int64_t seq : {0, 1, 3}) {
    f.header.seq = seq;
    if (!encode(f, &msg, &bytes, nullptr)) return 1;
    log.write(t += 4000, channels::kFeaturePoints, bytes.data(), bytes.size());
  }
  const std::uint8_t junk[12] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12};
  log.write(t += 4000, channels::kCommand, junk, sizeof junk);
  command_t cmd;
  if (!encode(testing::sampleCommand(), &cmd, &bytes, nullptr)) return 1;
  log.write(t += 4000, channels::kCommand, bytes.data(), bytes.size() / 2);
  status_t st;
  ProcessStatus s = testing::sampleStatus();
  for (std::int64_t seq : {0, 1}) {
    for (std::int64_t source : {100, 200}) {
      s.header.seq = seq;
      s.header.source = source;
      if (!encode(s, &st, &bytes, nullptr)) return 1;
      log.write(t += 4000, channels::kStatus, bytes.data(), bytes.size());
    }
  }
  log.write(t += 4000, "LCM_SELF_TEST", junk, sizeof junk);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const bool faults = argc == 3 && std::string(argv[1]) == "--faults";
  if (argc != 2 && !faults) {
    std::fprintf(stderr, "usage: write_sample_log [--faults] <file.lcmlog>\n");
    return 2;
  }
  try {
    using namespace deformservo;
    using namespace deformservo::testing;
    if (faults) return writeFaults(argv[2]);
    LcmBus memq("memq://");
    LogWriter log(argv[1]);
    std::int64_t t = 0;
    RecordingBus bus(memq, log, [&] { return t += 4000; });
    bus.setIdentity({4242, 4343});  // read_log.py checks both in every header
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
