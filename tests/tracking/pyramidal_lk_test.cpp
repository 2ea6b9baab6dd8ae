// PyramidalLk against independent truth: a smooth texture moved by a known sub-pixel shift,
// OpenCV's calcOpticalFlowPyrLK on the same frames, the failure cases, and no allocation once
// warm.

#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/video/tracking.hpp>

#include <deformservo/tracking/pyramidal_lk.hpp>

#include "support/alloc_counter.hpp"
#include "support/seeded.hpp"

namespace deformservo {
namespace {

/// A smooth grey texture with structure in both directions, displaced by d (px): the image
/// of f(x - d).
cv::Mat texture(int rows, int cols, cv::Point2d d, double noise = 0.0, unsigned seed = 1) {
  cv::Mat m(rows, cols, CV_8UC1);
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, noise > 0 ? noise : 1.0);
  for (int y = 0; y < rows; ++y) {
    for (int x = 0; x < cols; ++x) {
      const double u = x - d.x, v = y - d.y;
      double f = 128 + 45 * std::sin(0.17 * u + 0.3) * std::cos(0.13 * v - 0.2) +
                 30 * std::cos(0.05 * u + 0.09 * v);
      if (noise > 0) f += n(rng);
      m.at<unsigned char>(y, x) = cv::saturate_cast<unsigned char>(f);
    }
  }
  return m;
}

std::vector<cv::Point2f> grid(int rows, int cols, int margin, int step) {
  std::vector<cv::Point2f> p;
  for (int y = margin; y < rows - margin; y += step)
    for (int x = margin; x < cols - margin; x += step)
      p.emplace_back(static_cast<float>(x) + 0.3f, static_cast<float>(y) + 0.6f);
  return p;
}

TEST(PyramidalLk, RecoversAKnownSubPixelShift) {
  DS_SEEDED_RNG(rng);
  std::uniform_real_distribution<double> shift(-7.0, 7.0);
  PyramidalLk lk(PyramidalLkConfig{});
  const cv::Mat prev = texture(160, 200, {0, 0});
  const std::vector<cv::Point2f> from = grid(160, 200, 30, 20);
  std::vector<cv::Point2f> to;
  std::vector<unsigned char> status;
  std::vector<float> err;
  for (int c = 0; c < testing::testCases(6); ++c) {
    const cv::Point2d d(shift(rng), shift(rng));
    SCOPED_TRACE(::testing::Message() << "shift " << d);
    lk.track(prev, texture(160, 200, d), from, to, status, err);
    for (std::size_t i = 0; i < from.size(); ++i) {
      ASSERT_EQ(status[i], 1) << "point " << i;
      EXPECT_NEAR(to[i].x, static_cast<double>(from[i].x) + d.x, 0.05) << "point " << i;
      EXPECT_NEAR(to[i].y, static_cast<double>(from[i].y) + d.y, 0.05) << "point " << i;
      EXPECT_LT(err[i], 2.0f) << "point " << i;  // grey levels: the rounding to 8 bits
    }
  }
}

TEST(PyramidalLk, AgreesWithOpenCvsCalcOpticalFlowPyrLk) {
  const cv::Mat prev = texture(160, 200, {0, 0}, 2.0, 1);
  const cv::Mat next = texture(160, 200, {3.4, -2.7}, 2.0, 2);
  const std::vector<cv::Point2f> from = grid(160, 200, 30, 20);
  std::vector<cv::Point2f> ours, theirs;
  std::vector<unsigned char> s_ours, s_theirs;
  std::vector<float> e_ours, e_theirs;
  PyramidalLk lk(PyramidalLkConfig{});
  lk.track(prev, next, from, ours, s_ours, e_ours);
  const cv::TermCriteria crit(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 0.01);
  cv::calcOpticalFlowPyrLK(prev, next, from, theirs, s_theirs, e_theirs, cv::Size(15, 15), 2, crit,
                           0, 1e-4);
  for (std::size_t i = 0; i < from.size(); ++i) {
    ASSERT_EQ(s_ours[i], 1) << i;
    ASSERT_EQ(s_theirs[i], 1) << i;
    EXPECT_NEAR(ours[i].x, theirs[i].x, 0.05) << i;
    EXPECT_NEAR(ours[i].y, theirs[i].y, 0.05) << i;
    EXPECT_NEAR(e_ours[i], e_theirs[i], 0.5) << i;  // the same residual measure
  }
}

TEST(PyramidalLk, FlatWindowsAndPointsOutsideFail) {
  PyramidalLk lk(PyramidalLkConfig{});
  const cv::Mat flat(100, 100, CV_8UC1, cv::Scalar(90));
  std::vector<cv::Point2f> to;
  std::vector<unsigned char> status;
  std::vector<float> err;
  lk.track(flat, flat, {{50.f, 50.f}}, to, status, err);
  EXPECT_EQ(status[0], 0) << "no gradient: G is singular";
  const cv::Mat t = texture(100, 100, {0, 0});
  lk.track(t, t, {{-60.f, 50.f}, {50.f, std::nanf("")}, {50.f, 50.f}}, to, status, err);
  EXPECT_EQ(status[0], 0) << "outside the image";
  EXPECT_EQ(status[1], 0) << "non-finite";
  EXPECT_EQ(status[2], 1);
  EXPECT_NEAR(to[2].x, 50.f, 1e-3);
  EXPECT_NEAR(to[2].y, 50.f, 1e-3);
  EXPECT_THROW(lk.track(t, flat(cv::Rect(0, 0, 50, 50)), {{1.f, 1.f}}, to, status, err),
               std::invalid_argument);
}

TEST(PyramidalLk, ConfigErrorsNameTheField) {
  PyramidalLkConfig c;
  c.window = 4;
  try {
    PyramidalLk lk(c);
    FAIL() << "an even window was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("PyramidalLkConfig.window"), std::string::npos);
  }
  c = PyramidalLkConfig{};
  c.levels = 6;
  EXPECT_THROW(PyramidalLk{c}, std::invalid_argument);
}

TEST(PyramidalLk, AWarmCallAllocatesNothing) {
  if (!testing::allocationCountingAvailable()) GTEST_SKIP() << "allocations not countable here";
  PyramidalLk lk(PyramidalLkConfig{});
  lk.reserve(160, 200);
  const cv::Mat prev = texture(160, 200, {0, 0}), next = texture(160, 200, {2.5, 1.5});
  const std::vector<cv::Point2f> from = grid(160, 200, 30, 20);
  std::vector<cv::Point2f> to;
  std::vector<unsigned char> status;
  std::vector<float> err;
  const std::vector<cv::Point2f> one = {{60.f, 45.f}};
  lk.track(prev, next, from, to, status, err);
  long n = -1;
  {
    testing::AllocationCounter count;
    for (int i = 0; i < 5; ++i) {
      lk.track(prev, next, from, to, status, err);
      lk.track(prev(cv::Rect(10, 10, 120, 90)), next(cv::Rect(10, 10, 120, 90)), one, to, status,
               err);
    }
    n = count.count();
  }
  EXPECT_EQ(n, 0);
}

}  // namespace
}  // namespace deformservo
