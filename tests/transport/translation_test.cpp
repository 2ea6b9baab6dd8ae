// Every value <-> message pair: the message fields against the sample's numbers (the wire
// layout), then the way back against the sample (every field), then the bytes round trip.

#include <cmath>
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include <deformservo/transport/translation.hpp>

#include "support/alloc_counter.hpp"
#include "transport/samples.hpp"

namespace deformservo::testing {
namespace {

void expectHeader(const header_t& m, const Header& h) {
  EXPECT_EQ(m.utime, h.utime);
  EXPECT_EQ(m.seq, h.seq);
  EXPECT_EQ(m.run_id, h.run_id);
  EXPECT_EQ(m.source, h.source);
}

void expectHeader(const Header& a, const Header& b) {
  EXPECT_EQ(a.utime, b.utime);
  EXPECT_EQ(a.seq, b.seq);
  EXPECT_EQ(a.run_id, b.run_id);
  EXPECT_EQ(a.source, b.source);
}

// Encodes to bytes and decodes them again.
template <typename T>
T bytesRoundTrip(const T& in) {
  LcmType<T> msg;
  std::vector<std::uint8_t> bytes;
  std::string error;
  EXPECT_TRUE(encode(in, &msg, &bytes, &error)) << error;
  LcmType<T> msg2;
  T out;
  EXPECT_EQ(decode(bytes.data(), bytes.size(), &msg2, &out, &error), DecodeResult::kOk) << error;
  return out;
}

void expectSame(const RobotState& a, const RobotState& b) {
  expectHeader(a.header, b.header);
  EXPECT_EQ(a.tick, b.tick);
  EXPECT_EQ(a.q, b.q);
  EXPECT_EQ(a.qdot, b.qdot);
  EXPECT_EQ(a.x, b.x);
  EXPECT_EQ(a.xdot, b.xdot);
  EXPECT_EQ(a.ee_position, b.ee_position);
  EXPECT_EQ(a.ee_orientation.coeffs(), b.ee_orientation.coeffs());
}

TEST(Translation, RobotState) {
  const RobotState v = sampleRobotState();
  robot_state_t m;
  std::string error;
  ASSERT_TRUE(toMessage(v, &m, &error)) << error;
  expectHeader(m.header, v.header);
  EXPECT_EQ(m.tick, 11);
  EXPECT_EQ(m.num_joints, 6);
  EXPECT_EQ(m.q, (std::vector<double>{0.11, 0.12, 0.13, 0.14, 0.15, 0.16}));
  EXPECT_EQ(m.qdot, (std::vector<double>{-0.21, -0.22, -0.23, -0.24, -0.25, -0.26}));
  EXPECT_EQ(m.num_dof, 3);
  EXPECT_EQ(m.x, (std::vector<double>{0.31, 0.32, 0.33}));
  EXPECT_EQ(m.xdot, (std::vector<double>{-0.41, -0.42, -0.43}));
  EXPECT_EQ(m.ee_position[0], 0.51);
  EXPECT_EQ(m.ee_position[1], 0.52);
  EXPECT_EQ(m.ee_position[2], 0.53);
  // (w, x, y, z) on the wire, whatever Eigen's storage order.
  EXPECT_EQ(m.ee_orientation[0], 0.5);
  EXPECT_EQ(m.ee_orientation[1], -0.5);
  EXPECT_EQ(m.ee_orientation[2], 0.5);
  EXPECT_EQ(m.ee_orientation[3], 0.5);

  RobotState back;
  ASSERT_TRUE(fromMessage(m, &back, &error)) << error;
  expectSame(back, v);
  expectSame(bytesRoundTrip(v), v);
}

TEST(Translation, CameraImage) {
  const CameraImage v = sampleCameraImage();
  camera_image_t m;
  std::string error;
  ASSERT_TRUE(toMessage(v, &m, &error)) << error;
  expectHeader(m.header, v.header);
  EXPECT_EQ(m.tick, 12);
  EXPECT_EQ(m.capture_utime, 1'700'000'000'000'222);
  EXPECT_EQ(m.width, 5);
  EXPECT_EQ(m.height, 3);
  EXPECT_EQ(m.encoding, camera_image_t::GRAY8);
  EXPECT_EQ(m.size, 15);
  ASSERT_EQ(m.data.size(), 15u);
  for (std::size_t i = 0; i < 15; ++i) EXPECT_EQ(m.data[i], static_cast<std::uint8_t>(17 * i + 3));

  for (const CameraImage& back : {bytesRoundTrip(v), [&] {
                                    CameraImage b;
                                    EXPECT_TRUE(fromMessage(m, &b, &error)) << error;
                                    return b;
                                  }()}) {
    expectHeader(back.header, v.header);
    EXPECT_EQ(back.tick, v.tick);
    EXPECT_EQ(back.capture_utime, v.capture_utime);
    EXPECT_EQ(back.width, v.width);
    EXPECT_EQ(back.height, v.height);
    EXPECT_EQ(back.encoding, v.encoding);
    EXPECT_EQ(back.data, v.data);
  }

  CameraImage png = v;
  png.encoding = ImageEncoding::kPng;
  png.data = {0x89, 'P', 'N', 'G'};  // compressed: any size
  EXPECT_EQ(bytesRoundTrip(png).encoding, ImageEncoding::kPng);
  EXPECT_EQ(bytesRoundTrip(png).data, png.data);
  ASSERT_TRUE(toMessage(png, &m, &error));
  EXPECT_EQ(m.encoding, camera_image_t::PNG);
}

TEST(Translation, MarkersTruth) {
  const MarkersTruth v = sampleMarkersTruth();
  markers_truth_t m;
  std::string error;
  ASSERT_TRUE(toMessage(v, &m, &error)) << error;
  expectHeader(m.header, v.header);
  EXPECT_EQ(m.tick, 13);
  EXPECT_EQ(m.num_markers, 2);
  EXPECT_EQ(m.r, (std::vector<std::vector<double>>{{1.1, 1.2, 1.3}, {2.1, 2.2, 2.3}}));
  EXPECT_EQ(m.s, (std::vector<std::vector<double>>{{301.5, 202.5}, {303.5, 204.5}}));
  EXPECT_EQ(m.visible, (std::vector<int8_t>{1, 0}));

  MarkersTruth back;
  ASSERT_TRUE(fromMessage(m, &back, &error)) << error;
  for (const MarkersTruth& b : {back, bytesRoundTrip(v)}) {
    expectHeader(b.header, v.header);
    EXPECT_EQ(b.tick, v.tick);
    EXPECT_EQ(b.r, v.r);
    EXPECT_EQ(b.s, v.s);
    EXPECT_EQ(b.visible, v.visible);
  }
}

TEST(Translation, FeaturePoints) {
  const FeaturePoints v = sampleFeaturePoints();
  feature_points_t m;
  std::string error;
  ASSERT_TRUE(toMessage(v, &m, &error)) << error;
  expectHeader(m.header, v.header);
  EXPECT_EQ(m.tick, 14);
  EXPECT_EQ(m.capture_utime, 1'700'000'000'000'444);
  EXPECT_EQ(m.num_markers, 3);
  EXPECT_EQ(m.s, (std::vector<std::vector<double>>{{10.5, 20.5}, {30.5, 40.5}, {50.5, 60.5}}));
  EXPECT_EQ(m.valid, (std::vector<int8_t>{1, 0, 1}));

  FeaturePoints back;
  ASSERT_TRUE(fromMessage(m, &back, &error)) << error;
  for (const FeaturePoints& b : {back, bytesRoundTrip(v)}) {
    expectHeader(b.header, v.header);
    EXPECT_EQ(b.tick, v.tick);
    EXPECT_EQ(b.capture_utime, v.capture_utime);
    EXPECT_EQ(b.s, v.s);
    EXPECT_EQ(b.valid, v.valid);
  }
}

TEST(Translation, JacobianEstimate) {
  const JacobianEstimate v = sampleJacobian();
  jacobian_t m;
  std::string error;
  ASSERT_TRUE(toMessage(v, &m, &error)) << error;
  expectHeader(m.header, v.header);
  EXPECT_EQ(m.tick, 15);
  EXPECT_EQ(m.capture_utime, 1'700'000'000'000'555);
  EXPECT_EQ(m.estimator, "broyden");
  EXPECT_EQ(m.num_dof, 3);
  EXPECT_EQ(m.point_rows, 4);
  EXPECT_EQ(m.point_jacobian,
            (std::vector<std::vector<double>>{{1, 2, 3}, {4, 5, 6}, {7, 8, 9}, {10, 11, 12}}));
  EXPECT_EQ(m.deformation_rows, 2);
  EXPECT_EQ(m.deformation_jacobian, (std::vector<std::vector<double>>{{-1, -2, -3}, {-4, -5, -6}}));

  JacobianEstimate back;
  ASSERT_TRUE(fromMessage(m, &back, &error)) << error;
  for (const JacobianEstimate& b : {back, bytesRoundTrip(v)}) {
    expectHeader(b.header, v.header);
    EXPECT_EQ(b.tick, v.tick);
    EXPECT_EQ(b.capture_utime, v.capture_utime);
    EXPECT_EQ(b.estimator, v.estimator);
    EXPECT_EQ(b.point, v.point);
    EXPECT_EQ(b.deformation, v.deformation);
  }

  JacobianEstimate only_point = v;  // "and/or": an empty block is allowed
  only_point.deformation.resize(0, 3);
  EXPECT_EQ(bytesRoundTrip(only_point).deformation.rows(), 0);
  EXPECT_EQ(bytesRoundTrip(only_point).point, v.point);
}

TEST(Translation, Command) {
  const Command v = sampleCommand();
  command_t m;
  std::string error;
  ASSERT_TRUE(toMessage(v, &m, &error)) << error;
  expectHeader(m.header, v.header);
  EXPECT_EQ(m.tick, 16);
  EXPECT_EQ(m.num_dof, 3);
  EXPECT_EQ(m.v, (std::vector<double>{0.061, -0.062, 0.063}));
  EXPECT_EQ(m.v_saturated, (std::vector<int8_t>{1, 0, 1}));
  EXPECT_EQ(m.num_joints, 6);
  EXPECT_EQ(m.omega, (std::vector<double>{0.71, 0.72, 0.73, 0.74, 0.75, 0.76}));
  EXPECT_EQ(m.omega_saturated, (std::vector<int8_t>{0, 1, 0, 0, 1, 1}));
  EXPECT_EQ(m.status, command_t::STALE_INPUT);

  Command back;
  ASSERT_TRUE(fromMessage(m, &back, &error)) << error;
  for (const Command& b : {back, bytesRoundTrip(v)}) {
    expectHeader(b.header, v.header);
    EXPECT_EQ(b.tick, v.tick);
    EXPECT_EQ(b.v, v.v);
    EXPECT_EQ(b.v_saturated, v.v_saturated);
    EXPECT_EQ(b.omega, v.omega);
    EXPECT_EQ(b.omega_saturated, v.omega_saturated);
    EXPECT_EQ(b.status, v.status);
  }
}

TEST(Translation, DeformationState) {
  const DeformationState v = sampleDeformation();
  deformation_t m;
  std::string error;
  ASSERT_TRUE(toMessage(v, &m, &error)) << error;
  expectHeader(m.header, v.header);
  EXPECT_EQ(m.tick, 17);
  EXPECT_EQ(m.num_features, 2);
  EXPECT_EQ(m.y, (std::vector<double>{1.1, 1.2}));
  EXPECT_EQ(m.y_desired, (std::vector<double>{2.1, 2.2}));
  EXPECT_EQ(m.dy, (std::vector<double>{-1.0, -1.01}));
  EXPECT_EQ(m.m, (std::vector<double>{3.1, 3.2}));
  EXPECT_EQ(m.ydot, (std::vector<double>{4.1, 4.2}));
  EXPECT_EQ(m.phase, deformation_t::SERVO);
  EXPECT_EQ(m.num_dof, 3);
  EXPECT_EQ(m.jacobian_rows, 2);
  EXPECT_EQ(m.jacobian, (std::vector<std::vector<double>>{{5.1, 5.2, 5.3}, {6.1, 6.2, 6.3}}));

  DeformationState back;
  ASSERT_TRUE(fromMessage(m, &back, &error)) << error;
  for (const DeformationState& b : {back, bytesRoundTrip(v)}) {
    expectHeader(b.header, v.header);
    EXPECT_EQ(b.tick, v.tick);
    EXPECT_EQ(b.y, v.y);
    EXPECT_EQ(b.y_desired, v.y_desired);
    EXPECT_EQ(b.dy, v.dy);
    EXPECT_EQ(b.m, v.m);
    EXPECT_EQ(b.ydot, v.ydot);
    EXPECT_EQ(b.phase, RunPhase::kServo);
    EXPECT_EQ(b.J, v.J);
  }
  // A law without a J-hat yet: 0 rows, and back.
  DeformationState none = v;
  none.J.resize(0, kDof);
  ASSERT_TRUE(toMessage(none, &m, &error)) << error;
  EXPECT_EQ(m.jacobian_rows, 0);
  EXPECT_EQ(bytesRoundTrip(none).J.rows(), 0);
  // Neither h nor 0 rows, or not finite: refused, naming the field.
  none.J = DeformationJacobian::Ones(3, kDof);
  EXPECT_FALSE(toMessage(none, &m, &error));
  EXPECT_NE(error.find("DeformationState.J"), std::string::npos) << error;
  none.J = DeformationJacobian::Constant(2, kDof, std::nan(""));
  EXPECT_FALSE(toMessage(none, &m, &error));
  EXPECT_NE(error.find("DeformationState.J"), std::string::npos) << error;
  ASSERT_TRUE(toMessage(v, &m, &error)) << error;
  m.jacobian[1].pop_back();
  EXPECT_FALSE(fromMessage(m, &back, &error));
  EXPECT_NE(error.find("deformation_t.jacobian"), std::string::npos) << error;
  m.jacobian[1].push_back(6.3);
  // A phase outside INIT, SERVO, FINAL does not decode.
  m.phase = 7;
  EXPECT_FALSE(fromMessage(m, &back, &error));
  EXPECT_NE(error.find("phase"), std::string::npos) << error;
}

TEST(Translation, Tick) {
  const Tick v = sampleTick();
  tick_t m;
  std::string error;
  ASSERT_TRUE(toMessage(v, &m, &error)) << error;
  expectHeader(m.header, v.header);
  EXPECT_EQ(m.tick, 18);
  EXPECT_EQ(m.sim_utime, 72'000);
  EXPECT_EQ(m.period_us, 4000);
  EXPECT_EQ(m.mode, tick_t::REALTIME);

  Tick back;
  ASSERT_TRUE(fromMessage(m, &back, &error)) << error;
  for (const Tick& b : {back, bytesRoundTrip(v)}) {
    expectHeader(b.header, v.header);
    EXPECT_EQ(b.tick, v.tick);
    EXPECT_EQ(b.sim_utime, v.sim_utime);
    EXPECT_EQ(b.period_us, v.period_us);
    EXPECT_EQ(b.mode, v.mode);
  }
}

TEST(Translation, ProcessStatus) {
  const ProcessStatus v = sampleStatus();
  status_t m;
  std::string error;
  ASSERT_TRUE(toMessage(v, &m, &error)) << error;
  expectHeader(m.header, v.header);
  EXPECT_EQ(m.process, "estimate");
  EXPECT_EQ(m.pid, 4242);
  EXPECT_EQ(m.state, status_t::FAILED);
  EXPECT_EQ(m.tick, 19);
  EXPECT_EQ(m.deadline_misses, 3);
  EXPECT_EQ(m.messages_dropped, 5);
  EXPECT_EQ(m.detail, "inputs stale");

  ProcessStatus back;
  ASSERT_TRUE(fromMessage(m, &back, &error)) << error;
  for (const ProcessStatus& b : {back, bytesRoundTrip(v)}) {
    expectHeader(b.header, v.header);
    EXPECT_EQ(b.process, v.process);
    EXPECT_EQ(b.pid, v.pid);
    EXPECT_EQ(b.state, v.state);
    EXPECT_EQ(b.tick, v.tick);
    EXPECT_EQ(b.deadline_misses, v.deadline_misses);
    EXPECT_EQ(b.messages_dropped, v.messages_dropped);
    EXPECT_EQ(b.detail, v.detail);
  }
}

// ---- values that must not be sent

TEST(Validation, RefusesNaNInACommand) {
  Command v = sampleCommand();
  v.v(1) = std::numeric_limits<double>::quiet_NaN();
  command_t m;
  std::string error;
  EXPECT_FALSE(toMessage(v, &m, &error));
  EXPECT_NE(error.find("Command.v"), std::string::npos) << error;

  v = sampleCommand();
  v.omega(4) = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(toMessage(v, &m, &error));
  EXPECT_NE(error.find("omega"), std::string::npos) << error;
}

TEST(Validation, RefusesMismatchedSizesNamingTheField) {
  std::string error;
  RobotState r = sampleRobotState();
  r.qdot.resize(5);
  robot_state_t rm;
  EXPECT_FALSE(toMessage(r, &rm, &error));
  EXPECT_NE(error.find("RobotState.qdot"), std::string::npos) << error;

  FeaturePoints f = sampleFeaturePoints();
  f.valid.push_back(1);
  feature_points_t fm;
  EXPECT_FALSE(toMessage(f, &fm, &error));
  EXPECT_NE(error.find("FeaturePoints.valid"), std::string::npos) << error;

  CameraImage c = sampleCameraImage();
  c.data.pop_back();
  camera_image_t cm;
  EXPECT_FALSE(toMessage(c, &cm, &error));
  EXPECT_NE(error.find("CameraImage.data"), std::string::npos) << error;

  DeformationState d = sampleDeformation();
  d.m.resize(3);
  deformation_t dm;
  EXPECT_FALSE(toMessage(d, &dm, &error));
  EXPECT_NE(error.find("DeformationState.m"), std::string::npos) << error;

  JacobianEstimate j = sampleJacobian();
  j.point.resize(3, 3);
  j.point.setOnes();
  jacobian_t jm;
  EXPECT_FALSE(toMessage(j, &jm, &error));
  EXPECT_NE(error.find("2k rows"), std::string::npos) << error;

  RobotState q = sampleRobotState();
  q.ee_orientation.coeffs() *= 2.0;
  EXPECT_FALSE(toMessage(q, &rm, &error));
  EXPECT_NE(error.find("unit quaternion"), std::string::npos) << error;
}

TEST(Validation, RefusesAMessageWhoseCountsDisagree) {
  feature_points_t m;
  std::string error;
  ASSERT_TRUE(toMessage(sampleFeaturePoints(), &m, &error));
  m.num_markers = 2;  // arrays still hold 3
  FeaturePoints out;
  EXPECT_FALSE(fromMessage(m, &out, &error));
  EXPECT_NE(error.find("num_markers"), std::string::npos) << error;

  robot_state_t r;
  ASSERT_TRUE(toMessage(sampleRobotState(), &r, &error));
  r.num_dof = 6;
  r.x.resize(6);
  r.xdot.resize(6);
  RobotState rs;
  EXPECT_FALSE(fromMessage(r, &rs, &error));
  EXPECT_NE(error.find("num_dof"), std::string::npos) << error;

  command_t c;
  ASSERT_TRUE(toMessage(sampleCommand(), &c, &error));
  c.status = 7;
  Command cs;
  EXPECT_FALSE(fromMessage(c, &cs, &error));
  EXPECT_NE(error.find("Command.status"), std::string::npos) << error;
}

// A control tick encodes and decodes its messages without touching the heap once the sizes
// are known.
TEST(Translation, StableSizesDoNotAllocate) {
  if (!allocationCountingAvailable()) GTEST_SKIP() << "allocation counting off under ASan";
  const FeaturePoints f = sampleFeaturePoints();
  const Command c = sampleCommand();
  const JacobianEstimate j = sampleJacobian();
  feature_points_t fm;
  command_t cm;
  jacobian_t jm;
  std::vector<std::uint8_t> fb, cb, jb;
  FeaturePoints fo;
  Command co;
  JacobianEstimate jo;
  auto tick = [&] {
    bool ok = encode(f, &fm, &fb, nullptr) && encode(c, &cm, &cb, nullptr) &&
              encode(j, &jm, &jb, nullptr);
    ok = ok && decode(fb.data(), fb.size(), &fm, &fo, nullptr) == DecodeResult::kOk;
    ok = ok && decode(cb.data(), cb.size(), &cm, &co, nullptr) == DecodeResult::kOk;
    ok = ok && decode(jb.data(), jb.size(), &jm, &jo, nullptr) == DecodeResult::kOk;
    return ok;
  };
  ASSERT_TRUE(tick());  // warm-up sizes the buffers
  AllocationCounter counter;
  ASSERT_TRUE(tick());
  EXPECT_EQ(counter.count(), 0);
}

}  // namespace
}  // namespace deformservo::testing
