#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/Cholesky>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include <deformservo/core/check.hpp>
#include <deformservo/tracking/klt_tracker.hpp>

namespace deformservo {
namespace {
constexpr double kPi = 3.14159265358979323846;
}

void KltTrackerConfig::validate() const {
  DS_REQUIRE(!initial_pixels.empty(), "KltTrackerConfig.initial_pixels",
             "needs one approximate pixel per marker");
  for (std::size_t i = 0; i < initial_pixels.size(); ++i)
    DS_REQUIRE(initial_pixels[i].allFinite(), "KltTrackerConfig.initial_pixels",
               describe("marker ", i, " has a non-finite pixel"));
  DS_REQUIRE(std::isfinite(search_radius) && search_radius > 0, "KltTrackerConfig.search_radius",
             describe("must be > 0 px, got ", search_radius));
  DS_REQUIRE(std::isfinite(min_blob_radius) && min_blob_radius > 0 &&
                 std::isfinite(max_blob_radius) && max_blob_radius > min_blob_radius,
             "KltTrackerConfig.min_blob_radius/max_blob_radius",
             "need 0 < min_blob_radius < max_blob_radius");
  DS_REQUIRE(std::isfinite(min_contrast) && min_contrast > 0, "KltTrackerConfig.min_contrast",
             describe("must be > 0, got ", min_contrast));
  DS_REQUIRE(window >= 5 && window % 2 == 1 && window <= 101, "KltTrackerConfig.window",
             describe("must be odd in 5..101, got ", window));
  DS_REQUIRE(pyramid_levels >= 0 && pyramid_levels <= 5, "KltTrackerConfig.pyramid_levels",
             describe("must lie in 0..5, got ", pyramid_levels));
  DS_REQUIRE(max_iterations > 0 && max_iterations <= 100, "KltTrackerConfig.max_iterations",
             describe("must lie in 1..100, got ", max_iterations));
  DS_REQUIRE(std::isfinite(epsilon) && epsilon > 0 && epsilon <= 10, "KltTrackerConfig.epsilon",
             describe("must lie in (0, 10] px, got ", epsilon));
  DS_REQUIRE(std::isfinite(max_jump) && max_jump > 0, "KltTrackerConfig.max_jump", "must be > 0");
  DS_REQUIRE(std::isfinite(max_klt_error) && max_klt_error > 0, "KltTrackerConfig.max_klt_error",
             "must be > 0");
  DS_REQUIRE(std::isfinite(min_mass_ratio) && min_mass_ratio > 0 && min_mass_ratio < 1,
             "KltTrackerConfig.min_mass_ratio",
             describe("must lie in (0, 1), got ", min_mass_ratio));
  DS_REQUIRE(refine_iterations >= 1 && refine_iterations <= 20,
             "KltTrackerConfig.refine_iterations", "must lie in 1..20");
  DS_REQUIRE(std::isfinite(border_margin) && border_margin >= 0, "KltTrackerConfig.border_margin",
             "must be >= 0");
}

KltTracker::KltTracker(KltTrackerConfig config)
    : k_(static_cast<int>(config.initial_pixels.size())), config_(std::move(config)) {
  config_.validate();
  markers_.resize(static_cast<std::size_t>(k_));
  previous_.resize(static_cast<std::size_t>(k_));
  prev_pts_.reserve(markers_.size());
  next_pts_.reserve(markers_.size());
  klt_ids_.reserve(markers_.size());
  status_.reserve(markers_.size());
  err_.reserve(markers_.size());
}

void KltTracker::reset() {
  initialised_ = false;
  frames_ = 0;
  for (Marker& m : markers_) m = Marker{};
}

bool KltTracker::inside(const cv::Mat& image, const Vec2& p, double r) const {
  const double m = r + config_.border_margin;
  return p.allFinite() && p.x() >= m && p.y() >= m && p.x() <= image.cols - 1 - m &&
         p.y() <= image.rows - 1 - m;
}

bool KltTracker::nearOther(int i, const Vec2& p, double dist) const {
  for (int j = 0; j < k_; ++j) {
    if (j == i || !markers_[static_cast<std::size_t>(j)].valid) continue;
    if ((markers_[static_cast<std::size_t>(j)].p - p).norm() < dist) return true;
  }
  return false;
}

void KltTracker::findBlobs(const cv::Mat& image, const Vec2& center, double radius,
                           std::vector<Blob>& out) {
  const double R = radius + config_.max_blob_radius + 2.0;
  const int x0 = std::max(0, static_cast<int>(std::floor(center.x() - R)));
  const int y0 = std::max(0, static_cast<int>(std::floor(center.y() - R)));
  const int x1 = std::min(image.cols, static_cast<int>(std::ceil(center.x() + R)) + 1);
  const int y1 = std::min(image.rows, static_cast<int>(std::ceil(center.y() + R)) + 1);
  if (x1 - x0 < 3 || y1 - y0 < 3) return;
  const cv::Mat roi = image(cv::Rect(x0, y0, x1 - x0, y1 - y0));
  const int type =
      (config_.dark_markers ? cv::THRESH_BINARY_INV : cv::THRESH_BINARY) | cv::THRESH_OTSU;
  cv::threshold(roi, mask_, 0, 255, type);
  const int n = cv::connectedComponentsWithStats(mask_, labels_, stats_, centroids_, 8, CV_32S);
  const double bright = cv::mean(roi, mask_ == 0)[0];
  const double amin = kPi * config_.min_blob_radius * config_.min_blob_radius;
  const double amax = kPi * config_.max_blob_radius * config_.max_blob_radius;
  for (int l = 1; l < n; ++l) {
    const int bx = stats_.at<int>(l, cv::CC_STAT_LEFT), by = stats_.at<int>(l, cv::CC_STAT_TOP);
    const int bw = stats_.at<int>(l, cv::CC_STAT_WIDTH), bh = stats_.at<int>(l, cv::CC_STAT_HEIGHT);
    const double area = stats_.at<int>(l, cv::CC_STAT_AREA);
    if (bx == 0 || by == 0 || bx + bw == roi.cols || by + bh == roi.rows) continue;  // cut off
    if (area < amin || area > amax) continue;
    if (area < 0.5 * bw * bh) continue;  // not compact (a disc fills pi/4 of its box)
    const Vec2 c(centroids_.at<double>(l, 0) + x0, centroids_.at<double>(l, 1) + y0);
    if ((c - center).norm() > radius) continue;
    double sum = 0.0;
    for (int v = by; v < by + bh; ++v)
      for (int u = bx; u < bx + bw; ++u)
        if (labels_.at<int>(v, u) == l) sum += roi.at<std::uint8_t>(v, u);
    const double level = sum / area;
    if (std::abs(bright - level) < config_.min_contrast) continue;
    out.push_back({c, std::sqrt(area / kPi), bright, level});
  }
}

bool KltTracker::refine(const cv::Mat& image, int i, Vec2& p, double& mass) const {
  const Marker& m = markers_[static_cast<std::size_t>(i)];
  // Linear weights |b - I| over a disc that holds the blob's whole anti-aliased edge, with the
  // surround b a plane fitted to a ring just outside: no clipping, so no sub-pixel bias, and a
  // textured or shaded object (a surround that is not one grey level) biases the centroid only
  // by what a plane does not explain.
  const double rw = 1.25 * m.radius0 + 2.5, rr = rw + 2.0;
  const double rw2 = rw * rw, rr2 = rr * rr;
  const int h = static_cast<int>(std::ceil(rr)) + 1;
  // Markers close enough to share the window split it by distance (no merging, no swaps).
  int near[8];
  int n_near = 0;
  for (int j = 0; j < k_ && n_near < 8; ++j) {
    const Marker& o = markers_[static_cast<std::size_t>(j)];
    if (j != i && o.valid && (o.p - p).norm() < 2.0 * rr + 2.0) near[n_near++] = j;
  }
  const double sign = config_.dark_markers ? 1.0 : -1.0;
  mass = 0.0;
  for (int it = 0; it < config_.refine_iterations; ++it) {
    const int u0 = static_cast<int>(std::lround(p.x())), v0 = static_cast<int>(std::lround(p.y()));
    // Disc sums (offsets x, y from p): 1, x, y, x^2, xy, y^2, I, I x, I y; ring sums for the
    // plane's normal equations.
    Eigen::Matrix<double, 3, 3> D =
        Eigen::Matrix<double, 3, 3>::Zero();       // sum of [1 x y]^T [1 x y]
    Eigen::Vector3d DI = Eigen::Vector3d::Zero();  // sum of I [1 x y]
    Eigen::Matrix<double, 3, 3> R = Eigen::Matrix<double, 3, 3>::Zero();
    Eigen::Vector3d RI = Eigen::Vector3d::Zero();
    double nr = 0;
    for (int v = std::max(0, v0 - h); v <= std::min(image.rows - 1, v0 + h); ++v) {
      const std::uint8_t* row = image.ptr<std::uint8_t>(v);
      const double dy = v - p.y();
      for (int u = std::max(0, u0 - h); u <= std::min(image.cols - 1, u0 + h); ++u) {
        const double dx = u - p.x();
        const double d2 = dx * dx + dy * dy;
        if (d2 > rr2) continue;
        bool other = false;
        for (int a = 0; a < n_near && !other; ++a) {
          const Vec2& o = markers_[static_cast<std::size_t>(near[a])].p;
          other = (u - o.x()) * (u - o.x()) + (v - o.y()) * (v - o.y()) < d2;
        }
        if (other) continue;
        const double I = row[u];
        const Eigen::Vector3d q(1.0, dx, dy);
        if (d2 <= rw2) {
          D.noalias() += q * q.transpose();
          DI += I * q;
        } else {
          R.noalias() += q * q.transpose();
          RI += I * q;
          nr += 1;
        }
      }
    }
    // The surround plane b(x, y) = c0 + c1 x + c2 y; a flat level when the ring is too thin for
    // a plane (at the image border, or split with a neighbour).
    Eigen::Vector3d c(nr >= 8 ? RI(0) / nr : m.bright, 0.0, 0.0);
    if (nr >= 24) {
      const Eigen::LDLT<Eigen::Matrix3d> ldlt(R);
      if (ldlt.info() == Eigen::Success && ldlt.isPositive()) {
        const Eigen::Vector3d fit = ldlt.solve(RI);
        if (fit.allFinite()) c = fit;
      }
    }
    // Weights w = sign (b - I): mass = sum w, first moments sum w (x, y).
    const Eigen::Vector3d moments = sign * (D * c - DI);
    mass = moments(0);
    if (!(mass > 0)) return false;
    p += Vec2(moments(1), moments(2)) / mass;
  }
  return m.mass0 <= 0 ||
         (mass >= config_.min_mass_ratio * m.mass0 && mass <= m.mass0 / config_.min_mass_ratio);
}

void KltTracker::initialise(const cv::Mat& image) {
  blobs_.clear();
  std::vector<Blob> local;
  for (const Vec2& g : config_.initial_pixels) {
    local.clear();
    findBlobs(image, g, config_.search_radius, local);
    for (const Blob& b : local) {
      bool dup = false;
      for (const Blob& e : blobs_) dup = dup || (e.c - b.c).norm() < 1.0;
      if (!dup) blobs_.push_back(b);
    }
  }
  // One-to-one matching of ids to blobs, closest pairs first.
  struct Pair {
    double d;
    int marker, blob;
  };
  std::vector<Pair> pairs;
  for (int i = 0; i < k_; ++i)
    for (int b = 0; b < static_cast<int>(blobs_.size()); ++b) {
      const double d = (blobs_[static_cast<std::size_t>(b)].c -
                        config_.initial_pixels[static_cast<std::size_t>(i)])
                           .norm();
      if (d <= config_.search_radius) pairs.push_back({d, i, b});
    }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) { return a.d < b.d; });
  std::vector<int> of_marker(static_cast<std::size_t>(k_), -1), used(blobs_.size(), 0);
  for (const Pair& pr : pairs) {
    if (of_marker[static_cast<std::size_t>(pr.marker)] >= 0 ||
        used[static_cast<std::size_t>(pr.blob)])
      continue;
    of_marker[static_cast<std::size_t>(pr.marker)] = pr.blob;
    used[static_cast<std::size_t>(pr.blob)] = 1;
  }
  for (int i = 0; i < k_; ++i) {
    const Vec2& g = config_.initial_pixels[static_cast<std::size_t>(i)];
    if (of_marker[static_cast<std::size_t>(i)] < 0)
      throw std::runtime_error(describe("KltTracker: marker ", i, " not found within ",
                                        config_.search_radius, " px of its initial pixel (", g.x(),
                                        ", ", g.y(), ")"));
    const Blob& b = blobs_[static_cast<std::size_t>(of_marker[static_cast<std::size_t>(i)])];
    Marker& m = markers_[static_cast<std::size_t>(i)];
    m = Marker{};
    m.p = b.c;
    m.radius0 = b.radius;
    m.bright = b.bright;
    m.dark = b.dark;
    m.valid = true;
  }
  for (int i = 0; i < k_; ++i) {
    Marker& m = markers_[static_cast<std::size_t>(i)];
    double mass;
    Vec2 p = m.p;
    refine(image, i, p, mass);
    m.p = p;
    m.mass0 = mass;
  }
}

