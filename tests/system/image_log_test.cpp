// ImageLogFilter against OpenCV's own decoders: what a log keeps of the camera frames, on a
// frame the sim renders (the analytic foam with sensor noise).

#include <cmath>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <deformservo/system/components.hpp>
#include <deformservo/system/image_log.hpp>
#include <deformservo/transport/translation.hpp>

namespace deformservo {
namespace {

/// The first frame of the analytic foam seen by KLT (rendered, with its image noise).
CameraImage renderedFrame() {
  SystemConfig c;
  c.scene = "foam";
  c.tracker = "klt";
  c.arm = ArmKind::kIdeal;
  ComponentLoop loop = makeLoop(c);
  for (int i = 0; i < 50 && loop.sim->image() == nullptr; ++i) {
    loop.compute();
    loop.advance();
  }
  if (loop.sim->image() == nullptr) throw std::runtime_error("the sim rendered no frame");
  return *loop.sim->image();
}

cv::Mat pixels(const CameraImage& im) {
  if (im.encoding == ImageEncoding::kGray8) {
    return cv::Mat(im.height, im.width, CV_8UC1, const_cast<std::uint8_t*>(im.data.data())).clone();
  }
  return cv::imdecode(im.data, cv::IMREAD_UNCHANGED);
}

TEST(ImageLog, CompressesAsItSaysAndDecodesToTheFrame) {
  const CameraImage raw = renderedFrame();
  ASSERT_EQ(raw.encoding, ImageEncoding::kGray8);
  const cv::Mat truth = pixels(raw);

  ImageLogPolicy png;
  png.encoding = ImageEncoding::kPng;
  ImageLogFilter png_filter(png);
  const CameraImage* p = png_filter.forLog(raw);
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(p->encoding, ImageEncoding::kPng);
  EXPECT_LT(p->data.size(), raw.data.size());
  const cv::Mat from_png = pixels(*p);
  ASSERT_EQ(from_png.type(), CV_8UC1);
  EXPECT_EQ(cv::norm(from_png, truth, cv::NORM_INF), 0.0) << "PNG is lossless";

  ImageLogFilter jpeg_filter(ImageLogPolicy{});  // the default: JPEG
  const CameraImage* j = jpeg_filter.forLog(raw);
  ASSERT_NE(j, nullptr);
  EXPECT_EQ(j->encoding, ImageEncoding::kJpeg);
  EXPECT_EQ(j->width, raw.width);
  EXPECT_EQ(j->tick, raw.tick);
  const cv::Mat from_jpeg = pixels(*j);
  ASSERT_EQ(from_jpeg.size(), truth.size());
  const double mean_error =
      cv::norm(from_jpeg, truth, cv::NORM_L1) / static_cast<double>(truth.total());
  std::printf("frame %dx%d: raw %zu bytes, PNG %zu, JPEG %zu (mean |error| %.3f grey levels)\n",
              raw.width, raw.height, raw.data.size(), p->data.size(), j->data.size(), mean_error);
  EXPECT_LT(j->data.size() * 5, raw.data.size()) << "JPEG keeps a log small";
  EXPECT_LT(mean_error, 2.0) << "grey levels: the noise of the frame is 2.0";

  ImageLogPolicy as_sent;
  as_sent.encoding = ImageEncoding::kGray8;
  ImageLogFilter raw_filter(as_sent);
  EXPECT_EQ(raw_filter.forLog(raw), &raw);
  EXPECT_EQ(jpeg_filter.forLog(*j), j) << "a compressed frame is kept as it is";
  CameraImage empty;  // a valid 0 x 0 GRAY8 frame, which OpenCV's encoders refuse
  EXPECT_EQ(jpeg_filter.forLog(empty), &empty);
  CameraImage odd = raw;  // 307200 x 1: wider than JPEG's 65535 px, OpenCV refuses it
  odd.width = static_cast<int>(raw.data.size());
  odd.height = 1;
  EXPECT_EQ(jpeg_filter.forLog(odd), &odd) << "an unencodable frame is logged as it came";
}

TEST(ImageLog, KeepsOneFrameInEveryNOrNone) {
  const CameraImage raw = renderedFrame();
  ImageLogPolicy every3;
  every3.every = 3;
  ImageLogFilter f(every3);
  std::vector<int> kept;
  for (int i = 0; i < 10; ++i)
    if (f.forLog(raw) != nullptr) kept.push_back(i);
  EXPECT_EQ(kept, (std::vector<int>{0, 3, 6, 9}));
  EXPECT_EQ(f.seen(), 10);
  EXPECT_EQ(f.logged(), 4);

  ImageLogPolicy none;
  ASSERT_TRUE(parseImageLog("none", &none));
  ImageLogFilter n(none);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(n.forLog(raw), nullptr);
  const std::uint8_t junk[] = {1, 2, 3};
  std::vector<std::uint8_t> out;
  EXPECT_FALSE(n.forLog(junk, sizeof junk, out)) << "none logs no CAMERA_IMAGE, decodable or not";
  ImageLogPolicy bad;
  bad.every = 0;
  EXPECT_THROW(ImageLogFilter{bad}, std::invalid_argument);
  EXPECT_FALSE(parseImageLog("gif", &bad));
  for (const char* name : {"jpeg", "png", "raw", "none"}) {
    ImageLogPolicy q;
    ASSERT_TRUE(parseImageLog(name, &q));
    EXPECT_STREQ(imageLogName(q), name);
  }
}

TEST(ImageLog, EncodedMessagesAsTheFrames) {
  const CameraImage raw = renderedFrame();
  camera_image_t scratch;
  std::vector<std::uint8_t> bytes, out;
  std::string error;
  ASSERT_TRUE(encode(raw, &scratch, &bytes, &error)) << error;
  ImageLogFilter by_message(ImageLogPolicy{}), by_frame(ImageLogPolicy{});
  ASSERT_TRUE(by_message.forLog(bytes.data(), bytes.size(), out));
  CameraImage logged;
  ASSERT_EQ(decode(out.data(), out.size(), &scratch, &logged, &error), DecodeResult::kOk) << error;
  const CameraImage* frame = by_frame.forLog(raw);
  ASSERT_NE(frame, nullptr);
  EXPECT_EQ(logged.encoding, ImageEncoding::kJpeg);
  EXPECT_EQ(logged.data, frame->data);
  EXPECT_EQ(logged.header.utime, raw.header.utime);

  // Bytes that do not decode are logged as they came.
  const std::vector<std::uint8_t> junk = {1, 2, 3};
  ASSERT_TRUE(by_message.forLog(junk.data(), junk.size(), out));
  EXPECT_EQ(out, junk);
}

}  // namespace
}  // namespace deformservo
