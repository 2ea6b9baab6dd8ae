// Received bytes that must not crash, allocate or be believed: the wire check against the
// generated encoder (random valid messages of every type and size walk to their exact end),
// the messages that used to crash a process (negative string lengths, counts of 3e8), seeded
// fuzzing of every type (random bytes, truncation, extreme counts, other types, other sizes,
// NaN/inf, bit flips), and the Subscriber's run, publisher and fit checks.

#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <deformservo/transport/bus.hpp>
#include <deformservo/transport/channels.hpp>

#include "support/alloc_counter.hpp"
#include "support/seeded.hpp"
#include "transport/samples.hpp"

namespace deformservo::testing {
namespace {

using Bytes = std::vector<std::uint8_t>;
using Rng = std::mt19937_64;

int uniform(Rng& rng, int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng); }
double real(Rng& rng) { return std::uniform_real_distribution<double>(-1e3, 1e3)(rng); }
VecX randomVec(Rng& rng, int n) {
  VecX v(n);
  for (int i = 0; i < n; ++i) v(i) = real(rng);
  return v;
}
std::string randomString(Rng& rng, int max_len) {
  std::string s(static_cast<std::size_t>(uniform(rng, 0, max_len)), 'a');
  for (char& c : s) c = static_cast<char>(uniform(rng, 32, 126));
  return s;
}
MarkerMask randomMask(Rng& rng, int k) {
  MarkerMask m(static_cast<std::size_t>(k));
  for (auto& b : m) b = static_cast<std::uint8_t>(uniform(rng, 0, 1));
  return m;
}
Header randomHeader(Rng& rng) {
  return Header{static_cast<std::int64_t>(rng() >> 1), uniform(rng, 0, 1000),
                static_cast<std::int64_t>(rng() >> 1), uniform(rng, 0, 1 << 20)};
}

// A random valid value of each type, its sizes drawn across their range (0 included).
RobotState randomValue(Rng& rng, const RobotState*) {
  RobotState v = sampleRobotState();
  v.header = randomHeader(rng);
  const int g = uniform(rng, 0, 2) == 0 ? 0 : uniform(rng, 1, wire_limits::kMaxJoints);
  v.q = randomVec(rng, g);
  v.qdot = randomVec(rng, g);
  v.x = randomVec(rng, 3);
  return v;
}
CameraImage randomValue(Rng& rng, const CameraImage*) {
  CameraImage v = sampleCameraImage();
  v.header = randomHeader(rng);
  v.width = uniform(rng, 0, 40);
  v.height = uniform(rng, 0, 30);
  v.data.resize(static_cast<std::size_t>(v.width * v.height));
  for (auto& b : v.data) b = static_cast<std::uint8_t>(uniform(rng, 0, 255));
  return v;
}
MarkersTruth randomValue(Rng& rng, const MarkersTruth*) {
  MarkersTruth v = sampleMarkersTruth();
  v.header = randomHeader(rng);
  const int k = uniform(rng, 0, 60);
  v.r.resize(3, k);
  for (int i = 0; i < k; ++i) v.r.col(i) = randomVec(rng, 3);
  v.s = randomVec(rng, 2 * k);
  v.visible = randomMask(rng, k);
  return v;
}
FeaturePoints randomValue(Rng& rng, const FeaturePoints*) {
  FeaturePoints v = sampleFeaturePoints();
  v.header = randomHeader(rng);
  const int k = uniform(rng, 0, 60);
  v.s = randomVec(rng, 2 * k);
  v.valid = randomMask(rng, k);
  return v;
}
JacobianEstimate randomValue(Rng& rng, const JacobianEstimate*) {
  JacobianEstimate v = sampleJacobian();
  v.header = randomHeader(rng);
  v.estimator = randomString(rng, 40);
  v.point.resize(2 * uniform(rng, 0, 40), 3);
  for (Eigen::Index i = 0; i < v.point.size(); ++i) v.point.data()[i] = real(rng);
  v.deformation.resize(uniform(rng, 0, 12), 3);
  for (Eigen::Index i = 0; i < v.deformation.size(); ++i) v.deformation.data()[i] = real(rng);
  return v;
}
Command randomValue(Rng& rng, const Command*) {
  Command v = sampleCommand();
  v.header = randomHeader(rng);
  v.v = randomVec(rng, 3);
  const int g = uniform(rng, 0, 1) * 6;
  v.omega = randomVec(rng, g);
  v.omega_saturated = randomMask(rng, g);
  return v;
}
DeformationState randomValue(Rng& rng, const DeformationState*) {
  DeformationState v = sampleDeformation();
  v.header = randomHeader(rng);
  const int h = uniform(rng, 0, 20);
  v.y = randomVec(rng, h);
  v.y_desired = randomVec(rng, h);
  v.dy = v.y - v.y_desired;
  v.m = randomVec(rng, h);
  v.ydot = randomVec(rng, h);
  v.J = uniform(rng, 0, 1) == 0 ? DeformationJacobian(0, kDof)
                                : DeformationJacobian(DeformationJacobian::Random(h, kDof));
  return v;
}
Tick randomValue(Rng& rng, const Tick*) {
  Tick v = sampleTick();
  v.header = randomHeader(rng);
  v.tick = uniform(rng, 0, 100000);
  return v;
}
ProcessStatus randomValue(Rng& rng, const ProcessStatus*) {
  ProcessStatus v = sampleStatus();
  v.header = randomHeader(rng);
  v.process = randomString(rng, 20);
  v.detail = randomString(rng, 300);
  return v;
}

template <typename T>
Bytes encodeValue(const T& v) {
  LcmType<T> m;
  Bytes b;
  std::string error;
  EXPECT_TRUE(encode(v, &m, &b, &error)) << error;
  return b;
}

template <typename T>
Bytes randomBytes(Rng& rng) {
  return encodeValue(randomValue(rng, static_cast<const T*>(nullptr)));
}

template <typename T>
DecodeResult decodeAs(const Bytes& b, std::string* error = nullptr) {
  LcmType<T> scratch;
  T out;
  std::string e;
  return decode<T>(b.data(), b.size(), &scratch, &out, error ? error : &e);
}

template <typename T>
class WireCheck : public ::testing::Test {};
using AllTypes = ::testing::Types<RobotState, CameraImage, MarkersTruth, FeaturePoints,
                                  JacobianEstimate, Command, DeformationState, Tick, ProcessStatus>;
TYPED_TEST_SUITE(WireCheck, AllTypes);

// The walker's layouts against lcm-gen's encoder: a random valid message of every size walks
// to its end exactly; every shorter prefix is truncated, one more byte is trailing.
TYPED_TEST(WireCheck, MatchesTheGeneratedEncoder) {
  DS_SEEDED_RNG(rng);
  const LcmType<TypeParam>* tag = nullptr;
  for (int n = 0; n < testCases(200); ++n) {
    const Bytes b = randomBytes<TypeParam>(rng);
    std::string error;
    ASSERT_EQ(detail::checkWire(tag, b.data(), b.size(), &error), DecodeResult::kOk) << error;
    ASSERT_EQ(decodeAs<TypeParam>(b, &error), DecodeResult::kOk) << error;
    for (int cut = 0; cut < 5; ++cut) {
      const std::size_t len =
          static_cast<std::size_t>(uniform(rng, 8, static_cast<int>(b.size()) - 1));
      EXPECT_EQ(detail::checkWire(tag, b.data(), len, &error), DecodeResult::kTruncated)
          << len << " of " << b.size() << " bytes";
    }
    Bytes longer = b;
    longer.push_back(0);
    EXPECT_EQ(detail::checkWire(tag, longer.data(), longer.size(), &error), DecodeResult::kInvalid);
    EXPECT_NE(error.find("trailing"), std::string::npos) << error;
  }
}

// Seeded fuzzing: 10000 mutated messages per type (DEFORMSERVO_TEST_CASES for more), none
// crashes or is believed unless it decodes to a value that validate() takes. Under ASan and
// UBSan this is also the proof that no decode reads or writes out of bounds.
TYPED_TEST(WireCheck, FuzzedMessagesAreRefusedOrValid) {
  DS_SEEDED_RNG(rng);
  std::vector<Bytes> others;  // valid messages of every type: the "wrong type" mutations
  for (int i = 0; i < 4; ++i) {
    others.push_back(randomBytes<RobotState>(rng));
    others.push_back(randomBytes<CameraImage>(rng));
    others.push_back(randomBytes<MarkersTruth>(rng));
    others.push_back(randomBytes<FeaturePoints>(rng));
    others.push_back(randomBytes<JacobianEstimate>(rng));
    others.push_back(randomBytes<Command>(rng));
    others.push_back(randomBytes<DeformationState>(rng));
    others.push_back(randomBytes<Tick>(rng));
    others.push_back(randomBytes<ProcessStatus>(rng));
  }
  constexpr std::array<std::int32_t, 10> kCounts = {std::numeric_limits<std::int32_t>::min(),
                                                    -2,
                                                    -1,
                                                    0,
                                                    1,
                                                    1025,
                                                    65536,
                                                    300000000,
                                                    std::numeric_limits<std::int32_t>::max() - 1,
                                                    std::numeric_limits<std::int32_t>::max()};
  std::map<DecodeResult, int> outcomes;
  const int cases = testCases(10000);
  for (int n = 0; n < cases; ++n) {
    Bytes b = randomBytes<TypeParam>(rng);
    const int kind = n % 7;
    if (kind == 0) {  // random bytes after the right fingerprint
      b.resize(static_cast<std::size_t>(uniform(rng, 8, 300)));
      for (std::size_t i = 8; i < b.size(); ++i) b[i] = static_cast<std::uint8_t>(rng());
    } else if (kind == 1) {  // truncated
      b.resize(static_cast<std::size_t>(uniform(rng, 0, static_cast<int>(b.size()) - 1)));
    } else if (kind == 2 && b.size() >= 12) {  // an extreme count or string length anywhere
      const std::int32_t c = kCounts[static_cast<std::size_t>(uniform(rng, 0, kCounts.size() - 1))];
      const std::size_t at =
          static_cast<std::size_t>(uniform(rng, 8, static_cast<int>(b.size()) - 4));
      const auto u = static_cast<std::uint32_t>(c);
      for (int i = 0; i < 4; ++i)
        b[at + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(u >> (24 - 8 * i));
    } else if (kind == 3) {  // another type's message
      b = others[static_cast<std::size_t>(uniform(rng, 0, static_cast<int>(others.size()) - 1))];
    } else if (kind == 4) {  // another size: bytes added or removed in the middle
      const std::size_t at = static_cast<std::size_t>(uniform(rng, 8, static_cast<int>(b.size())));
      if (uniform(rng, 0, 1) == 0) {
        b.insert(b.begin() + static_cast<long>(at), static_cast<std::size_t>(uniform(rng, 1, 64)),
                 0x7f);
      } else if (at < b.size()) {
        b.erase(b.begin() + static_cast<long>(at),
                b.begin() + static_cast<long>(std::min(b.size(), at + 8)));
      }
    } else if (kind == 5 && b.size() >= 16) {  // NaN or inf over a double's bytes
      const double bad = uniform(rng, 0, 1) ? std::numeric_limits<double>::quiet_NaN()
                                            : -std::numeric_limits<double>::infinity();
      std::uint64_t u;
      std::memcpy(&u, &bad, 8);
      const std::size_t at =
          static_cast<std::size_t>(uniform(rng, 8, static_cast<int>(b.size()) - 8));
      for (int i = 0; i < 8; ++i)
        b[at + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(u >> (56 - 8 * i));
    } else if (!b.empty()) {  // bit flips
      for (int f = uniform(rng, 1, 8); f > 0; --f)
        b[static_cast<std::size_t>(uniform(rng, 0, static_cast<int>(b.size()) - 1))] ^=
            static_cast<std::uint8_t>(1u << uniform(rng, 0, 7));
    }
    LcmType<TypeParam> scratch;
    TypeParam out;
    std::string error;
    const DecodeResult r = decode<TypeParam>(b.data(), b.size(), &scratch, &out, &error);
    ++outcomes[r];
    if (r == DecodeResult::kOk) {
      ASSERT_TRUE(validate(out, &error)) << "a message that decoded is not valid: " << error;
    }
  }
  std::printf("[   FUZZ   ] %d messages: %d ok, %d wrong type, %d truncated, %d invalid\n", cases,
              outcomes[DecodeResult::kOk], outcomes[DecodeResult::kWrongType],
              outcomes[DecodeResult::kTruncated], outcomes[DecodeResult::kInvalid]);
  EXPECT_GT(outcomes[DecodeResult::kTruncated] + outcomes[DecodeResult::kInvalid], cases / 3);
}

// A message's bytes, fingerprint first, from big-endian fields.
struct Writer {
  Bytes b;
  void i64(std::int64_t v) {
    for (int i = 7; i >= 0; --i)
      b.push_back(static_cast<std::uint8_t>(static_cast<std::uint64_t>(v) >> (8 * i)));
  }
  void i32(std::int32_t v) {
    for (int i = 3; i >= 0; --i)
      b.push_back(static_cast<std::uint8_t>(static_cast<std::uint32_t>(v) >> (8 * i)));
  }
  void header() {
    for (int i = 0; i < 4; ++i) i64(0);
  }
};

// The messages that crashed the processes: negative string lengths (memcpy of 4 GB) and a
// count of 3e8 in a 52-byte message (2.4 GB zeroed before the length check).
TEST(WireCheckDefects, NegativeStringLengthsAndHugeCountsAreRefusedWithoutAllocating) {
  Writer status;
  status.i64(status_t::getHash());
  status.header();
  status.i32(std::numeric_limits<std::int32_t>::min());  // process: length INT32_MIN
  status.b.resize(status.b.size() + 40, 0);
  std::string error;
  EXPECT_EQ(decodeAs<ProcessStatus>(status.b, &error), DecodeResult::kInvalid);
  EXPECT_NE(error.find("process"), std::string::npos) << error;

  Writer jac;
  jac.i64(jacobian_t::getHash());
  jac.header();
  jac.i64(1);                                         // tick
  jac.i64(2);                                         // capture_utime
  jac.i32(std::numeric_limits<std::int32_t>::min());  // estimator
  jac.b.resize(jac.b.size() + 40, 0);
  EXPECT_EQ(decodeAs<JacobianEstimate>(jac.b, &error), DecodeResult::kInvalid);
  EXPECT_NE(error.find("estimator"), std::string::npos) << error;

  Writer state;
  state.i64(robot_state_t::getHash());
  state.header();
  state.i64(7);          // tick
  state.i32(300000000);  // num_joints
  robot_state_t scratch;
  RobotState out;
  {
    AllocationCounter allocations;
    EXPECT_EQ(decode<RobotState>(state.b.data(), state.b.size(), &scratch, &out, nullptr),
              DecodeResult::kInvalid);
    if (allocationCountingAvailable()) {
      EXPECT_EQ(allocations.count(), 0);
    }
  }
  EXPECT_EQ(decodeAs<RobotState>(state.b, &error), DecodeResult::kInvalid);
  EXPECT_NE(error.find("num_joints = 300000000"), std::string::npos) << error;
}

// lcm-gen's decode does not resize an array whose count is 0: a state with 6 joints followed
// by one with none (the ideal arm) used to make every later message look inconsistent.
TEST(WireCheckDefects, AMessageWithNoJointsAfterOneWithSixDecodes) {
  robot_state_t scratch;
  RobotState out;
  std::string error;
  RobotState six = sampleRobotState();
  RobotState none = sampleRobotState();
  none.q.resize(0);
  none.qdot.resize(0);
  for (const RobotState* v : {&six, &none, &none, &six, &none}) {
    const Bytes b = encodeValue(*v);
    ASSERT_EQ(decode<RobotState>(b.data(), b.size(), &scratch, &out, &error), DecodeResult::kOk)
        << error;
    EXPECT_EQ(out.q.size(), v->q.size());
  }
  Command with = sampleCommand();
  Command without = sampleCommand();
  without.omega.resize(0);
  without.omega_saturated.clear();
  command_t cs;
  Command cout;
  for (const Command* v : {&with, &without}) {
    const Bytes b = encodeValue(*v);
    ASSERT_EQ(decode<Command>(b.data(), b.size(), &cs, &cout, &error), DecodeResult::kOk) << error;
    EXPECT_EQ(cout.omega.size(), v->omega.size());
  }
}

// Finite but absurd values are no arm's or camera's: x = 1e19 m once disabled the estimator
// for good (its parameters overflowed), so it is refused on receipt, as NaN is.
TEST(WireCheckDefects, AbsurdFiniteValuesAreRefused) {
  std::string error;
  RobotState s = sampleRobotState();
  EXPECT_TRUE(validate(s, &error)) << error;
  s.x(0) = 1e19;
  EXPECT_FALSE(validate(s, &error));
  EXPECT_NE(error.find("no arm's"), std::string::npos) << error;
  EXPECT_EQ(decodeAs<RobotState>(encodeValue(sampleRobotState())), DecodeResult::kOk);
  s = sampleRobotState();
  s.qdot(2) = -2e3;
  EXPECT_FALSE(validate(s, &error));
  FeaturePoints p = sampleFeaturePoints();
  p.s(3) = 1e7;
  EXPECT_FALSE(validate(p, &error));
  EXPECT_NE(error.find("pixel beyond"), std::string::npos) << error;
}

// ---- the Subscriber: runs, publishers, fit

Bytes commandFrom(std::int64_t run, std::int64_t source, int joints = 6) {
  Command c = sampleCommand();
  c.header.run_id = run;
  c.header.source = source;
  c.omega.conservativeResize(joints);
  c.omega_saturated.resize(static_cast<std::size_t>(joints));
  return encodeValue(c);
}

template <typename Pred>
void pumpUntil(Bus& bus, Pred pred) {
  for (int i = 0; i < 1000 && !pred(); ++i) bus.handle(std::chrono::milliseconds(5));
}

TEST(SubscriberChecks, OtherRunsAndForeignPublishersAreDroppedAndCounted) {
  LcmBus bus("memq://");
  bus.setIdentity({7, 1});
  int taken = 0;
  Subscriber<Command> commands(bus, std::string(channels::kCommand),
                               [&](const Command&) { ++taken; });
  Subscriber<Command> any(bus, std::string(channels::kCommand), {}, {},
                          Subscriber<Command>::Sources::kAny);
  for (const Bytes& b :
       {commandFrom(7, 10), commandFrom(8, 10), commandFrom(7, 11), commandFrom(7, 10)}) {
    ASSERT_TRUE(bus.publish(channels::kCommand, b.data(), b.size()));
  }
  pumpUntil(bus, [&] { return commands.received() + commands.dropped() == 4; });
  EXPECT_EQ(taken, 2);
  EXPECT_EQ(commands.publisher(), 10);
  EXPECT_EQ(commands.dropped(), 2);
  EXPECT_EQ(any.received(), 3);  // every source, but only this run
  EXPECT_EQ(any.dropped(), 1);
  ASSERT_EQ(bus.drops().size(), 2u);  // (COMMAND, 8's source 10, other run) counted twice
  EXPECT_EQ(bus.drops()[0].kind, DropKind::kOtherRun);
  EXPECT_EQ(bus.drops()[0].source, 10);
  EXPECT_EQ(bus.drops()[0].count, 2);
  EXPECT_EQ(bus.drops()[1].kind, DropKind::kForeignPublisher);
  EXPECT_EQ(bus.drops()[1].source, 11);
  const std::string summary = bus.dropSummary();
  EXPECT_NE(summary.find("COMMAND from 11: 1 foreign publisher"), std::string::npos) << summary;
  EXPECT_NE(summary.find("other run"), std::string::npos) << summary;
}

TEST(SubscriberChecks, WhatDoesNotFitTheRunIsRefusedNotTaken) {
  LcmBus bus("memq://");
  int taken = 0;
  Subscriber<Command> commands(
      bus, std::string(channels::kCommand), [&](const Command&) { ++taken; },
      [](const Command& c, std::string* why) {
        if (c.omega.size() == 0) return true;
        *why = "this arm has no joints";
        return false;
      });
  for (const Bytes& b : {commandFrom(0, 0, 6), commandFrom(0, 0, 0)})
    ASSERT_TRUE(bus.publish(channels::kCommand, b.data(), b.size()));
  pumpUntil(bus, [&] { return commands.received() + commands.dropped() == 2; });
  EXPECT_EQ(taken, 1);
  EXPECT_EQ(commands.latest()->omega.size(), 0);
  ASSERT_EQ(bus.drops().size(), 1u);
  EXPECT_EQ(bus.drops()[0].kind, DropKind::kRefused);
  EXPECT_EQ(bus.drops()[0].last_reason, "this arm has no joints");
}

TEST(SubscriberChecks, PublishersStampTheBusIdentity) {
  LcmBus bus("memq://");
  bus.setIdentity({123, 456});
  Publisher<Command> pub(bus, std::string(channels::kCommand));
  Subscriber<Command> sub(bus, std::string(channels::kCommand));
  ASSERT_TRUE(pub.publish(sampleCommand()));
  pumpUntil(bus, [&] { return sub.received() == 1; });
  ASSERT_NE(sub.latest(), nullptr);
  EXPECT_EQ(sub.latest()->header.run_id, 123);
  EXPECT_EQ(sub.latest()->header.source, 456);
}

}  // namespace
}  // namespace deformservo::testing
