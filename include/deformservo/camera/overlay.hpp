#pragma once
// Feature overlays for the experiment videos: measured features in red, targets in green,
// drawn over a colour copy of the camera image.

#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include <deformservo/core/types.hpp>

namespace deformservo {

struct OverlayStyle {
  cv::Scalar feature_color{0, 0, 255};  ///< BGR red
  cv::Scalar target_color{0, 255, 0};   ///< BGR green
  int circle_radius = 6;                ///< px
  int thickness = 1;                    ///< px
  /// Marker pairs joined by a line (e.g. the line-angle features of eqs 63 and 66).
  std::vector<std::pair<int, int>> lines;
};

/// Grey (CV_8UC1) or colour (CV_8UC3) image -> colour copy in `bgr` (CV_8UC3).
void toColor(const cv::Mat& image, cv::Mat& bgr);

/// Draws targets s* (green, 2k px) first, then features s (red, 2k px) over `bgr` (CV_8UC3):
/// a circle per marker and the style's lines between marker pairs. Invalid markers (mask 0)
/// and non-finite pixels are skipped; a line needs both ends. Either vector may be empty.
/// Throws std::invalid_argument on an odd size, a wrong image type or a pair out of range.
void drawFeatureOverlay(cv::Mat& bgr, const VecX& s, const MarkerMask* valid, const VecX& s_star,
                        const OverlayStyle& style = {});

}  // namespace deformservo
