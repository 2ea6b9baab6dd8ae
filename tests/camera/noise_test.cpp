// The renderer's sensor noise against the statistics of independent Gaussian draws: moments and
// tail fractions of a flat image, correlations between neighbouring pixels, between frames and
// along each pixel's time series, and repeatability for a seed.

#include <cmath>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include <deformservo/camera/renderer.hpp>

#include "support/seeded.hpp"

namespace deformservo {
namespace {

constexpr double kBackground = 128.0;

MarkerRenderer flatRenderer(double mean, double sd, std::uint64_t seed) {
  RenderConfig cfg;
  cfg.background_level = kBackground;
  cfg.noise_mean = mean;
  cfg.noise_std = sd;
  cfg.noise_seed = seed;
  return MarkerRenderer(PinholeCamera{}, cfg);  // 640 x 480
}

cv::Mat renderFlat(MarkerRenderer& renderer) {
  cv::Mat img, out;
  renderer.render(std::vector<Vec3>{}, img);
  img.convertTo(out, CV_64F);
  return out;
}

/// Sample correlation of two equally sized CV_64F images.
double correlation(const cv::Mat& a, const cv::Mat& b) {
  cv::Scalar ma, sa, mb, sb;
  cv::meanStdDev(a, ma, sa);
  cv::meanStdDev(b, mb, sb);
  return (a - ma[0]).dot(b - mb[0]) / (static_cast<double>(a.total()) * sa[0] * sb[0]);
}

/// Correlation of a with b displaced by (dx, dy) px: pixel (u, v) of a against (u + dx, v + dy).
double shiftedCorrelation(const cv::Mat& a, const cv::Mat& b, int dx, int dy) {
  const int w = a.cols - std::abs(dx), h = a.rows - std::abs(dy);
  const cv::Rect ra(std::max(0, -dx), std::max(0, -dy), w, h);
  const cv::Rect rb(std::max(0, dx), std::max(0, dy), w, h);
  return correlation(a(ra), b(rb));
}

TEST(RendererNoise, MomentsAndTailsAreGaussianWithTheConfiguredMeanAndStd) {
  DS_SEEDED_RNG(rng);
  constexpr int kFrames = 4;
  for (const auto& [mean, sd] : {std::pair{0.0, 2.0}, std::pair{1.5, 5.0}, std::pair{-3.0, 12.0}}) {
    MarkerRenderer renderer = flatRenderer(mean, sd, rng());
    double n = 0, s1 = 0, s2 = 0, s3 = 0, s4 = 0;
    std::vector<double> within(4, 0.0);  // |x - centre| <= k sd, k = 1..3
    const double centre = kBackground + mean;
    for (int f = 0; f < kFrames; ++f) {
      const cv::Mat img = renderFlat(renderer);
      for (int v = 0; v < img.rows; ++v)
        for (int u = 0; u < img.cols; ++u) {
          const double d = img.at<double>(v, u) - centre;
          n += 1;
          s1 += d;
          s2 += d * d;
          s3 += d * d * d;
          s4 += d * d * d * d;
          for (int k = 1; k <= 3; ++k)
            if (std::abs(d) <= k * sd) within[static_cast<std::size_t>(k)] += 1;
        }
    }
    const double m = s1 / n;
    const double var = s2 / n - m * m;
    // Rounding to 8 bits adds a uniform error of variance 1/12.
    const double expected_var = sd * sd + 1.0 / 12.0;
    EXPECT_NEAR(m, 0.0, 5 * sd / std::sqrt(n) + 1e-3) << "mean " << mean << " sd " << sd;
    EXPECT_NEAR(std::sqrt(var), std::sqrt(expected_var), 0.005 * sd)
        << "mean " << mean << " sd " << sd;
    // Third and fourth standardised moments of a normal: 0 and 3 (sample std ~sqrt(6/n),
    // sqrt(24/n)).
    const double skew = (s3 / n) / std::pow(s2 / n, 1.5);
    const double kurt = (s4 / n) / ((s2 / n) * (s2 / n));
    EXPECT_NEAR(skew, 0.0, 0.015) << "sd " << sd;
    EXPECT_NEAR(kurt, 3.0, 0.03) << "sd " << sd;
    if (sd >= 10.0) {
      // Integer centre: |x - centre| <= k sd holds when |z| < (floor(k sd) + 1/2) / sd.
      for (int k = 1; k <= 3; ++k) {
        const double p = std::erf((std::floor(k * sd) + 0.5) / (sd * std::sqrt(2.0)));
        const double got = within[static_cast<std::size_t>(k)] / n;
        EXPECT_NEAR(got, p, 5 * std::sqrt(p * (1 - p) / n) + 1e-4) << k << " sd";
      }
    }
    std::printf(
        "[  STATS   ] mean %.1f sd %.1f: measured mean %+.4f std %.4f skew %+.4f kurt %.4f\n", mean,
        sd, m, std::sqrt(var), skew, kurt);
  }
}

TEST(RendererNoise, NeighbouringPixelsAreUncorrelated) {
  DS_SEEDED_RNG(rng);
  MarkerRenderer renderer = flatRenderer(0.0, 5.0, rng());
  double worst = 0.0;
  for (int f = 0; f < 3; ++f) {
    const cv::Mat img = renderFlat(renderer);
    // ~300k pairs: a correlation's sample std is ~0.0018.
    for (const auto& [dx, dy] : {std::pair{1, 0}, std::pair{2, 0}, std::pair{0, 1}, std::pair{0, 2},
                                 std::pair{1, 1}, std::pair{-1, 1}}) {
      const double c = shiftedCorrelation(img, img, dx, dy);
      worst = std::max(worst, std::abs(c));
      EXPECT_LT(std::abs(c), 0.01) << "frame " << f << " displacement (" << dx << ", " << dy << ")";
    }
  }
  std::printf("[  STATS   ] worst neighbour correlation %.4f\n", worst);
}

TEST(RendererNoise, FramesAreUncorrelatedPixelByPixelAndUnderSmallShifts) {
  DS_SEEDED_RNG(rng);
  MarkerRenderer renderer = flatRenderer(0.0, 5.0, rng());
  std::vector<cv::Mat> frames;
  for (int f = 0; f < 12; ++f) frames.push_back(renderFlat(renderer));
  double worst = 0.0;
  // The same pixel in frames 1 to 11 apart (longer than the noise takes to repeat a frame's
  // worth of draws), and frame t + 1 against frame t displaced by up to 2 px.
  for (std::size_t lag = 1; lag < frames.size(); ++lag) {
    const double c = correlation(frames[0], frames[lag]);
    worst = std::max(worst, std::abs(c));
    EXPECT_LT(std::abs(c), 0.01) << "frames 0 and " << lag;
  }
  for (std::size_t t = 0; t + 1 < 4; ++t)
    for (int dy = -2; dy <= 2; ++dy)
      for (int dx = -2; dx <= 2; ++dx) {
        const double c = shiftedCorrelation(frames[t], frames[t + 1], dx, dy);
        worst = std::max(worst, std::abs(c));
        EXPECT_LT(std::abs(c), 0.01)
            << "frames " << t << ", " << t + 1 << " displaced (" << dx << ", " << dy << ")";
      }
  std::printf("[  STATS   ] worst frame-to-frame correlation %.4f\n", worst);
}

TEST(RendererNoise, EachPixelsTimeSeriesIsWhiteWithTheConfiguredStd) {
  DS_SEEDED_RNG(rng);
  constexpr double kSd = 5.0;
  constexpr int kT = 120;
  MarkerRenderer renderer = flatRenderer(0.0, kSd, rng());
  cv::Mat prev = renderFlat(renderer) - kBackground;
  cv::Mat sum = prev.clone(), sum2 = prev.mul(prev), lag1 = cv::Mat::zeros(prev.size(), CV_64F);
  for (int t = 1; t < kT; ++t) {
    const cv::Mat x = renderFlat(renderer) - kBackground;
    sum += x;
    sum2 += x.mul(x);
    lag1 += x.mul(prev);
    prev = x;
  }
  const double T = kT;
  const double npx = static_cast<double>(sum.total());
  // Per pixel over time: the variance is the sensor's (no fixed pattern soaks it up), the
  // temporal means scatter only as sd / sqrt(T) (no fixed-pattern noise), and successive values
  // are uncorrelated.
  const cv::Mat tmean = sum / T;
  const double tvar = cv::mean(sum2 / T - tmean.mul(tmean))[0] * T / (T - 1);
  EXPECT_NEAR(std::sqrt(tvar), std::sqrt(kSd * kSd + 1.0 / 12.0), 0.01 * kSd);
  cv::Scalar mm, ms;
  cv::meanStdDev(tmean, mm, ms);
  EXPECT_NEAR(ms[0], std::sqrt((kSd * kSd + 1.0 / 12.0) / T), 0.03 * kSd / std::sqrt(T));
  const double r1 = cv::sum(lag1)[0] / (npx * (T - 1)) / (kSd * kSd);
  EXPECT_LT(std::abs(r1), 0.0015);  // sample std ~1 / sqrt(npx T) = 1.7e-4
  std::printf("[  STATS   ] temporal std %.4f, spread of temporal means %.4f, lag-1 %.5f\n",
              std::sqrt(tvar), ms[0], r1);
}

TEST(RendererNoise, RowsCrossedByMarkersCarryTheSameNoise) {
  // Two discs of 300 px centred left and right of the image span every row (those rows are
  // blended in floating point); between them, columns 100 to 540 show the background.
  DS_SEEDED_RNG(rng);
  constexpr double kSd = 5.0;
  RenderConfig cfg;
  cfg.background_level = kBackground;
  cfg.noise_std = kSd;
  cfg.noise_seed = rng();
  const CameraPose pose = CameraPose::lookAt(Vec3(0, 0, 1), Vec3::Zero(), Vec3::UnitY());
  MarkerRenderer renderer(PinholeCamera({800, 800, 319.5, 239.5, 640, 480}, {}, pose), cfg);
  const std::vector<Vec3> markers{{-0.7, 0, 0}, {0.7, 0, 0}};
  const std::vector<double> radii{0.375, 0.375};
  SceneView view;
  view.markers = &markers;
  view.radii = &radii;
  const cv::Rect band(100, 0, 441, 480);
  std::vector<cv::Mat> frames;
  double n = 0, s1 = 0, s2 = 0, s4 = 0;
  for (int f = 0; f < 4; ++f) {
    cv::Mat img, x;
    renderer.render(view, img);
    ASSERT_EQ(renderer.truth().drawn, (MarkerMask{1, 1}));
    ASSERT_LT(img.at<std::uint8_t>(240, 2), 60);
    ASSERT_LT(img.at<std::uint8_t>(240, 637), 60);
    img(band).convertTo(x, CV_64F);
    x -= kBackground;
    n += static_cast<double>(x.total());
    s1 += cv::sum(x)[0];
    s2 += cv::sum(x.mul(x))[0];
    s4 += cv::sum(x.mul(x).mul(x.mul(x)))[0];
    frames.push_back(x);
  }
  const double m = s1 / n, var = s2 / n - m * m;
  EXPECT_NEAR(m, 0.0, 5 * kSd / std::sqrt(n) + 1e-3);
  EXPECT_NEAR(std::sqrt(var), std::sqrt(kSd * kSd + 1.0 / 12.0), 0.005 * kSd);
  EXPECT_NEAR((s4 / n) / ((s2 / n) * (s2 / n)), 3.0, 0.03);
  for (const auto& [dx, dy] : {std::pair{1, 0}, std::pair{0, 1}, std::pair{1, 1}})
    EXPECT_LT(std::abs(shiftedCorrelation(frames[0], frames[0], dx, dy)), 0.01)
        << "displacement (" << dx << ", " << dy << ")";
  for (std::size_t t = 0; t + 1 < frames.size(); ++t)
    EXPECT_LT(std::abs(correlation(frames[t], frames[t + 1])), 0.01)
        << "frames " << t << ", " << t + 1;
}

TEST(RendererNoise, TheSeedDeterminesTheFrames) {
  DS_SEEDED_RNG(rng);
  const std::uint64_t seed = rng();
  MarkerRenderer a = flatRenderer(0.5, 3.0, seed), b = flatRenderer(0.5, 3.0, seed);
  MarkerRenderer other = flatRenderer(0.5, 3.0, seed + 1);
  std::vector<cv::Mat> first;
  for (int f = 0; f < 3; ++f) {
    first.push_back(renderFlat(a));
    const cv::Mat same = renderFlat(b);
    EXPECT_EQ(cv::norm(first.back(), same, cv::NORM_INF), 0.0) << "frame " << f;
    const cv::Mat different = renderFlat(other);
    EXPECT_GT(cv::norm(first.back(), different, cv::NORM_L1), 0.0) << "frame " << f;
    EXPECT_LT(std::abs(correlation(first.back(), different)), 0.01) << "frame " << f;
  }
  // reseed restarts the sequence of a renderer that has already drawn frames.
  a.reseed(seed);
  for (int f = 0; f < 3; ++f)
    EXPECT_EQ(cv::norm(first[static_cast<std::size_t>(f)], renderFlat(a), cv::NORM_INF), 0.0)
        << "frame " << f << " after reseed";
  other.reseed(seed);
  EXPECT_EQ(cv::norm(first[0], renderFlat(other), cv::NORM_INF), 0.0);
}

TEST(RendererNoise, ZeroStdRendersTheSceneUntouched) {
  MarkerRenderer renderer = flatRenderer(0.0, 0.0, 3);
  const cv::Mat img = renderFlat(renderer);
  double lo = 0, hi = 0;
  cv::minMaxLoc(img, &lo, &hi);
  EXPECT_EQ(lo, kBackground);
  EXPECT_EQ(hi, kBackground);
}

}  // namespace
}  // namespace deformservo
