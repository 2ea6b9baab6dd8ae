// The alternative to large raw images on udpm: compress them. Cost of PNG and JPEG encode +
// decode (OpenCV imencode / imdecode) of a 640x480 8-bit frame like the camera's (dark
// background, a shaded object, 12 marker disks), clean and with sensor noise (sigma 2 grey
// levels), and the compressed size (bench/RESULTS.md, "Transport").

#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace {

cv::Mat frame(bool noisy) {
  cv::Mat img(480, 640, CV_8UC1, cv::Scalar(30));
  for (int r = 120; r < 360; ++r) {
    for (int c = 160; c < 480; ++c)
      img.at<std::uint8_t>(r, c) = static_cast<std::uint8_t>(120 + (c - 160) / 4);
  }
  for (int i = 0; i < 12; ++i) {
    cv::circle(img, cv::Point(190 + 25 * i, 200 + 7 * (i % 5)), 6, cv::Scalar(10), cv::FILLED,
               cv::LINE_AA);
  }
  if (noisy) {
    cv::Mat n(img.size(), CV_16SC1);
    cv::theRNG().state = 12345;
    cv::randn(n, 0, 2);
    cv::Mat s;
    img.convertTo(s, CV_16SC1);
    s += n;
    s.convertTo(img, CV_8UC1);
  }
  return img;
}

void BM_Codec(benchmark::State& state) {
  const bool jpeg = state.range(0) != 0;
  const bool noisy = state.range(1) != 0;
  const cv::Mat img = frame(noisy);
  const std::string ext = jpeg ? ".jpg" : ".png";
  const std::vector<int> params = jpeg ? std::vector<int>{cv::IMWRITE_JPEG_QUALITY, 90}
                                       : std::vector<int>{cv::IMWRITE_PNG_COMPRESSION, 1};
  std::vector<std::uint8_t> buf;
  cv::Mat out;
  for (auto _ : state) {
    cv::imencode(ext, img, buf, params);
    out = cv::imdecode(buf, cv::IMREAD_GRAYSCALE);
    benchmark::DoNotOptimize(out.data);
  }
  state.counters["bytes"] = static_cast<double>(buf.size());
  state.counters["raw_bytes"] = static_cast<double>(img.total());
}
BENCHMARK(BM_Codec)
    ->ArgNames({"jpeg", "noisy"})
    ->Args({0, 0})
    ->Args({0, 1})
    ->Args({1, 0})
    ->Args({1, 1})
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
