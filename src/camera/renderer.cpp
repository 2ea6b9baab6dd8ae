#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>
#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/imgproc.hpp>

#include <deformservo/camera/renderer.hpp>
#include <deformservo/core/check.hpp>

namespace deformservo {

void RenderConfig::validate() const {
  DS_REQUIRE(std::isfinite(marker_radius) && marker_radius > 0, "RenderConfig.marker_radius",
             describe("must be > 0 (m), got ", marker_radius));
  for (double l : {background_level, object_level, marker_level})
    DS_REQUIRE(std::isfinite(l) && l >= 0 && l <= 255, "RenderConfig.*_level",
               describe("grey levels must lie in [0, 255], got ", l));
  DS_REQUIRE(std::isfinite(noise_mean), "RenderConfig.noise_mean", "must be finite");
  DS_REQUIRE(std::isfinite(noise_std) && noise_std >= 0, "RenderConfig.noise_std",
             describe("must be >= 0, got ", noise_std));
  DS_REQUIRE(std::isfinite(frame_rate) && frame_rate > 0, "RenderConfig.frame_rate",
             describe("frames per second must be > 0, got ", frame_rate));
  DS_REQUIRE(std::isfinite(first_frame_time), "RenderConfig.first_frame_time", "must be finite");
  DS_REQUIRE(std::isfinite(ambient) && ambient >= 0 && ambient <= 1, "RenderConfig.ambient",
             describe("must lie in [0, 1], got ", ambient));
  DS_REQUIRE(supersampling >= 1 && supersampling <= 128, "RenderConfig.supersampling",
             describe("must be in 1..128, got ", supersampling));
}

namespace {

std::uint64_t splitmix64(std::uint64_t& x) {
  std::uint64_t z = (x += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

inline std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

/// out = in + noise, rounded to nearest and clamped to [0, 255], n pixels.
void addNoiseRow(const float* in, const float* noise, std::uint8_t* out, int n) {
  int i = 0;
#if CV_SIMD
  constexpr int F = cv::v_float32::nlanes;
  for (; i + 4 * F <= n; i += 4 * F) {
    const cv::v_int32 a = cv::v_round(cv::vx_load(in + i) + cv::vx_load(noise + i));
    const cv::v_int32 b = cv::v_round(cv::vx_load(in + i + F) + cv::vx_load(noise + i + F));
    const cv::v_int32 c = cv::v_round(cv::vx_load(in + i + 2 * F) + cv::vx_load(noise + i + 2 * F));
    const cv::v_int32 d = cv::v_round(cv::vx_load(in + i + 3 * F) + cv::vx_load(noise + i + 3 * F));
    cv::v_store(out + i, cv::v_pack_u(cv::v_pack(a, b), cv::v_pack(c, d)));
  }
#endif
  for (; i < n; ++i) out[i] = cv::saturate_cast<std::uint8_t>(in[i] + noise[i]);
}

/// The same for exact grey levels: out = in + noise (the noise already rounded), clamped to
/// [0, 255]; `out` may be `in`.
void addNoiseRow(const std::uint8_t* in, const std::int16_t* noise, std::uint8_t* out, int n) {
  int i = 0;
#if CV_SIMD
  constexpr int H = cv::v_int16::nlanes;
  for (; i + 2 * H <= n; i += 2 * H) {
    cv::v_uint16 lo, hi;
    cv::v_expand(cv::vx_load(in + i), lo, hi);
    const cv::v_int16 a = cv::v_reinterpret_as_s16(lo) + cv::vx_load(noise + i);
    const cv::v_int16 b = cv::v_reinterpret_as_s16(hi) + cv::vx_load(noise + i + H);
    cv::v_store(out + i, cv::v_pack_u(a, b));
  }
#endif
  for (; i < n; ++i) out[i] = cv::saturate_cast<std::uint8_t>(int{in[i]} + int{noise[i]});
}

}  // namespace

MarkerRenderer::MarkerRenderer(PinholeCamera camera, RenderConfig config)
    : camera_(std::move(camera)),
      config_((config.validate(), config)),  // named errors before the clock checks its own
      clock_(config.frame_rate, config.first_frame_time) {
  reseed(config_.noise_seed);
}

void MarkerRenderer::reseed(std::uint64_t seed) {
  std::uint64_t x = seed;
  for (std::uint64_t& s : rng_) s = splitmix64(x);
  if (!(config_.noise_std > 0.0)) return;
  // Drawing a Gaussian for every pixel of every frame cost most of a frame's rendering; the
  // pool is drawn once and each row then only adds a segment of it (a vectorised stream).
  // Horizontal neighbours are distinct draws; vertical neighbours and the same pixel in
  // successive frames come from independent row offsets, so they share a draw with
  // probability ~1/size. The pool holds several frames (2^21 draws: 6.8 frames of 640 x 480).
  const CameraIntrinsics& K = camera_.intrinsics();
  const std::size_t size =
      std::max<std::size_t>(std::size_t{1} << 21, 4 * static_cast<std::size_t>(K.width) *
                                                      static_cast<std::size_t>(K.height));
  noise_pool_.resize(size);
  // Marsaglia's polar method on 53-bit uniforms: exact normal draws, tails included.
  const auto uniform = [this] { return static_cast<double>(nextRandom() >> 11) * 0x1.0p-53; };
  double sum = 0.0, sum2 = 0.0;
  for (std::size_t i = 0; i < size;) {
    const double u = 2 * uniform() - 1, v = 2 * uniform() - 1, s = u * u + v * v;
    if (!(s > 0.0 && s < 1.0)) continue;
    const double f = std::sqrt(-2 * std::log(s) / s);
    for (const double z : {u * f, v * f}) {
      if (i == size) break;
      const float zf = static_cast<float>(z);
      noise_pool_[i++] = zf;
      sum += static_cast<double>(zf);
      sum2 += static_cast<double>(zf) * static_cast<double>(zf);
    }
  }
  // Standardised: the pool, reused by every frame, has exactly zero mean and unit variance (no
  // fixed offset or gain hidden in a finite sample).
  const double n = static_cast<double>(size), m = sum / n;
  const double gain = config_.noise_std / std::sqrt(sum2 / n - m * m);
  for (float& z : noise_pool_)
    z = static_cast<float>(config_.noise_mean + gain * (static_cast<double>(z) - m));
  // Added to an integer grey level, noise rounds as the level plus the rounded noise; beyond
  // +-256 levels the output saturates either way.
  noise_levels_.resize(size);
  for (std::size_t i = 0; i < size; ++i)
    noise_levels_[i] = static_cast<std::int16_t>(std::clamp(cvRound(noise_pool_[i]), -256, 256));
}

std::uint64_t MarkerRenderer::nextRandom() {
  const std::uint64_t result = rotl(rng_[1] * 5, 7) * 9;
  const std::uint64_t t = rng_[1] << 17;
  rng_[2] ^= rng_[0];
  rng_[3] ^= rng_[1];
  rng_[1] ^= rng_[2];
  rng_[0] ^= rng_[3];
  rng_[2] ^= t;
  rng_[3] = rotl(rng_[3], 45);
  return result;
}

std::size_t MarkerRenderer::nextIndex(std::size_t n) {
  return static_cast<std::size_t>(((nextRandom() >> 32) * static_cast<std::uint64_t>(n)) >> 32);
}

void MarkerRenderer::render(const SceneView& view, cv::Mat& image) {
  renderWith(camera_, view, image);
}

void MarkerRenderer::render(const SceneView& view, const CameraPose& pose, cv::Mat& image) {
  renderWith(camera_.withPose(pose), view, image);
}

void MarkerRenderer::render(const std::vector<Vec3>& markers, cv::Mat& image) {
  SceneView view;
  view.markers = &markers;
  renderWith(camera_, view, image);
}

bool MarkerRenderer::drawDisc(cv::Mat& image, const Vec2& c, double r, double level, int S) {
  CV_Assert(image.type() == CV_32FC1);
  if (!(r > 0) || !c.allFinite()) return false;
  // A pixel's tent footprint spans +-1 px: it is fully inside the disc when d + sqrt2 <= r.
  const double reach = r + 1.5;
  const int i0 = std::max(0, static_cast<int>(std::floor(c.x() - reach)));
  const int i1 = std::min(image.cols - 1, static_cast<int>(std::ceil(c.x() + reach)));
  const int j0 = std::max(0, static_cast<int>(std::floor(c.y() - reach)));
  const int j1 = std::min(image.rows - 1, static_cast<int>(std::ceil(c.y() + reach)));
  if (i0 > i1 || j0 > j1) return false;
  const double sqrt2 = 1.4142135623730951;
  const double r2 = r * r;
  const int n = 2 * S;
  // Rows of the footprint (y offsets) and their tent weights, which sum to 1.
  double off[256], w[256];
  for (int k = 0; k < n; ++k) {
    off[k] = -1.0 + (k + 0.5) / S;
    w[k] = (1.0 - std::abs(off[k])) / S;
  }
  // Integral of the tent 1 - |t| from 0 to t, t in [-1, 1].
  const auto F = [](double t) { return t >= 0 ? t - 0.5 * t * t : t + 0.5 * t * t; };
  bool touched = false;
  for (int j = j0; j <= j1; ++j) {
    float* row = image.ptr<float>(j);
    const double dy = j - c.y();
    for (int i = i0; i <= i1; ++i) {
      const double dx = i - c.x();
      const double d = std::sqrt(dx * dx + dy * dy);
      double a;
      if (d + sqrt2 <= r) {
        a = 1.0;
      } else if (d - sqrt2 >= r) {
        continue;
      } else {
        // Per row, the chord of the disc is integrated exactly against the x tent.
        a = 0.0;
        for (int l = 0; l < n; ++l) {
          const double yy = dy + off[l];
          const double rem = r2 - yy * yy;
          if (rem <= 0) continue;
          const double h = std::sqrt(rem);
          const double t0 = std::max(-1.0, -h - dx), t1 = std::min(1.0, h - dx);
          if (t1 > t0) a += w[l] * (F(t1) - F(t0));
        }
        if (a <= 0.0) continue;
      }
      touched = true;
      row[i] = static_cast<float>((1.0 - a) * static_cast<double>(row[i]) + a * level);
    }
  }
  return touched;
}

void MarkerRenderer::renderWith(const PinholeCamera& cam, const SceneView& view, cv::Mat& image) {
  DS_REQUIRE(view.markers != nullptr, "MarkerRenderer::render", "SceneView.markers is null");
  const std::size_t k = view.markers->size();
  DS_REQUIRE(view.visible == nullptr || view.visible->empty() || view.visible->size() == k,
             "MarkerRenderer::render", "SceneView.visible must have one flag per marker");
  DS_REQUIRE(view.radii == nullptr || view.radii->size() == k, "MarkerRenderer::render",
             "SceneView.radii must have one radius per marker");
  if (view.radii != nullptr)
    for (double r : *view.radii)
      DS_REQUIRE(std::isfinite(r) && r > 0, "MarkerRenderer::render",
                 describe("SceneView.radii must be positive (m), got ", r));
  const CameraIntrinsics& K = cam.intrinsics();
  image.create(K.height, K.width, CV_8UC1);
  // By rows: cv::Mat::setTo allocates a scalar buffer on every call.
  const std::uint8_t background = cv::saturate_cast<std::uint8_t>(config_.background_level);
  for (int j = 0; j < image.rows; ++j) {
    std::uint8_t* row = image.ptr<std::uint8_t>(j);
    std::fill(row, row + image.cols, background);
  }
  if (view.outline != nullptr && view.outline->size() >= 3) {
    constexpr int kShift = 8;  // sub-pixel vertices: 1/256 px
    polygon_.clear();
    bool ok = true;
    for (const Vec3& p : *view.outline) {
      Vec2 px;
      if (!cam.project(p, px)) {
        ok = false;
        break;
      }
      polygon_.emplace_back(static_cast<int>(std::lround(px.x() * (1 << kShift))),
                            static_cast<int>(std::lround(px.y() * (1 << kShift))));
    }
    if (ok) {
      const cv::Point* pts = polygon_.data();
      const int npts = static_cast<int>(polygon_.size());
      cv::fillPoly(image, &pts, &npts, 1, cv::Scalar(config_.object_level), cv::LINE_AA, kShift);
    }
  }
  if (view.facets != nullptr) drawFacets(cam, *view.facets, image);
  // Only rows a disc can reach are blended in floating point (work_); the others keep the
  // exact grey levels of `image`, so most of the frame is never converted to float and back.
  work_.create(image.size(), CV_32F);
  float_rows_.assign(static_cast<std::size_t>(image.rows), 0);
  to_draw_.clear();
  truth_.pixels.resize(k);
  truth_.radii.resize(k);
  truth_.drawn.assign(k, 0);
  for (std::size_t i = 0; i < k; ++i) {
    const Vec3& r = (*view.markers)[i];
    Vec2 px;
    if (!cam.project(r, px)) {
      truth_.pixels[i].setConstant(std::nan(""));
      truth_.radii[i] = 0.0;
      continue;
    }
    const double radius = view.radii ? (*view.radii)[i] : config_.marker_radius;
    truth_.pixels[i] = px;
    truth_.radii[i] = cam.radiusInPixels(radius, cam.depth(r));
    if (!markerValid(view.visible, static_cast<int>(i))) continue;
    if (!(truth_.radii[i] > 0) || !px.allFinite()) continue;  // drawDisc draws nothing
    // drawDisc's rows: its reach r + 1.5 px either side of the centre.
    const double reach = truth_.radii[i] + 1.5;
    const double lo = std::max(0.0, std::floor(px.y() - reach));
    const double hi = std::min(image.rows - 1.0, std::ceil(px.y() + reach));
    if (!(lo <= hi)) continue;
    std::fill(float_rows_.begin() + static_cast<std::ptrdiff_t>(lo),
              float_rows_.begin() + static_cast<std::ptrdiff_t>(hi) + 1, std::uint8_t{1});
    to_draw_.push_back(i);
  }
  // Runs of rows [a, b) with the same flag.
  const auto forRuns = [this](int rows, auto&& f) {
    for (int a = 0; a < rows;) {
      int b = a + 1;
      while (b < rows &&
             float_rows_[static_cast<std::size_t>(b)] == float_rows_[static_cast<std::size_t>(a)])
        ++b;
      f(a, b, float_rows_[static_cast<std::size_t>(a)] != 0);
      a = b;
    }
  };
  forRuns(image.rows, [&](int a, int b, bool blended) {
    if (!blended) return;
    cv::Mat dst = work_.rowRange(a, b);
    image.rowRange(a, b).convertTo(dst, CV_32F);
  });
  for (std::size_t i : to_draw_)
    truth_.drawn[i] = drawDisc(work_, truth_.pixels[i], truth_.radii[i], config_.marker_level,
                               config_.supersampling)
                          ? 1
                          : 0;
  if (!noise_pool_.empty()) {
    const int w = image.cols;
    const std::size_t starts = noise_pool_.size() - static_cast<std::size_t>(w) + 1;
    for (int j = 0; j < image.rows; ++j) {
      const std::size_t o = nextIndex(starts);
      std::uint8_t* out = image.ptr<std::uint8_t>(j);
      if (float_rows_[static_cast<std::size_t>(j)])
        addNoiseRow(work_.ptr<float>(j), noise_pool_.data() + o, out, w);
      else
        addNoiseRow(out, noise_levels_.data() + o, out, w);
    }
  } else {
    forRuns(image.rows, [&](int a, int b, bool blended) {
      cv::Mat dst = image.rowRange(a, b);  // rounds and saturates
      if (blended)
        work_.rowRange(a, b).convertTo(dst, CV_8U, 1.0, config_.noise_mean);
      else if (config_.noise_mean != 0.0)
        dst.convertTo(dst, CV_8U, 1.0, config_.noise_mean);
    });
  }
}

void MarkerRenderer::drawFacets(const PinholeCamera& cam, const std::vector<Facet>& facets,
                                cv::Mat& image) {
  constexpr int kShift = 8;  // sub-pixel vertices: 1/256 px
  const CameraPose& pose = cam.pose();
  const Vec3 eye = -pose.R_cw.transpose() * pose.t_cw;  // camera centre (world)
  facet_order_.clear();
  for (std::size_t f = 0; f < facets.size(); ++f) {
    const Facet& F = facets[f];
    DS_REQUIRE(F.n == 3 || F.n == 4, "MarkerRenderer::render",
               describe("a facet has 3 or 4 vertices, got ", F.n));
    Vec3 c = Vec3::Zero();
    bool in_front = true;
    for (int j = 0; j < F.n; ++j) {
      c += F.v[static_cast<std::size_t>(j)];
      in_front = in_front && cam.depth(F.v[static_cast<std::size_t>(j)]) > 1e-3;
    }
    if (!in_front) continue;  // no clipping at the image plane: a facet is whole or not drawn
    c /= F.n;
    Vec3 normal = (F.v[1] - F.v[0]).cross(F.v[2] - F.v[0]);
    if (F.n == 4) normal += (F.v[2] - F.v[0]).cross(F.v[3] - F.v[0]);
    const double area2 = normal.norm();
    if (!(area2 > 0)) continue;
    const Vec3 sight = (eye - c).normalized();
    const double cosine = normal.dot(sight) / area2;
    if (F.cull && cosine <= 0) continue;
    const double shade = config_.ambient + (1.0 - config_.ambient) * std::abs(cosine);
    facet_order_.push_back({cam.depth(c), f, config_.object_level * F.albedo * shade});
  }
  std::sort(facet_order_.begin(), facet_order_.end(), [](const FacetOrder& a, const FacetOrder& b) {
    return a.depth > b.depth || (a.depth == b.depth && a.index < b.index);
  });
  cv::Point pts[4];
  for (const FacetOrder& o : facet_order_) {
    const Facet& F = facets[o.index];
    bool ok = true;
    for (int j = 0; j < F.n && ok; ++j) {
      Vec2 px;
      ok = cam.project(F.v[static_cast<std::size_t>(j)], px) && px.allFinite() &&
           px.cwiseAbs().maxCoeff() < 1e6;
      if (ok) {
        pts[j] = cv::Point(static_cast<int>(std::lround(px.x() * (1 << kShift))),
                           static_cast<int>(std::lround(px.y() * (1 << kShift))));
      }
    }
    if (!ok) continue;
    cv::fillConvexPoly(image, pts, F.n, cv::Scalar(std::clamp(o.level, 0.0, 255.0)), cv::LINE_AA,
                       kShift);
  }
}

FrameClock::FrameClock(double rate, double t0) : rate_(rate), t0_(t0) {
  DS_REQUIRE(std::isfinite(rate) && rate > 0, "FrameClock.rate",
             describe("frames per second must be > 0, got ", rate));
  DS_REQUIRE(std::isfinite(t0), "FrameClock.t0", "must be finite");
}

bool FrameClock::due(double t) {
  // A tolerance of 1e-9 frame absorbs the rounding of t accumulated from fixed ticks.
  const double n = std::floor((t - t0_) * rate_ + 1e-9);
  if (!(n > static_cast<double>(last_))) return false;
  last_ = static_cast<long>(n);
  return true;
}

void FrameClock::reset(double t0) {
  DS_REQUIRE(std::isfinite(t0), "FrameClock.t0", "must be finite");
  t0_ = t0;
  last_ = -1;
}

}  // namespace deformservo
