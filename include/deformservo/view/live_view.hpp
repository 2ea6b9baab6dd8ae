#pragma once
// A window on a run while it goes (deformservo run --view): ViSP's X display of what the
// camera sees, with the tracked markers and their targets, and a vpPlot of ||Delta y||.

#include <chrono>
#include <memory>
#include <string>

#include <opencv2/core/mat.hpp>

#include <deformservo/core/types.hpp>
#include <deformservo/runner/live.hpp>

class vpDisplay;
class vpPlot;
template <class Type>
class vpImage;
class vpRGBa;

namespace deformservo::view {

/**
 * Two X windows (vpDisplayX): the camera image, width x height px, with red crosses on the
 * tracked markers and green circles on the targets; a vpPlot of log10 ||Delta y|| against
 * the servo time. Redrawn at most 25 times a wall-clock second, so that the run is not slowed
 * by its view. Needs an X server ($DISPLAY; headless: Xvfb).
 */
class LiveView {
 public:
  /// Throws std::runtime_error when $DISPLAY is not set.
  LiveView(int width, int height, const std::string& title);
  ~LiveView();
  LiveView(const LiveView&) = delete;
  LiveView& operator=(const LiveView&) = delete;

  void show(const runner::LiveTick& tick);
  /// Draws the last frame now (the rate limit aside).
  void flush();
  /// What the X server shows of both windows (vpDisplay::getImage), as PNG files:
  /// `stem`.png (the camera window) and `stem`_plot.png. Throws std::runtime_error naming a
  /// file that cannot be written.
  void screenshot(const std::string& stem);

  /// Whether an X display is there to open ($DISPLAY is set).
  static bool available();

 private:
  void draw();

  int width_, height_;
  std::unique_ptr<vpImage<vpRGBa>> image_;
  std::unique_ptr<vpDisplay> display_;
  std::unique_ptr<vpPlot> plot_;
  cv::Mat last_;
  VecX s_, s_target_;
  bool have_frame_ = false;
  double last_plot_t_ = -1e300;
  std::chrono::steady_clock::time_point last_draw_{};
};

}  // namespace deformservo::view
