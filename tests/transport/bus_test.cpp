// The bus: memq publish/subscribe, undecodable messages counted and dropped, logs written
// and read back identical, and udpm on loopback.

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>
#include <vector>

#include <gtest/gtest.h>

#include <deformservo/transport/bus.hpp>
#include <deformservo/transport/channels.hpp>

#include "transport/samples.hpp"

namespace deformservo::testing {
namespace {

using namespace std::chrono_literals;

std::vector<std::uint8_t> bytesOf(const FeaturePoints& v) {
  feature_points_t m;
  std::vector<std::uint8_t> b;
  std::string error;
  EXPECT_TRUE(encode(v, &m, &b, &error)) << error;
  return b;
}

// Dispatches until pred() holds or the deadline passes.
template <typename Pred>
// Waits for pred, handling the bus; the deadline is a generous ceiling for a loaded machine, not
// a latency budget (an idle machine delivers in milliseconds).
bool pump(Bus& bus, Pred pred, std::chrono::milliseconds deadline = 60000ms) {
  const auto end = std::chrono::steady_clock::now() + deadline;
  while (!pred()) {
    if (std::chrono::steady_clock::now() > end) return false;
    if (bus.handle(20ms) < 0) return false;
  }
  return true;
}

std::string tempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() /
          (name + "-" + std::to_string(::getpid()) + ".lcmlog"))
      .string();
}

TEST(MemqBus, TypedPublishSubscribeDeliversEveryFieldAndNumbersSeq) {
  LcmBus bus("memq://");
  Publisher<FeaturePoints> pub(bus, std::string(channels::kFeaturePoints));
  std::vector<FeaturePoints> got;
  Subscriber<FeaturePoints> sub(bus, std::string(channels::kFeaturePoints),
                                [&](const FeaturePoints& f) { got.push_back(f); });
  Subscriber<Command> other(bus, std::string(channels::kCommand));

  FeaturePoints f = sampleFeaturePoints();
  ASSERT_TRUE(pub.publish(f));
  f.tick = 99;
  f.s(0) = -7.25;
  ASSERT_TRUE(pub.publish(f));
  ASSERT_TRUE(pump(bus, [&] { return got.size() == 2; }));

  EXPECT_EQ(got[0].header.seq, 0);  // the publisher numbers, whatever the value held
  EXPECT_EQ(got[1].header.seq, 1);
  EXPECT_EQ(got[0].header.utime, f.header.utime);
  EXPECT_EQ(got[0].tick, 14);
  EXPECT_EQ(got[1].tick, 99);
  EXPECT_EQ(got[0].s, sampleFeaturePoints().s);
  EXPECT_EQ(got[1].s(0), -7.25);
  EXPECT_EQ(got[1].valid, f.valid);
  EXPECT_EQ(got[1].capture_utime, f.capture_utime);
  ASSERT_NE(sub.latest(), nullptr);
  EXPECT_EQ(sub.latest()->tick, 99);
  EXPECT_EQ(sub.received(), 2);
  EXPECT_EQ(other.received(), 0);  // other channel: nothing
  EXPECT_EQ(other.latest(), nullptr);
  EXPECT_EQ(bus.droppedCount(), 0);
}

TEST(MemqBus, UnsubscribeStopsDeliveryAndRegexSeesAllChannels) {
  LcmBus bus("memq://");
  int on_a = 0, all = 0;
  const auto a = bus.subscribe("A", [&](const ReceivedMessage&) { ++on_a; });
  bus.subscribe(".*", [&](const ReceivedMessage&) { ++all; });
  const std::uint8_t byte = 7;
  ASSERT_TRUE(bus.publish("A", &byte, 1));
  ASSERT_TRUE(bus.publish("B", &byte, 1));
  ASSERT_TRUE(pump(bus, [&] { return all == 2; }));
  EXPECT_EQ(on_a, 1);
  bus.unsubscribe(a);
  ASSERT_TRUE(bus.publish("A", &byte, 1));
  ASSERT_TRUE(pump(bus, [&] { return all == 3; }));
  EXPECT_EQ(on_a, 1);
  EXPECT_EQ(bus.handle(10ms), 0);  // nothing left: timeout
}

