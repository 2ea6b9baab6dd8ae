// The per-tick trace: header, one row per tick that reads back to the values written, sizes
// checked, no allocation per row.

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <deformservo/experiment/trace_writer.hpp>

#include "experiment/synthetic_run.hpp"
#include "support/alloc_counter.hpp"

namespace deformservo {
namespace {

std::vector<std::vector<std::string>> readCsv(const std::string& path) {
  std::ifstream f(path);
  std::vector<std::vector<std::string>> rows;
  std::string line;
  while (std::getline(f, line)) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    rows.push_back(cells);
  }
  return rows;
}

std::string tempPath(const std::string& name) { return ::testing::TempDir() + "/" + name; }

TEST(TraceWriter, OneRowPerTickThatReadsBack) {
  const std::string path = tempPath("trace_test.csv");
  {
    TraceWriter w(path, 1, 2);
    testing::syntheticRun([&](const TickRecord& r, const TickExtras&) { w.add(r); },
                          [](double, const VecX&) {});
    EXPECT_EQ(w.rows(), 7);
    w.close();
  }
  const auto rows = readCsv(path);
  ASSERT_EQ(rows.size(), 8u);
  const std::vector<std::string> header{"t",    "phase", "x_0",    "x_1",       "x_2",
                                        "v_0",  "v_1",   "v_2",    "y_0",       "y_1",
                                        "dy_0", "dy_1",  "ydot_0", "ydot_1",    "m_0",
                                        "m_1",  "s_0",   "s_1",    "saturated", "rank_deficient"};
  EXPECT_EQ(rows[0], header);
  EXPECT_EQ(TraceWriter::columns(1, 2), header);
  for (std::size_t i = 1; i < rows.size(); ++i) ASSERT_EQ(rows[i].size(), header.size()) << i;
  // Row 3: the first servo tick, t = 0, v = (1, 2, 2), dy = (3, 4), m = (1, 0), saturated.
  const auto& r = rows[3];
  EXPECT_EQ(r[1], "servo");
  EXPECT_EQ(rows[1][1], "init");
  EXPECT_DOUBLE_EQ(std::stod(r[0]), 0.0);
  EXPECT_DOUBLE_EQ(std::stod(r[2]), 0.1);
  EXPECT_DOUBLE_EQ(std::stod(r[4]), 0.3);
  EXPECT_DOUBLE_EQ(std::stod(r[6]), 2.0);
  EXPECT_DOUBLE_EQ(std::stod(r[10]), 3.0);
  EXPECT_DOUBLE_EQ(std::stod(r[11]), 4.0);
  EXPECT_DOUBLE_EQ(std::stod(r[14]), 1.0);
  EXPECT_DOUBLE_EQ(std::stod(r[16]), 320.0);
  EXPECT_EQ(r[18], "1");
  EXPECT_EQ(r[19], "0");
  EXPECT_EQ(rows[7][12], "nan") << "the NaN ydot of the last tick";
  EXPECT_EQ(rows[4][19], "1") << "rank deficient on the second servo tick";
}

TEST(TraceWriter, FullPrecisionRoundTrip) {
  const std::string path = tempPath("trace_precision.csv");
  {
    TraceWriter w(path, 1, 1);
    const Vec3 x(1.0 / 3.0, -2e-17, 12345.678901234567);
    const VecX s = VecX::Constant(2, 0.1), y = VecX::Constant(1, -1.0 / 7.0);
    const DeformationJacobian J = DeformationJacobian::Zero(1, 3);
    w.add({1e-3, ServoPhase::kServo, x, x, s, y, y, y, y, J, false, false});
  }
  const auto rows = readCsv(path);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(std::stod(rows[1][2]), 1.0 / 3.0);
  EXPECT_EQ(std::stod(rows[1][3]), -2e-17);
  EXPECT_EQ(std::stod(rows[1][4]), 12345.678901234567);
  EXPECT_EQ(std::stod(rows[1][8]), -1.0 / 7.0);
}

TEST(TraceWriter, RejectsBadSizesAndPaths) {
  EXPECT_THROW(TraceWriter(tempPath("x.csv"), 0, 1), std::invalid_argument);
  try {
    TraceWriter w("/nonexistent-dir/trace.csv", 1, 1);
    FAIL() << "expected std::runtime_error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-dir/trace.csv"), std::string::npos);
  }
  TraceWriter w(tempPath("sizes.csv"), 2, 1);
  const Vec3 x = Vec3::Zero();
  const VecX s = VecX::Zero(2), y = VecX::Zero(1);  // s should be 2k = 4
  const DeformationJacobian J = DeformationJacobian::Zero(1, 3);
  EXPECT_THROW(w.add({0.0, ServoPhase::kServo, x, x, s, y, y, y, y, J, false, false}),
               std::invalid_argument);
  w.close();
  const VecX s4 = VecX::Zero(4);
  EXPECT_THROW(w.add({0.0, ServoPhase::kServo, x, x, s4, y, y, y, y, J, false, false}),
               std::invalid_argument)
      << "closed";
}

TEST(TraceWriter, AddingARowAllocatesNothing) {
  if (!testing::allocationCountingAvailable()) GTEST_SKIP() << "allocation counting unavailable";
  TraceWriter w(tempPath("alloc.csv"), 3, 2);
  const Vec3 x(0.1, 0.2, 0.3);
  const VecX s = VecX::Constant(6, 123.456789), y = VecX::Constant(2, 1.0 / 3.0);
  const DeformationJacobian J = DeformationJacobian::Zero(2, 3);
  w.add({0.0, ServoPhase::kServo, x, x, s, y, y, y, y, J, false, false});  // stdio's buffer
  testing::AllocationCounter counter;
  for (int i = 0; i < 1000; ++i) {
    w.add({0.004 * i, ServoPhase::kServo, x, x, s, y, y, y, y, J, true, false});
  }
  EXPECT_EQ(counter.count(), 0);
}

}  // namespace
}  // namespace deformservo
