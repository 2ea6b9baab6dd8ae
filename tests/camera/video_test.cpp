// The experiment video: frames written with their overlay read back with cv::VideoCapture,
// counted, and the overlay's colours found where they were drawn (MJPG .avi, H.264 and
// MPEG-4 Part 2 .mp4).

#include <cstdio>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <deformservo/camera/video_recorder.hpp>

namespace deformservo {
namespace {

std::string tempPath(const std::string& name) { return ::testing::TempDir() + "/" + name; }

bool isRed(const cv::Vec3b& p) { return p[2] > 150 && p[2] > p[1] + 80 && p[2] > p[0] + 80; }
bool isGreen(const cv::Vec3b& p) { return p[1] > 150 && p[1] > p[2] + 80 && p[1] > p[0] + 80; }

/// Writes 30 grey 320 x 240 frames with one feature (moving right by 2 px a frame) and one
/// target, reads them back and checks count, size and the colours on the circles.
void roundTrip(const std::string& path, const std::string& fourcc = "") {
  const int n = 30;
  VideoConfig cfg;
  cfg.fourcc = fourcc;
  cfg.frame_rate = 15.0;
  cfg.style.circle_radius = 12;
  cfg.style.thickness = 6;
  VecX s(2), s_star(2);
  s_star << 240, 60;
  {
    VideoRecorder rec(path, cv::Size(320, 240), cfg);
    const cv::Mat grey(240, 320, CV_8UC1, cv::Scalar(128));
    for (int i = 0; i < n; ++i) {
      s << 60 + 2 * i, 160;
      rec.write(grey, s, nullptr, s_star);
    }
    EXPECT_EQ(rec.frames(), n);
    ::testing::Test::RecordProperty("backend", rec.backend());
    EXPECT_TRUE(isRed(rec.lastFrame().at<cv::Vec3b>(160, 60 + 2 * (n - 1) + 12)));
  }
  cv::VideoCapture cap(path);
  ASSERT_TRUE(cap.isOpened()) << path;
  EXPECT_NEAR(cap.get(cv::CAP_PROP_FPS), 15.0, 1e-6);
  cv::Mat frame;
  int count = 0;
  while (cap.read(frame)) {
    ASSERT_EQ(frame.size(), cv::Size(320, 240));
    ASSERT_EQ(frame.type(), CV_8UC3);
    const int u = 60 + 2 * count;
    const cv::Vec3b ring = frame.at<cv::Vec3b>(160, u + 12);  // on the red circle's ring
    EXPECT_TRUE(isRed(ring)) << "frame " << count << ": " << ring;
    const cv::Vec3b centre = frame.at<cv::Vec3b>(160, u);  // inside it: the grey image
    EXPECT_FALSE(isRed(centre)) << "frame " << count << ": " << centre;
    const cv::Vec3b target = frame.at<cv::Vec3b>(60, 240 - 12);
    EXPECT_TRUE(isGreen(target)) << "frame " << count << ": " << target;
    ++count;
  }
  EXPECT_EQ(count, n);
  std::remove(path.c_str());
}

TEST(VideoRecorder, MjpegAviRoundTrip) { roundTrip(tempPath("overlay.avi")); }

TEST(VideoRecorder, H264Mp4RoundTrip) { roundTrip(tempPath("overlay.mp4")); }

TEST(VideoRecorder, Mpeg4Part2Mp4RoundTrip) { roundTrip(tempPath("overlay_mp4v.mp4"), "mp4v"); }

TEST(VideoRecorder, PicksTheCodecByExtension) {
  EXPECT_EQ(VideoRecorder::defaultFourcc("run/video.avi"), "MJPG");
  EXPECT_EQ(VideoRecorder::defaultFourcc("VIDEO.MP4"), "avc1");
  EXPECT_EQ(VideoRecorder::defaultFourcc("video.mkv"), "");
  EXPECT_EQ(VideoRecorder::defaultFourcc("video"), "");
}

TEST(VideoRecorder, RejectsBadInput) {
  EXPECT_THROW(VideoRecorder(tempPath("v.mkv"), cv::Size(64, 48)), std::invalid_argument);
  EXPECT_THROW(VideoRecorder(tempPath("v.avi"), cv::Size(0, 48)), std::invalid_argument);
  VideoConfig bad;
  bad.frame_rate = 0;
  EXPECT_THROW(VideoRecorder(tempPath("v.avi"), cv::Size(64, 48), bad), std::invalid_argument);
  try {
    VideoRecorder rec("/nonexistent-dir/v.avi", cv::Size(64, 48));
    FAIL() << "expected std::runtime_error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-dir/v.avi"), std::string::npos) << e.what();
  }
  VideoRecorder rec(tempPath("size.avi"), cv::Size(64, 48));
  const cv::Mat wrong(40, 64, CV_8UC1, cv::Scalar(0));
  EXPECT_THROW(rec.write(wrong), std::invalid_argument);
  rec.close();
  const cv::Mat right(48, 64, CV_8UC1, cv::Scalar(0));
  EXPECT_THROW(rec.write(right), std::invalid_argument) << "closed";
}

}  // namespace
}  // namespace deformservo