TEST(Publisher, RefusesAnInvalidValueAndSendsNothing) {
  LcmBus bus("memq://");
  int seen = 0;
  bus.subscribe(".*", [&](const ReceivedMessage&) { ++seen; });
  Publisher<Command> pub(bus, "COMMAND");
  Command c = sampleCommand();
  c.v(0) = std::nan("");
  std::string error;
  EXPECT_FALSE(pub.publish(c, &error));
  EXPECT_NE(error.find("not finite"), std::string::npos) << error;
  EXPECT_EQ(pub.nextSeq(), 0);
  EXPECT_EQ(bus.handle(20ms), 0);
  EXPECT_EQ(seen, 0);
}

// ---- messages that do not decode: counted, dropped, never a crash

TEST(Decode, WrongTypeIsCountedAndDropped) {
  LcmBus bus("memq://");
  int calls = 0;
  Subscriber<Command> sub(bus, "COMMAND", [&](const Command&) { ++calls; });
  Publisher<RobotState> wrong(bus, "COMMAND");  // a robot state on the command channel
  ASSERT_TRUE(wrong.publish(sampleRobotState()));
  Publisher<Command> right(bus, "COMMAND");
  ASSERT_TRUE(right.publish(sampleCommand()));
  ASSERT_TRUE(pump(bus, [&] { return sub.received() + sub.dropped() == 2; }));
  EXPECT_EQ(calls, 1);
  EXPECT_EQ(sub.dropped(), 1);
  EXPECT_EQ(bus.droppedCount(), 1);
  EXPECT_NE(bus.lastDropReason().find("COMMAND: wrong type"), std::string::npos)
      << bus.lastDropReason();
  EXPECT_EQ(sub.latest()->tick, sampleCommand().tick);
}

TEST(Decode, EveryTruncationIsRefused) {
  const std::vector<std::uint8_t> bytes = bytesOf(sampleFeaturePoints());
  feature_points_t scratch;
  FeaturePoints out;
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    std::string error;
    // A copy of exactly n bytes, so that the sanitizer sees any read past the end.
    const std::vector<std::uint8_t> cut(bytes.begin(), bytes.begin() + static_cast<long>(n));
    const DecodeResult r = decode(cut.data(), cut.size(), &scratch, &out, &error);
    EXPECT_EQ(r, DecodeResult::kTruncated) << "length " << n << ": " << error;
  }
  std::string error;
  EXPECT_EQ(decode(bytes.data(), bytes.size(), &scratch, &out, &error), DecodeResult::kOk);
}

TEST(Decode, CorruptContentIsRefused) {
  feature_points_t scratch;
  FeaturePoints out;
  std::string error;
  std::vector<std::uint8_t> bytes = bytesOf(sampleFeaturePoints());

  std::vector<std::uint8_t> trailing = bytes;
  trailing.push_back(0);
  EXPECT_EQ(decode(trailing.data(), trailing.size(), &scratch, &out, &error),
            DecodeResult::kInvalid);
  EXPECT_NE(error.find("trailing"), std::string::npos) << error;

  // num_markers follows the fingerprint, the header (4 x 8) and tick and capture_utime (2 x 8).
  const std::size_t count_at = 8 + 32 + 16;
  for (std::uint8_t fill : {std::uint8_t{0xff}, std::uint8_t{0x80}}) {  // -1, a large negative
    std::vector<std::uint8_t> negative = bytes;
    for (std::size_t i = 0; i < 4; ++i) negative[count_at + i] = i == 0 ? fill : 0xff;
    const DecodeResult r = decode(negative.data(), negative.size(), &scratch, &out, &error);
    EXPECT_NE(r, DecodeResult::kOk) << error;
  }
  std::vector<std::uint8_t> larger = bytes;  // 1000 markers announced, 3 sent
  larger[count_at + 2] = 0x03;
  larger[count_at + 3] = 0xe8;
  EXPECT_EQ(decode(larger.data(), larger.size(), &scratch, &out, &error), DecodeResult::kTruncated);

  std::vector<std::uint8_t> bad_flag = bytes;  // valid[0] is the 3rd byte from the end
  ASSERT_EQ(bad_flag[bad_flag.size() - 3], 1);
  bad_flag[bad_flag.size() - 3] = 2;
  EXPECT_EQ(decode(bad_flag.data(), bad_flag.size(), &scratch, &out, &error),
            DecodeResult::kInvalid);
  EXPECT_NE(error.find("valid[0]"), std::string::npos) << error;

  std::vector<std::uint8_t> flipped = bytes;  // a changed fingerprint
  flipped[3] ^= 0x10;
  EXPECT_EQ(decode(flipped.data(), flipped.size(), &scratch, &out, &error),
            DecodeResult::kWrongType);
}

