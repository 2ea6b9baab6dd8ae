#pragma once
// Synthetic 8-bit grayscale images of the markers (section 6.1's webcam, 640 x 480), drawn with
// OpenCV on the CPU only: background, the object's surface and the tool as shaded facets (or a
// silhouette), anti-aliased marker discs whose radius follows depth, Gaussian sensor noise, a
// frame clock.

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>

#include <deformservo/camera/pinhole_camera.hpp>
#include <deformservo/core/types.hpp>

namespace deformservo {

struct RenderConfig {
  double marker_radius = 0.006;  ///< m, physical radius of every marker (a disc facing the camera)
  double background_level = 60.0;  ///< grey level of the scene behind the object
  double object_level = 190.0;     ///< grey level of the object silhouette, and of a lit facet
  /// Share of a facet's level that does not depend on its angle to the camera (the rest is
  /// |cos| of the angle between its normal and the line of sight: a light at the camera).
  double ambient = 0.45;
  double marker_level = 20.0;    ///< grey level of a marker (dark on the bright object)
  double noise_mean = 0.0;       ///< grey levels, Gaussian sensor noise added to every pixel
  double noise_std = 0.0;        ///< grey levels; 0 disables noise
  std::uint64_t noise_seed = 1;  ///< the noise sequence is a function of the seed only
  /// Rows per pixel sampled on a disc's edge (1..128). Each pixel holds the disc's coverage
  /// filtered by a bilinear (tent) kernel, integrated exactly along x and by these rows along
  /// y. The tent is a partition of unity that reproduces linear functions, so a blob's
  /// intensity centroid is the disc's centre up to the row sampling (~1e-3 px at 16).
  int supersampling = 16;
  double frame_rate = 30.0;       ///< frames per second (section 6.1's webcam class)
  double first_frame_time = 0.0;  ///< s
  void validate() const;
};

/// Frame scheduling at a fixed rate: frame n is due at t0 + n / rate.
class FrameClock {
 public:
  /// rate: frames per second (> 0); t0: s, time of frame 0.
  explicit FrameClock(double rate = 30.0, double t0 = 0.0);
  /// True when a frame is due at time t (s) and none has been taken for it yet; then marks it
  /// taken. When t jumped over several frame times, only the latest is due (frames are dropped,
  /// never queued).
  bool due(double t);
  /// Index of the last frame taken (-1 before the first).
  long lastFrame() const { return last_; }
  /// Time (s) of the last frame taken (its nominal capture time).
  double lastFrameTime() const { return t0_ + static_cast<double>(last_) / rate_; }
  /// Time (s) of the next frame.
  double nextFrameTime() const { return t0_ + static_cast<double>(last_ + 1) / rate_; }
  double rate() const { return rate_; }
  void reset(double t0 = 0.0);

 private:
  double rate_, t0_;
  long last_ = -1;
};

/// A flat polygon of the scene (world, m): a triangle of the object's surface or a face of the
/// tool. Vertices in order (counter-clockwise seen from outside for a closed body).
struct Facet {
  std::array<Vec3, 4> v{};
  int n = 3;            ///< 3 or 4 vertices
  double albedo = 1.0;  ///< in [0, 1], times RenderConfig::object_level
  bool cull = true;     ///< skipped when seen from behind (part of a closed body)
};

/// What one frame shows (world coordinates, m).
struct SceneView {
  const std::vector<Vec3>* markers = nullptr;  ///< k marker centres r_i
  const MarkerMask* visible = nullptr;         ///< k flags, 0 = hidden (occluded); null = all
  const std::vector<Vec3>* outline = nullptr;  ///< object silhouette polygon; null = none
  /// The object's surface and the tool, drawn back to front (painter's order) after the
  /// outline and before the markers, flat shaded; null = none.
  const std::vector<Facet>* facets = nullptr;
  /// Per-marker radius override (m, k entries); null = RenderConfig::marker_radius.
  const std::vector<double>* radii = nullptr;
};

/// Ground truth of the last frame, one entry per marker.
struct RenderTruth {
  std::vector<Vec2> pixels;   ///< analytic projection (distortion included), px
  std::vector<double> radii;  ///< px
  MarkerMask drawn;           ///< 1 when some of the marker was drawn in the image
};

/// Renders frames into a caller-owned cv::Mat (CV_8UC1, height x width), reusing its buffer.
class MarkerRenderer {
 public:
  MarkerRenderer(PinholeCamera camera, RenderConfig config = {});

  /// Renders the view with the renderer's camera.
  void render(const SceneView& view, cv::Mat& image);
  /// Renders the view from another camera pose (same intrinsics and distortion).
  void render(const SceneView& view, const CameraPose& pose, cv::Mat& image);
  /// Convenience: markers only.
  void render(const std::vector<Vec3>& markers, cv::Mat& image);

  /// True when a frame is due at time t (s) by the configured frame rate; marks it taken
  /// (see FrameClock::due).
  bool frameDue(double t) { return clock_.due(t); }
  const FrameClock& clock() const { return clock_; }

  const RenderTruth& truth() const { return truth_; }
  const PinholeCamera& camera() const { return camera_; }
  const RenderConfig& config() const { return config_; }
  /// Restarts the noise sequence.
  void reseed(std::uint64_t seed);

  /// Draws one anti-aliased disc of radius r (px) centred at c (px) with grey level `level`
  /// over what the image holds: I = (1 - a) I + a level, a the tent-filtered coverage.
  /// `image` is CV_32FC1 (the renderer's working buffer). Returns false when no pixel of the
  /// disc lies in the image.
  static bool drawDisc(cv::Mat& image, const Vec2& c, double r, double level, int supersampling);

 private:
  void renderWith(const PinholeCamera& cam, const SceneView& view, cv::Mat& image);

  std::uint64_t nextRandom();
  /// Uniform in [0, n), n < 2^32.
  std::size_t nextIndex(std::size_t n);

  PinholeCamera camera_;
  RenderConfig config_;
  RenderTruth truth_;
  FrameClock clock_;
  std::uint64_t rng_[4] = {0, 0, 0, 0};  ///< xoshiro256** state
  /// Sensor noise in grey levels, noise_mean + noise_std * z with z standard normal, drawn from
  /// the seed (empty when noise_std is 0). Each image row adds a segment of it that starts at
  /// a fresh random offset.
  std::vector<float> noise_pool_;
  /// noise_pool_ rounded to whole grey levels, for rows without a disc (integer levels).
  std::vector<std::int16_t> noise_levels_;
  cv::Mat work_;                          ///< CV_32FC1, valid on the rows flagged in float_rows_
  std::vector<std::uint8_t> float_rows_;  ///< per image row: 1 when a disc may touch it
  std::vector<std::size_t> to_draw_;      ///< markers whose disc is drawn this frame
  std::vector<cv::Point> polygon_;
  /// Facets in front of the camera, farthest first: (depth, index, grey level).
  struct FacetOrder {
    double depth;
    std::size_t index;
    double level;
  };
  std::vector<FacetOrder> facet_order_;
  void drawFacets(const PinholeCamera& cam, const std::vector<Facet>& facets, cv::Mat& image);
};

}  // namespace deformservo
