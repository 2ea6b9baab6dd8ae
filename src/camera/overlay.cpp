#include <cmath>

#include <opencv2/imgproc.hpp>

#include <deformservo/camera/overlay.hpp>
#include <deformservo/core/check.hpp>

namespace deformservo {

void toColor(const cv::Mat& image, cv::Mat& bgr) {
  if (image.type() == CV_8UC1) {
    cv::cvtColor(image, bgr, cv::COLOR_GRAY2BGR);
  } else {
    DS_REQUIRE(image.type() == CV_8UC3, "toColor", "expected a CV_8UC1 or CV_8UC3 image");
    image.copyTo(bgr);
  }
}

namespace {

constexpr int kShift = 4;  // sub-pixel drawing: 1/16 px

bool pixelOf(const VecX& s, const MarkerMask* valid, int i, cv::Point& p) {
  if (!markerValid(valid, i)) return false;
  const double u = s(2 * i), v = s(2 * i + 1);
  if (!std::isfinite(u) || !std::isfinite(v) || std::abs(u) > 1e6 || std::abs(v) > 1e6)
    return false;
  p = cv::Point(static_cast<int>(std::lround(u * (1 << kShift))),
                static_cast<int>(std::lround(v * (1 << kShift))));
  return true;
}

void drawSet(cv::Mat& bgr, const VecX& s, const MarkerMask* valid, const cv::Scalar& color,
             const OverlayStyle& style) {
  const int k = static_cast<int>(s.size() / 2);
  for (const auto& [a, b] : style.lines) {
    DS_REQUIRE(a >= 0 && b >= 0 && a < k && b < k, "drawFeatureOverlay",
               describe("line (", a, ", ", b, ") names a marker outside 0..", k - 1));
    cv::Point pa, pb;
    if (pixelOf(s, valid, a, pa) && pixelOf(s, valid, b, pb))
      cv::line(bgr, pa, pb, color, style.thickness, cv::LINE_AA, kShift);
  }
  for (int i = 0; i < k; ++i) {
    cv::Point p;
    if (pixelOf(s, valid, i, p))
      cv::circle(bgr, p, style.circle_radius << kShift, color, style.thickness, cv::LINE_AA,
                 kShift);
  }
}

}  // namespace

void drawFeatureOverlay(cv::Mat& bgr, const VecX& s, const MarkerMask* valid, const VecX& s_star,
                        const OverlayStyle& style) {
  DS_REQUIRE(bgr.type() == CV_8UC3, "drawFeatureOverlay", "expected a CV_8UC3 image");
  DS_REQUIRE(s.size() % 2 == 0 && s_star.size() % 2 == 0, "drawFeatureOverlay",
             "s and s_star hold 2 entries per marker");
  DS_REQUIRE(valid == nullptr || valid->empty() ||
                 static_cast<Eigen::Index>(valid->size()) * 2 == s.size(),
             "drawFeatureOverlay", "the mask needs one flag per marker of s");
  DS_REQUIRE(style.circle_radius > 0 && style.thickness > 0, "OverlayStyle",
             "circle_radius and thickness must be positive");
  if (s_star.size() > 0) drawSet(bgr, s_star, nullptr, style.target_color, style);
  if (s.size() > 0) drawSet(bgr, s, valid, style.feature_color, style);
}

}  // namespace deformservo
