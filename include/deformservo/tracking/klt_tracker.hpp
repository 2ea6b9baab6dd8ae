#pragma once
// Pyramidal Lucas-Kanade marker tracking on camera images (section 6.1; OpenCV's
// calcOpticalFlowPyrLK), with automatic initialisation, sub-pixel blob refinement, loss
// detection and re-acquisition. The tracker runs before the control tick and may allocate
// (OpenCV's pyramids); the estimator, features and law after it do not.

#include <vector>

#include <opencv2/core/mat.hpp>

#include <deformservo/tracking/tracker.hpp>

namespace deformservo {

struct KltTrackerConfig {
  /// Approximate initial pixel of each marker id (from the experiment config), k entries.
  std::vector<Vec2> initial_pixels;
  double search_radius = 25.0;    ///< px: initialisation and re-acquisition search around a guess
  double min_blob_radius = 1.0;   ///< px, blobs smaller than this are noise
  double max_blob_radius = 40.0;  ///< px
  double min_contrast = 30.0;     ///< grey levels between a marker and its surroundings
  bool dark_markers = true;       ///< markers darker than the object (else brighter)
  int window = 15;                ///< px, KLT window side (odd, >= 5)
  int pyramid_levels = 2;         ///< KLT pyramid levels above the image (0..5)
  int max_iterations = 20;        ///< KLT iterations per level
  double epsilon = 0.01;          ///< px, KLT convergence
  double max_jump = 15.0;         ///< px between successive frames; beyond it the marker is lost
  /// KLT residual (mean absolute grey-level difference over the window) beyond which the
  /// marker is lost.
  double max_klt_error = 40.0;
  /// Refined blob mass relative to its mass at acquisition: outside [r, 1/r] the marker is
  /// lost (occluded or merged).
  double min_mass_ratio = 0.4;
  int refine_iterations = 3;   ///< centroid re-centring passes
  double border_margin = 1.0;  ///< px: a blob this close to the image border is lost
  /// Throws std::invalid_argument naming the field.
  void validate() const;
};

/// The KLT tracker. Frame 0 initialises: every marker is found as a blob near its initial
/// pixel (std::runtime_error naming the marker when one cannot be found), blobs are matched to
/// ids one-to-one by distance. Later frames: KLT predicts each valid marker, the intensity
/// centroid of its blob refines it (no drift); a marker that fails the KLT status or residual,
/// jumps, leaves the image or loses its blob is reported invalid and searched for near its last
/// position in the following frames.
class KltTracker final : public MarkerTracker {
 public:
  explicit KltTracker(KltTrackerConfig config);
  int markerCount() const override { return k_; }
  bool track(const TrackerFrame& frame, MarkerMeasurement& out) override;
  void reset() override;
  bool initialised() const { return initialised_; }

 private:
  struct Marker {
    Vec2 p = Vec2::Zero();  ///< last estimate (valid or not), px
    bool valid = false;
    double mass0 = 0.0;    ///< blob mass at acquisition (grey levels x px)
    double radius0 = 0.0;  ///< px
    double bright = 0.0;   ///< grey level around the marker
    double dark = 0.0;     ///< grey level of the marker
  };
  struct Blob {
    Vec2 c;
    double radius, bright, dark;
  };

  void initialise(const cv::Mat& image);
  /// Blobs found near `center` within `radius` px.
  void findBlobs(const cv::Mat& image, const Vec2& center, double radius, std::vector<Blob>& out);
  /// Intensity centroid of marker i's blob around p; returns false if the blob vanished.
  bool refine(const cv::Mat& image, int i, Vec2& p, double& mass) const;
  bool reacquire(const cv::Mat& image, int i);
  bool nearOther(int i, const Vec2& p, double dist) const;
  bool inside(const cv::Mat& image, const Vec2& p, double r) const;

  int k_;
  KltTrackerConfig config_;
  bool initialised_ = false;
  long frames_ = 0;
  std::vector<Marker> markers_;
  std::vector<Vec2> previous_;
  cv::Mat prev_image_;
  std::vector<cv::Point2f> prev_pts_, next_pts_;
  std::vector<unsigned char> status_;
  std::vector<float> err_;
  std::vector<int> klt_ids_;
  std::vector<Blob> blobs_;
  cv::Mat roi_, mask_, labels_, stats_, centroids_;
};

}  // namespace deformservo
