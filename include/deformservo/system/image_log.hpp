#pragma once
// The camera frames bound for a log, thinned and compressed by an ImageLogPolicy: the sim's
// record and the embedded runner's log keep every other channel in full.

#include <cstddef>
#include <cstdint>
#include <vector>

#include <deformservo/transport/messages.hpp>
#include <deformservo/transport/translation.hpp>

namespace deformservo {

class ImageLogFilter {
 public:
  /// Throws std::invalid_argument when policy.every < 1.
  explicit ImageLogFilter(const ImageLogPolicy& policy);

  /// The frame to log for `image` (called once per frame, in order): null when the policy
  /// drops it, `image` itself for raw, else a copy compressed with OpenCV (JPEG at quality
  /// kJpegQuality, or PNG). A compressed, empty or unencodable frame is kept as it is. Never
  /// throws: it runs on whatever the wire carries.
  const CameraImage* forLog(const CameraImage& image);
  /// The same for one encoded CAMERA_IMAGE message: false when dropped, else `out` holds the
  /// bytes to log. A message that does not decode is logged as it came (the log keeps what
  /// the wire carried).
  bool forLog(const void* data, std::size_t size, std::vector<std::uint8_t>& out);

  long seen() const { return seen_; }
  long logged() const { return logged_; }

  /// JPEG quality (0-100): at 90 a rendered 640 x 480 frame of the foam with sensor noise is
  /// about 33 kB (raw: 307 kB, PNG: 142 kB), within 2 grey levels on average (ImageLog tests).
  static constexpr int kJpegQuality = 90;

 private:
  ImageLogPolicy policy_;
  long seen_ = 0, logged_ = 0;
  CameraImage compressed_, decoded_;
  camera_image_t message_;
  std::vector<std::uint8_t> buffer_;
};

}  // namespace deformservo