TEST(Decode, GarbageOnEveryChannelIsCountedNotFatal) {
  LcmBus bus("memq://");
  Subscriber<RobotState> a(bus, std::string(channels::kRobotState));
  Subscriber<CameraImage> b(bus, std::string(channels::kCameraImage));
  Subscriber<MarkersTruth> c(bus, std::string(channels::kMarkersTruth));
  Subscriber<FeaturePoints> d(bus, std::string(channels::kFeaturePoints));
  Subscriber<JacobianEstimate> e(bus, std::string(channels::kJacobian));
  Subscriber<Command> f(bus, std::string(channels::kCommand));
  Subscriber<DeformationState> g(bus, std::string(channels::kDeformation));
  Subscriber<Tick> h(bus, std::string(channels::kTick));
  Subscriber<ProcessStatus> i(bus, std::string(channels::kStatus), {}, {},
                              Subscriber<ProcessStatus>::Sources::kAny);
  const std::uint8_t junk[5] = {1, 2, 3, 4, 5};
  for (const auto& ch : channels::kAll) {
    ASSERT_TRUE(bus.publish(ch.name, junk, sizeof junk));
    ASSERT_TRUE(bus.publish(ch.name, junk, 0));
  }
  ASSERT_TRUE(pump(bus, [&] { return bus.droppedCount() == 2 * 9; }));
  for (std::int64_t n : {a.dropped(), b.dropped(), c.dropped(), d.dropped(), e.dropped(),
                         f.dropped(), g.dropped(), h.dropped(), i.dropped()}) {
    EXPECT_EQ(n, 2);
  }
}

// ---- logs

TEST(Log, WrittenThenReadBackIdentical) {
  const std::string path = tempPath("deformservo-log-test");
  std::vector<std::pair<std::string, std::vector<std::uint8_t>>> sent;
  {
    LcmBus memq("memq://");
    LogWriter log(path);
    std::int64_t clock = 1000;
    RecordingBus bus(memq, log, [&] { return clock += 4000; });
    int delivered = 0;
    bus.subscribe(".*", [&](const ReceivedMessage&) { ++delivered; });
    Publisher<FeaturePoints> features(bus, std::string(channels::kFeaturePoints));
    Publisher<Command> commands(bus, std::string(channels::kCommand));
    Publisher<CameraImage> images(bus, std::string(channels::kCameraImage));
    FeaturePoints fp = sampleFeaturePoints();
    for (int k = 0; k < 3; ++k) {
      fp.tick = k;
      ASSERT_TRUE(features.publish(fp));
      ASSERT_TRUE(commands.publish(sampleCommand()));
      ASSERT_TRUE(images.publish(sampleCameraImage()));
    }
    EXPECT_TRUE(pump(bus, [&] { return delivered == 9; }));  // still reaches the inner bus
    EXPECT_EQ(log.eventCount(), 9);
  }

  LogReplayBus replay(path);
  std::vector<std::string> channel_order;
  std::vector<std::int64_t> stamps;
  std::vector<std::int64_t> feature_ticks;
  Subscriber<FeaturePoints> features(
      replay, std::string(channels::kFeaturePoints),
      [&](const FeaturePoints& f) { feature_ticks.push_back(f.tick); });
  Subscriber<Command> commands(replay, std::string(channels::kCommand));
  Subscriber<CameraImage> images(replay, std::string(channels::kCameraImage));
  replay.subscribe(".*", [&](const ReceivedMessage& m) {
    channel_order.emplace_back(m.channel);
    stamps.push_back(m.recv_utime);
  });
  int events = 0;
  while (replay.handle(0ms) > 0) ++events;
  EXPECT_TRUE(replay.atEnd());
  EXPECT_EQ(replay.handle(0ms), -1);
  EXPECT_EQ(events, 9);
  ASSERT_EQ(channel_order.size(), 9u);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(channel_order[3 * k], "FEATURE_POINTS");
    EXPECT_EQ(channel_order[3 * k + 1], "COMMAND");
    EXPECT_EQ(channel_order[3 * k + 2], "CAMERA_IMAGE");
  }
  for (std::size_t n = 0; n < stamps.size(); ++n) {
    EXPECT_EQ(stamps[n], 1000 + 4000 * static_cast<std::int64_t>(n + 1));
  }
  EXPECT_EQ(feature_ticks, (std::vector<std::int64_t>{0, 1, 2}));
  EXPECT_EQ(features.latest()->s, sampleFeaturePoints().s);
  EXPECT_EQ(features.latest()->header.seq, 2);
  EXPECT_EQ(commands.latest()->omega, sampleCommand().omega);
  EXPECT_EQ(images.latest()->data, sampleCameraImage().data);
  EXPECT_EQ(replay.droppedCount(), 0);
  std::filesystem::remove(path);
}

