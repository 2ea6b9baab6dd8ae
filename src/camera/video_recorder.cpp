#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include <deformservo/camera/video_recorder.hpp>
#include <deformservo/core/check.hpp>

namespace deformservo {

std::string VideoRecorder::defaultFourcc(const std::string& path) {
  const auto dot = path.find_last_of('.');
  if (dot == std::string::npos) return "";
  std::string ext = path.substr(dot);
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".avi") return "MJPG";
  if (ext == ".mp4") return "avc1";
  return "";
}

VideoRecorder::VideoRecorder(const std::string& path, cv::Size frame_size, VideoConfig config)
    : path_(path), size_(frame_size), config_(std::move(config)) {
  DS_REQUIRE(
      size_.width > 0 && size_.height > 0, "VideoRecorder",
      describe(path, ": frame size must be positive, got ", size_.width, " x ", size_.height));
  DS_REQUIRE(config_.frame_rate > 0 && std::isfinite(config_.frame_rate), "VideoConfig.frame_rate",
             describe("must be positive, got ", config_.frame_rate));
  fourcc_ = config_.fourcc.empty() ? defaultFourcc(path) : config_.fourcc;
  DS_REQUIRE(fourcc_.size() == 4, "VideoConfig.fourcc",
             describe(path, ": expected a four-character codec (or a .avi / .mp4 file), got '",
                      fourcc_, "'"));
  const int code = cv::VideoWriter::fourcc(fourcc_[0], fourcc_[1], fourcc_[2], fourcc_[3]);
  if (!writer_.open(path, code, config_.frame_rate, size_, true)) {
    throw std::runtime_error(describe(path, ": OpenCV cannot write ", fourcc_, " video here"));
  }
  backend_ = writer_.getBackendName();
  bgr_.create(size_, CV_8UC3);
  for (cv::Mat& b : buffers_) b.create(size_, CV_8UC3);
  encoder_ = std::thread([this] { encode(); });
}

void VideoRecorder::write(const cv::Mat& image, const VecX& s, const MarkerMask* valid,
                          const VecX& s_star, const VideoCaption& caption) {
  DS_REQUIRE(image.size() == size_, "VideoRecorder::write",
             describe(path_, ": frame is ", image.cols, " x ", image.rows, ", expected ",
                      size_.width, " x ", size_.height));
  toColor(image, bgr_);
  drawFeatureOverlay(bgr_, s, valid, s_star, config_.style);
  char text[128];
  int n = 0;
  auto add = [&](const char* part) {
    if (n > 0 && n < static_cast<int>(sizeof text) - 2)
      n += std::snprintf(text + n, sizeof text - n, "  ");
    if (n < static_cast<int>(sizeof text))
      n += std::snprintf(text + n, sizeof text - n, "%s", part);
  };
  char part[48];
  text[0] = '\0';
  if (std::isfinite(caption.time)) {
    std::snprintf(part, sizeof part, "t = %.2f s", caption.time);
    add(part);
  }
  if (caption.phase != nullptr) add(caption.phase);
  if (std::isfinite(caption.error_norm)) {
    std::snprintf(part, sizeof part, "|dy| = %.4f", caption.error_norm);
    add(part);
  }
  if (n > 0) {
    // Dark outline under white text: readable over the object and over the background.
    const cv::Point at(8, 20);
    cv::putText(bgr_, text, at, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
    cv::putText(bgr_, text, at, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 255, 255), 1,
                cv::LINE_AA);
  }
  put();
}

void VideoRecorder::write(const cv::Mat& image) {
  DS_REQUIRE(image.size() == size_, "VideoRecorder::write",
             describe(path_, ": frame is ", image.cols, " x ", image.rows, ", expected ",
                      size_.width, " x ", size_.height));
  toColor(image, bgr_);
  put();
}

VideoRecorder::~VideoRecorder() { close(); }

void VideoRecorder::put() {
  std::unique_lock<std::mutex> lock(mutex_);
  DS_REQUIRE(!closed_, "VideoRecorder::write", describe(path_, " is closed"));
  changed_.wait(lock, [this] { return queued_ < kQueued; });
  bgr_.copyTo(buffers_[static_cast<std::size_t>((head_ + queued_) % kQueued)]);
  ++queued_;
  ++frames_;
  changed_.notify_all();
}

void VideoRecorder::encode() {
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    changed_.wait(lock, [this] { return queued_ > 0 || closed_; });
    if (queued_ == 0) return;  // closing, nothing left
    cv::Mat& frame = buffers_[static_cast<std::size_t>(head_)];
    lock.unlock();  // the slot is the encoder's until it is released below
    writer_.write(frame);
    lock.lock();
    head_ = (head_ + 1) % kQueued;
    --queued_;
    changed_.notify_all();
  }
}

void VideoRecorder::close() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (closed_) return;
    closed_ = true;
  }
  changed_.notify_all();
  if (encoder_.joinable()) encoder_.join();
  writer_.release();
}

}  // namespace deformservo
