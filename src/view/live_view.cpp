#include <cmath>
#include <cstdlib>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <visp3/core/vpDisplay.h>
#include <visp3/core/vpImage.h>
#include <visp3/core/vpImagePoint.h>
#include <visp3/gui/vpDisplayX.h>
#include <visp3/gui/vpPlot.h>

#include <deformservo/view/live_view.hpp>

namespace deformservo::view {

namespace {
constexpr auto kRedrawEvery = std::chrono::milliseconds(40);  // 25 Hz

/// A vpRGBa image as a BGR cv::Mat (for imwrite).
cv::Mat toBgr(const vpImage<vpRGBa>& I) {
  cv::Mat out(static_cast<int>(I.getHeight()), static_cast<int>(I.getWidth()), CV_8UC3);
  for (unsigned r = 0; r < I.getHeight(); ++r) {
    for (unsigned c = 0; c < I.getWidth(); ++c) {
      const vpRGBa& p = I[r][c];
      out.at<cv::Vec3b>(static_cast<int>(r), static_cast<int>(c)) = cv::Vec3b(p.B, p.G, p.R);
    }
  }
  return out;
}

void write(const std::string& path, const cv::Mat& m) {
  if (!cv::imwrite(path, m)) throw std::runtime_error(path + ": cannot write the screenshot");
}
}  // namespace

bool LiveView::available() {
  const char* d = std::getenv("DISPLAY");
  return d != nullptr && *d != '\0';
}

LiveView::LiveView(int width, int height, const std::string& title)
    : width_(width), height_(height) {
  if (!available()) {
    throw std::runtime_error(
        "the live view needs an X display, and $DISPLAY is not set "
        "(headless: xvfb-run)");
  }
  if (width <= 0 || height <= 0) throw std::invalid_argument("LiveView: empty image size");
  image_ = std::make_unique<vpImage<vpRGBa>>(static_cast<unsigned>(height),
                                             static_cast<unsigned>(width), vpRGBa(0));
  display_ = std::make_unique<vpDisplayX>(*image_, 0, 0, title + ": camera");
  plot_ = std::make_unique<vpPlot>(1, 300, 480, width + 10, 0, title + ": error");
  plot_->initGraph(0, 1);
  plot_->setTitle(0, "log10 ||Delta y||");
  plot_->setUnitX(0, "s since servo start");
  plot_->setLegend(0, 0, "log10 ||dy||");
  plot_->setColor(0, 0, vpColor::blue);
  vpDisplay::display(*image_);
  vpDisplay::flush(*image_);
}

LiveView::~LiveView() = default;

void LiveView::show(const runner::LiveTick& f) {
  if (f.image != nullptr && !f.image->empty()) f.image->copyTo(last_);
  if (f.s != nullptr) s_ = *f.s;
  if (f.s_target != nullptr) s_target_ = *f.s_target;
  have_frame_ = true;
  // Time going back is the next run (a comparison's member): its own curve.
  if (f.t < last_plot_t_ - 0.5) {
    plot_->resetPointList(0);
    last_plot_t_ = -1e300;
  }
  // The plot takes a point every 20 ms of run: a curve, not 250 points a second.
  if (f.servo && std::isfinite(f.error_norm) && f.error_norm > 0 && f.t - last_plot_t_ >= 0.02) {
    plot_->plot(0, 0, f.t, std::log10(f.error_norm));
    last_plot_t_ = f.t;
  }
  const auto now = std::chrono::steady_clock::now();
  if (now - last_draw_ >= kRedrawEvery) {
    last_draw_ = now;
    draw();
  }
}

void LiveView::flush() {
  if (have_frame_) draw();
}

void LiveView::draw() {
  vpImage<vpRGBa>& I = *image_;
  if (!last_.empty() && last_.cols == width_ && last_.rows == height_) {
    cv::Mat bgr;
    if (last_.channels() == 1) {
      cv::cvtColor(last_, bgr, cv::COLOR_GRAY2BGR);
    } else {
      bgr = last_;
    }
    for (int r = 0; r < height_; ++r) {
      const cv::Vec3b* row = bgr.ptr<cv::Vec3b>(r);
      for (int c = 0; c < width_; ++c) {
        I[static_cast<unsigned>(r)][static_cast<unsigned>(c)] =
            vpRGBa(row[c][2], row[c][1], row[c][0]);
      }
    }
  } else {
    I = vpRGBa(0);
  }
  vpDisplay::display(I);
  for (Eigen::Index i = 0; i + 1 < s_target_.size(); i += 2) {
    vpDisplay::displayCircle(I, vpImagePoint(s_target_(i + 1), s_target_(i)), 8, vpColor::green,
                             false, 2);
  }
  for (Eigen::Index i = 0; i + 1 < s_.size(); i += 2) {
    if (!std::isfinite(s_(i)) || !std::isfinite(s_(i + 1))) continue;
    vpDisplay::displayCross(I, vpImagePoint(s_(i + 1), s_(i)), 14, vpColor::red, 2);
  }
  vpDisplay::flush(I);
}

void LiveView::screenshot(const std::string& stem) {
  flush();
  vpImage<vpRGBa> shown;
  vpDisplay::getImage(*image_, shown);
  write(stem + ".png", toBgr(shown));
  vpImage<vpRGBa> plot;
  vpDisplay::getImage(plot_->I, plot);
  write(stem + "_plot.png", toBgr(plot));
}

}  // namespace deformservo::view