TEST(Log, MissingFileIsAClearError) {
  try {
    LogReplayBus replay("/nonexistent/deformservo.lcmlog");
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/deformservo.lcmlog"), std::string::npos);
  }
}

// Bad input (std::invalid_argument, exit 2), refused before LCM prints its own error.
TEST(LcmBus, UnknownUrlIsAClearError) {
  try {
    LcmBus bus("nosuchprovider://x");
    FAIL() << "expected an error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'nosuchprovider://x' is no LCM URL"), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(lcmUrlError("memq://", false), "");
  EXPECT_NE(lcmUrlError("memq://", true).find("memq:// is the bus of one process"),
            std::string::npos);
  EXPECT_NE(lcmUrlError("file:///tmp/x.lcmlog", true).find("file:// reads or writes a log"),
            std::string::npos);
  EXPECT_EQ(lcmUrlError("udpm://239.255.76.67:7667?ttl=0", true), "");
  EXPECT_NE(lcmUrlError("239.255.76.67:7667", false), "") << "no provider";
}

// ---- udpm on loopback

// Whether the kernel has a route for multicast (a default route or one covering 224.0.0.0/4),
// read from /proc/net/route, independently of LCM: without one udpm cannot work and the test
// is skipped; with one, any failure to open, send or receive is a failure of the bus.
bool hasMulticastRoute() {
  std::ifstream routes("/proc/net/route");
  std::string line;
  std::getline(routes, line);  // header
  while (std::getline(routes, line)) {
    std::istringstream fields(line);
    std::string iface, dest_hex, gateway_hex, flags, refcnt, use, metric, mask_hex;
    if (!(fields >> iface >> dest_hex >> gateway_hex >> flags >> refcnt >> use >> metric >>
          mask_hex)) {
      continue;
    }
    // Little-endian hex: 224.0.0.0 is 000000E0, /4 is 000000F0.
    const unsigned long dest = std::stoul(dest_hex, nullptr, 16);
    const unsigned long mask = std::stoul(mask_hex, nullptr, 16);
    if (mask == 0 || ((0xE0UL & mask) == (dest & mask) && (mask & ~0xF0UL) == 0)) return true;
  }
  return false;
}

TEST(UdpmBus, LoopbackDeliversAnImageAndAPoint) {
  if (!hasMulticastRoute()) {
    GTEST_SKIP() << "no multicast route in /proc/net/route; add one with "
                 << "`ip route add 224.0.0.0/4 dev lo`";
  }
  const auto bus = std::make_unique<LcmBus>(defaultUdpmUrl());
  // Channels of this test only, so that other runs on the same group do not interfere.
  const std::string suffix = "_TEST_" + std::to_string(::getpid());
  Publisher<FeaturePoints> fp_pub(*bus, "FEATURE_POINTS" + suffix);
  Subscriber<FeaturePoints> fp_sub(*bus, "FEATURE_POINTS" + suffix);
  Publisher<CameraImage> img_pub(*bus, "CAMERA_IMAGE" + suffix);
  Subscriber<CameraImage> img_sub(*bus, "CAMERA_IMAGE" + suffix);

  CameraImage img = sampleCameraImage();
  img.width = 640;
  img.height = 480;
  img.data.resize(640 * 480);
  for (std::size_t i = 0; i < img.data.size(); ++i) img.data[i] = static_cast<std::uint8_t>(i * 7);
  ASSERT_TRUE(fp_pub.publish(sampleFeaturePoints())) << "with a multicast route, udpm must send";
  ASSERT_TRUE(img_pub.publish(img));
  ASSERT_TRUE(pump(*bus, [&] { return fp_sub.received() == 1 && img_sub.received() == 1; }))
      << "sent on " << bus->url() << " but nothing came back";
  EXPECT_EQ(fp_sub.latest()->s, sampleFeaturePoints().s);
  EXPECT_EQ(img_sub.latest()->data, img.data);
  EXPECT_EQ(bus->droppedCount(), 0);
}

}  // namespace
}  // namespace deformservo::testing
