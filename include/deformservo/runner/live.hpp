#pragma once
// What a run gives a live view of each tick (RunOptions::live; view::LiveView shows it).

#include <functional>

#include <opencv2/core/mat.hpp>

#include <deformservo/core/types.hpp>

namespace deformservo::runner {

struct LiveTick {
  double t = 0.0;  ///< s since the servo phase started (negative during the exploration)
  bool servo = false;
  double error_norm = 0.0;         ///< ||Delta y|| (feature units); NaN when not measured
  const VecX* s = nullptr;         ///< 2k px, the tracked markers (mu right, nu down)
  const VecX* s_target = nullptr;  ///< 2k px, the target markers, or null / empty
  const cv::Mat* image = nullptr;  ///< the last camera frame (GRAY8 or BGR), or null
  int width = 0, height = 0;       ///< px, the camera's image
};

/// Called once per control tick; must be quick (the view redraws at its own pace).
using LiveCallback = std::function<void(const LiveTick&)>;

}  // namespace deformservo::runner