bool KltTracker::reacquire(const cv::Mat& image, int i) {
  Marker& m = markers_[static_cast<std::size_t>(i)];
  blobs_.clear();
  findBlobs(image, m.p, config_.search_radius, blobs_);
  double best = std::numeric_limits<double>::infinity();
  const Blob* pick = nullptr;
  for (const Blob& b : blobs_) {
    if (b.radius < 0.5 * m.radius0 || b.radius > 2.0 * m.radius0) continue;
    if (nearOther(i, b.c, 2.0 * m.radius0 + 2.0)) continue;  // another marker's blob
    const double d = (b.c - m.p).norm();
    if (d < best) {
      best = d;
      pick = &b;
    }
  }
  if (pick == nullptr) return false;
  Vec2 p = pick->c;
  double mass;
  if (!inside(image, p, m.radius0) || !refine(image, i, p, mass)) return false;
  m.p = p;
  m.valid = true;
  return true;
}

bool KltTracker::track(const TrackerFrame& frame, MarkerMeasurement& out) {
  DS_REQUIRE(frame.image != nullptr && frame.image->type() == CV_8UC1 && !frame.image->empty(),
             "KltTracker::track", "needs an 8-bit grey image");
  const cv::Mat& image = *frame.image;
  if (!initialised_) {
    initialise(image);
    initialised_ = true;
  } else {
    DS_REQUIRE(image.size() == prev_image_.size(), "KltTracker::track",
               "the image size changed between frames");
    // KLT runs on the region that holds every valid marker and all that its window can see
    // at the top pyramid level: the cost follows the markers' spread, not the image size.
    prev_pts_.clear();
    klt_ids_.clear();
    double umin = 1e300, vmin = 1e300, umax = -1e300, vmax = -1e300;
    for (int i = 0; i < k_; ++i) {
      const Marker& m = markers_[static_cast<std::size_t>(i)];
      if (!m.valid) continue;
      prev_pts_.emplace_back(static_cast<float>(m.p.x()), static_cast<float>(m.p.y()));
      klt_ids_.push_back(i);
      umin = std::min(umin, m.p.x());
      umax = std::max(umax, m.p.x());
      vmin = std::min(vmin, m.p.y());
      vmax = std::max(vmax, m.p.y());
    }
    if (!prev_pts_.empty()) {
      const double margin =
          config_.max_jump + (config_.window / 2 + 2) * double(1 << config_.pyramid_levels);
      const int x0 = std::max(0, static_cast<int>(std::floor(umin - margin)));
      const int y0 = std::max(0, static_cast<int>(std::floor(vmin - margin)));
      const int x1 = std::min(image.cols, static_cast<int>(std::ceil(umax + margin)) + 1);
      const int y1 = std::min(image.rows, static_cast<int>(std::ceil(vmax + margin)) + 1);
      const cv::Rect roi(x0, y0, x1 - x0, y1 - y0);
      for (cv::Point2f& q : prev_pts_)
        q -= cv::Point2f(static_cast<float>(x0), static_cast<float>(y0));
      // err: the mean absolute grey-level difference over the window (flags 0); the smallest
      // eigenvalue threshold is OpenCV's default.
      cv::calcOpticalFlowPyrLK(prev_image_(roi), image(roi), prev_pts_, next_pts_, status_, err_,
                               cv::Size(config_.window, config_.window), config_.pyramid_levels,
                               cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS,
                                                config_.max_iterations, config_.epsilon));
      for (cv::Point2f& q : next_pts_)
        q += cv::Point2f(static_cast<float>(x0), static_cast<float>(y0));
    }
    // Predictions first (every marker's), then the refinement that uses its neighbours'.
    std::vector<Vec2>& prev = previous_;
    for (int i = 0; i < k_; ++i)
      prev[static_cast<std::size_t>(i)] = markers_[static_cast<std::size_t>(i)].p;
    for (std::size_t a = 0; a < klt_ids_.size(); ++a) {
      Marker& m = markers_[static_cast<std::size_t>(klt_ids_[a])];
      const Vec2 q(next_pts_[a].x, next_pts_[a].y);
      if (!status_[a] || !q.allFinite() || (q - m.p).norm() > config_.max_jump ||
          !(static_cast<double>(err_[a]) <= config_.max_klt_error)) {
        m.valid = false;
        continue;
      }
      m.p = q;
    }
    for (std::size_t a = 0; a < klt_ids_.size(); ++a) {
      const int i = klt_ids_[a];
      Marker& m = markers_[static_cast<std::size_t>(i)];
      if (!m.valid) continue;
      Vec2 p = m.p;
      double mass;
      const bool ok = refine(image, i, p, mass) && inside(image, p, m.radius0) &&
                      (p - prev[static_cast<std::size_t>(i)]).norm() <= config_.max_jump;
      if (ok) {
        m.p = p;
      } else {
        m.valid = false;
        m.p = prev[static_cast<std::size_t>(i)];  // search from the last good position
      }
    }
    for (int i = 0; i < k_; ++i)
      if (!markers_[static_cast<std::size_t>(i)].valid) reacquire(image, i);
  }
  image.copyTo(prev_image_);
  if (out.s.size() != 2 * k_) out.s.resize(2 * k_);
  if (static_cast<int>(out.valid.size()) != k_) out.valid.assign(static_cast<std::size_t>(k_), 0);
  for (int i = 0; i < k_; ++i) {
    const Marker& m = markers_[static_cast<std::size_t>(i)];
    out.valid[static_cast<std::size_t>(i)] = m.valid ? 1 : 0;
    if (m.valid) {
      out.s.segment<2>(2 * i) = m.p;
    } else {
      out.s.segment<2>(2 * i).setConstant(std::nan(""));
    }
  }
  out.time = frame.time;
  out.frame = frames_++;
  out.ready = true;
  return true;
}

}  // namespace deformservo
