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
cv::Mat texture(int rows, int cols, cv::Point2d d, double noise = 0.0, unsigned seed = 1,
                double contrast = 1.0) {
  cv::Mat m(rows, cols, CV_8UC1);
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, noise > 0 ? noise : 1.0);
  for (int y = 0; y < rows; ++y) {
    for (int x = 0; x < cols; ++x) {
      const double u = x - d.x, v = y - d.y;
      double f = 128 + contrast * (45 * std::sin(0.17 * u + 0.3) * std::cos(0.13 * v - 0.2) +
                                   30 * std::cos(0.05 * u + 0.09 * v));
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

struct Flow {
  std::vector<cv::Point2f> to;
  std::vector<unsigned char> status;
  std::vector<float> err;
};

Flow ours(const cv::Mat& a, const cv::Mat& b, const std::vector<cv::Point2f>& from,
          PyramidalLkConfig c = {}) {
  Flow f;
  PyramidalLk lk(c);
  lk.track(a, b, from, f.to, f.status, f.err);
  return f;
}

Flow opencv(const cv::Mat& a, const cv::Mat& b, const std::vector<cv::Point2f>& from,
            int levels = 2) {
  Flow f;
  const cv::TermCriteria crit(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 0.01);
  cv::calcOpticalFlowPyrLK(a, b, from, f.to, f.status, f.err, cv::Size(15, 15), levels, crit, 0,
                           1e-4);
  return f;
}

// Where OpenCV's rules decide: low contrast near the eigenvalue threshold, a pure edge (G
// singular), windows hanging off the border, an image too small for two levels.
TEST(PyramidalLk, AgreesWithOpenCvWhereItsRulesDecide) {
  {
    SCOPED_TRACE("an edge: G is singular");
    cv::Mat a(120, 160, CV_8UC1, cv::Scalar(60));
    a(cv::Rect(80, 0, 80, 120)).setTo(200);
    const std::vector<cv::Point2f> from = {{80.f, 60.f}, {79.5f, 30.f}};
    const Flow o = ours(a, a, from), c = opencv(a, a, from);
    for (std::size_t i = 0; i < from.size(); ++i) {
      EXPECT_EQ(o.status[i], 0) << i;
      EXPECT_EQ(c.status[i], 0) << i;
    }
  }
  // 0.2 and 0.1 of the texture's contrast put the smallest eigenvalue across OpenCV's
  // threshold (135 and 40 of 140 points kept); the same points must be kept.
  long kept = 0, lost = 0;
  for (const double contrast : {0.3, 0.2, 0.1, 0.07}) {
    SCOPED_TRACE(::testing::Message() << "contrast " << contrast);
    const cv::Mat a = texture(160, 200, {0, 0}, 0.0, 1, contrast);
    const cv::Mat b = texture(160, 200, {1.3, -0.8}, 0.0, 1, contrast);
    const std::vector<cv::Point2f> from = grid(160, 200, 20, 12);
    const Flow o = ours(a, b, from), c = opencv(a, b, from);
    for (std::size_t i = 0; i < from.size(); ++i) {
      EXPECT_EQ(o.status[i], c.status[i]) << "point " << i;
      (o.status[i] ? kept : lost) += 1;
    }
  }
  EXPECT_GT(kept, 140);  // the contrasts straddle the threshold
  EXPECT_GT(lost, 140);
  {
    SCOPED_TRACE("windows off the border");
    const cv::Mat a = texture(120, 160, {0, 0}), b = texture(120, 160, {1.2, 0.7});
    const std::vector<cv::Point2f> from = {
        {2.f, 60.f}, {157.f, 60.f}, {80.f, 1.5f}, {80.f, 117.f}, {3.f, 3.f}};
    const Flow o = ours(a, b, from), c = opencv(a, b, from);
    for (std::size_t i = 0; i < from.size(); ++i) {
      ASSERT_EQ(o.status[i], c.status[i]) << i;
      if (!o.status[i]) continue;
      EXPECT_NEAR(o.to[i].x, c.to[i].x, 0.1) << i;
      EXPECT_NEAR(o.to[i].y, c.to[i].y, 0.1) << i;
    }
  }
  {
    SCOPED_TRACE("50 x 50: one level above the image, not two");
    const cv::Mat a = texture(50, 50, {0, 0}), b = texture(50, 50, {2.6, -1.9});
    const std::vector<cv::Point2f> from = {{25.f, 25.f}, {18.f, 30.f}};
    const Flow o = ours(a, b, from), c = opencv(a, b, from);
    const Flow one = ours(a, b, from, PyramidalLkConfig{15, 1, 20, 0.01, 1e-4});
    for (std::size_t i = 0; i < from.size(); ++i) {
      ASSERT_EQ(o.status[i], 1) << i;
      ASSERT_EQ(c.status[i], 1) << i;
      EXPECT_NEAR(o.to[i].x, c.to[i].x, 0.05) << i;
      EXPECT_NEAR(o.to[i].y, c.to[i].y, 0.05) << i;
      EXPECT_EQ(o.to[i], one.to[i]) << i;  // the same as asking for one level
    }
  }
  for (const int side : {1, 2, 3}) {
    SCOPED_TRACE(::testing::Message() << side << " x " << side);
    const cv::Mat a(side, side, CV_8UC1, cv::Scalar(100));
    const Flow o = ours(a, a, {{0.f, 0.f}, {0.5f, 0.5f}});
    EXPECT_EQ(o.status.size(), 2u);  // a flat image: nothing to track, and no crash
    EXPECT_EQ(o.status[0], 0);
  }
  const Flow huge = ours(texture(50, 50, {0, 0}), texture(50, 50, {0, 0}), {{3e9f, 1.f}});
  EXPECT_EQ(huge.status[0], 0);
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
  c = PyramidalLkConfig{};
  c.max_iterations = 101;
  EXPECT_THROW(PyramidalLk{c}, std::invalid_argument);
  c = PyramidalLkConfig{};
  c.min_eigen = 0.0;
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
