#pragma once
// The experiment video: camera frames with the tracked features (red) and targets (green)
// drawn over them, as in Figs 8 and 17, written with cv::VideoWriter.

#include <array>
#include <condition_variable>
#include <limits>
#include <mutex>
#include <string>
#include <thread>

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include <deformservo/camera/overlay.hpp>
#include <deformservo/core/types.hpp>

namespace deformservo {

struct VideoConfig {
  double frame_rate = 30.0;  ///< frames per second of the file (> 0)
  /// Four-character codec code; empty picks by extension: ".avi" -> "MJPG" (Motion-JPEG:
  /// FFmpeg, or OpenCV's built-in writer where FFmpeg is missing), ".mp4" -> "avc1" (H.264,
  /// FFmpeg with libx264, both in Debian's OpenCV 4.6). "mp4v" (MPEG-4 Part 2) also works for
  /// .mp4. Other extensions need an explicit fourcc.
  std::string fourcc;
  OverlayStyle style;
};

/// The text in a frame's top-left corner: "t = 12.34 s  servo  |dy| = 0.0123"; what is unknown
/// (a NaN, a null phase) is left out.
struct VideoCaption {
  double time = std::numeric_limits<double>::quiet_NaN();        ///< s since the run started
  const char* phase = nullptr;                                   ///< e.g. "init", "servo"
  double error_norm = std::numeric_limits<double>::quiet_NaN();  ///< ||dy|| (feature units)
};

/// Writes frames of one size to a video file. The frames are encoded on a thread of the
/// recorder's own, off the caller's path (up to kQueued frames wait; a full queue makes write()
/// wait), in the order written; the colour buffers are allocated once.
class VideoRecorder {
 public:
  /// frame_size: width x height (px) of every frame. Throws std::invalid_argument on a bad
  /// size, rate or codec, std::runtime_error naming the path when OpenCV cannot open it.
  VideoRecorder(const std::string& path, cv::Size frame_size, VideoConfig config = {});
  ~VideoRecorder();
  VideoRecorder(const VideoRecorder&) = delete;
  VideoRecorder& operator=(const VideoRecorder&) = delete;
  static constexpr int kQueued = 4;

  /// Draws targets s_star (2k' px, may be empty) and features s (2k px; valid: k flags or
  /// null) over a colour copy of `image` (CV_8UC1 or CV_8UC3, frame_size) and writes it.
  void write(const cv::Mat& image, const VecX& s, const MarkerMask* valid, const VecX& s_star,
             const VideoCaption& caption = {});
  /// Writes `image` as it is (CV_8UC1 or CV_8UC3, frame_size).
  void write(const cv::Mat& image);
  /// Encodes the frames still queued and finishes the file (also done by the destructor).
  void close();

  long frames() const { return frames_; }
  const std::string& path() const { return path_; }
  const std::string& fourcc() const { return fourcc_; }
  /// The OpenCV backend that writes the file (e.g. "FFMPEG", "CV_MJPEG").
  const std::string& backend() const { return backend_; }
  /// The last frame written (CV_8UC3, with its overlay).
  const cv::Mat& lastFrame() const { return bgr_; }
  /// The codec VideoConfig's empty fourcc picks for `path` ("" when none).
  static std::string defaultFourcc(const std::string& path);

 private:
  void put();
  void encode();  // the encoder thread

  std::string path_, fourcc_, backend_;
  cv::Size size_;
  VideoConfig config_;
  cv::VideoWriter writer_;  // used by the encoder thread once it runs
  cv::Mat bgr_;
  long frames_ = 0;
  // Frames handed to the encoder: buffers_[(head_ + i) % kQueued] for i < queued_.
  std::array<cv::Mat, kQueued> buffers_;
  int head_ = 0, queued_ = 0;
  bool closed_ = false;  // no more frames: the encoder drains the queue and ends
  std::mutex mutex_;
  std::condition_variable changed_;
  std::thread encoder_;
};

}  // namespace deformservo
