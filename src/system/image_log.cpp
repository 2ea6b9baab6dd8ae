#include <string>

#include <opencv2/core/mat.hpp>
#include <opencv2/imgcodecs.hpp>

#include <deformservo/core/check.hpp>
#include <deformservo/system/image_log.hpp>

namespace deformservo {

ImageLogFilter::ImageLogFilter(const ImageLogPolicy& policy) : policy_(policy) {
  DS_REQUIRE(policy.every >= 1, "ImageLogPolicy.every",
             describe("expected >= 1 (one frame in every N), got ", policy.every));
}

const CameraImage* ImageLogFilter::forLog(const CameraImage& image) {
  const long n = seen_++;
  if (!policy_.keep || n % policy_.every != 0) return nullptr;
  ++logged_;
  // Nothing to compress: raw asked for, compressed already, or an empty frame (OpenCV's
  // encoders refuse those).
  if (policy_.encoding == ImageEncoding::kGray8 || image.encoding != ImageEncoding::kGray8 ||
      image.data.empty()) {
    return &image;
  }
  compressed_.header = image.header;
  compressed_.tick = image.tick;
  compressed_.capture_utime = image.capture_utime;
  compressed_.width = image.width;
  compressed_.height = image.height;
  compressed_.encoding = policy_.encoding;
  // cv::Mat over the frame's bytes (no copy); imencode writes into the reused vector.
  const cv::Mat view(image.height, image.width, CV_8UC1,
                     const_cast<std::uint8_t*>(image.data.data()));
  const bool jpeg = policy_.encoding == ImageEncoding::kJpeg;
  const std::vector<int> params = jpeg ? std::vector<int>{cv::IMWRITE_JPEG_QUALITY, kJpegQuality}
                                       : std::vector<int>{cv::IMWRITE_PNG_COMPRESSION, 3};
  // A frame OpenCV cannot encode is logged as it came: the record must not stop the sim.
  bool encoded = false;
  try {
    encoded = cv::imencode(jpeg ? ".jpg" : ".png", view, compressed_.data, params);
  } catch (const cv::Exception&) {
    encoded = false;
  }
  return encoded ? &compressed_ : &image;
}

bool ImageLogFilter::forLog(const void* data, std::size_t size, std::vector<std::uint8_t>& out) {
  const auto as_came = [&] {
    const auto* p = static_cast<const std::uint8_t*>(data);
    out.assign(p, p + size);
    return true;
  };
  if (!policy_.keep) return false;  // none: no CAMERA_IMAGE at all, decodable or not
  std::string error;
  if (decode(data, size, &message_, &decoded_, &error) != DecodeResult::kOk) {
    ++seen_;  // counted as a frame, logged as it came
    return as_came();
  }
  const CameraImage* keep = forLog(decoded_);
  if (keep == nullptr) return false;
  // Kept as it is, or (cannot happen for a decoded frame) not encodable again.
  if (keep == &decoded_ || !encode(*keep, &message_, &out, &error)) return as_came();
  return true;
}

}  // namespace deformservo
