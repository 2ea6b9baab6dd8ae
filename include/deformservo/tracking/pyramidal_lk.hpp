#pragma once
// Sparse pyramidal Lucas-Kanade (Bouguet's formulation, as OpenCV's calcOpticalFlowPyrLK)
// over buffers it keeps: once sized for the largest image, a call allocates nothing, so the
// tracker runs inside a control tick.

#include <vector>

#include <opencv2/core/mat.hpp>

namespace deformservo {

struct PyramidalLkConfig {
  int window = 15;  ///< px, window side at every level (odd, >= 3)
  /// Pyramid levels above the image (0..5); fewer on an image whose level would not be larger
  /// than the window (as OpenCV's buildOpticalFlowPyramid).
  int levels = 2;
  int max_iterations = 20;  ///< per level, 1..100
  double epsilon = 0.01;    ///< px: a level stops when its update is shorter; (0, 10]
  /// OpenCV's minEigThreshold, in its units: the smallest eigenvalue of sum(g g^T) / 1024
  /// (g: gradient, grey levels per px) over the window, divided by its area; > 0.
  double min_eigen = 1e-4;
  void validate() const;  ///< std::invalid_argument naming the field
};

class PyramidalLk {
 public:
  explicit PyramidalLk(PyramidalLkConfig config);
  /// Sizes the buffers for images up to rows x cols (px), so that later calls on such images
  /// allocate nothing. track() grows them when needed.
  void reserve(int rows, int cols);
  /// Tracks the points `from` of `prev` into `next` (8-bit grey, the same size; ROI views are
  /// fine). Per point: to (px, next's pixel frame), status 1 when tracked (0: flat window,
  /// outside the image at level 0, or a non-finite start), err the mean absolute grey-level
  /// difference over the window at level 0. The output vectors are resized to from.size().
  void track(const cv::Mat& prev, const cv::Mat& next, const std::vector<cv::Point2f>& from,
             std::vector<cv::Point2f>& to, std::vector<unsigned char>& status,
             std::vector<float>& err);

 private:
  /// One pyramid level: rows x cols floats, row-major, in a buffer of its own.
  struct Level {
    int rows = 0, cols = 0;
    std::vector<float> img;
  };
  void build(const cv::Mat& src, std::vector<Level>& pyramid);
  bool trackPoint(const cv::Point2f& p, cv::Point2f& q, float& err);

  PyramidalLkConfig config_;
  int levels_ = 0;  // this call's levels: no side may shrink to the window or below
  std::vector<Level> prev_, next_;
  std::vector<float> row_;                // the separable filter's intermediate rows
  std::vector<float> wi_, wx_, wy_, wj_;  // a window of I, Ix, Iy and J (window^2 each)
  std::vector<float> g_;                  // Scharr gradients of the pixels under it
};

}  // namespace deformservo
