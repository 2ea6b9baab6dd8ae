#include <cfloat>
#include <cmath>

#include <deformservo/core/check.hpp>
#include <deformservo/tracking/pyramidal_lk.hpp>

namespace deformservo {

namespace {

/// OpenCV's BORDER_REFLECT_101: ... 2 1 | 0 1 2 ... n-1 | n-2 ...
int reflect101(int i, int n) {
  if (n == 1) return 0;
  while (i < 0 || i >= n) i = i < 0 ? -i : 2 * n - 2 - i;
  return i;
}

/// The window whose top-left corner is at tl lies too far outside the level for any of it to
/// see the image (floor(tl) < -win or >= the size; NaN too). Checked before Bilinear, whose
/// conversion to int it keeps in range.
bool outside(const cv::Point2f& tl, int rows, int cols, int win) {
  const auto w = static_cast<float>(win);
  return !(tl.x >= -w && tl.x < static_cast<float>(cols) && tl.y >= -w &&
           tl.y < static_cast<float>(rows));
}

/// Bilinear weights of the sub-pixel part of a window's top-left corner (not outside()).
struct Bilinear {
  int x, y;  // the corner's integer pixel
  float w00, w01, w10, w11;
  explicit Bilinear(const cv::Point2f& tl)
      : x(static_cast<int>(std::floor(tl.x))), y(static_cast<int>(std::floor(tl.y))) {
    const float a = tl.x - static_cast<float>(x), b = tl.y - static_cast<float>(y);
    w00 = (1.f - a) * (1.f - b);
    w01 = a * (1.f - b);
    w10 = (1.f - a) * b;
    w11 = a * b;
  }
};

/// Pixel (x, y) of the window at `w` in a rows x cols level (reflect-101 beyond its border, as
/// OpenCV pads its pyramid).
float sample(const std::vector<float>& buf, int rows, int cols, const Bilinear& w, int x, int y) {
  const int x0 = reflect101(w.x + x, cols), x1 = reflect101(w.x + x + 1, cols);
  const int y0 = reflect101(w.y + y, rows), y1 = reflect101(w.y + y + 1, rows);
  const float* r0 = buf.data() + static_cast<std::ptrdiff_t>(y0) * cols;
  const float* r1 = buf.data() + static_cast<std::ptrdiff_t>(y1) * cols;
  return w.w00 * r0[x0] + w.w01 * r0[x1] + w.w10 * r1[x0] + w.w11 * r1[x1];
}

/// The win x win window at `w` of buf into out (row-major); no clamping when the window and
/// its bilinear neighbours lie inside the level.
void gather(const std::vector<float>& buf, int rows, int cols, const Bilinear& w, int win,
            float* out) {
  if (w.x >= 0 && w.y >= 0 && w.x + win < cols && w.y + win < rows) {
    for (int y = 0; y < win; ++y) {
      const float* r0 = buf.data() + static_cast<std::ptrdiff_t>(w.y + y) * cols + w.x;
      const float* r1 = r0 + cols;
      float* o = out + static_cast<std::ptrdiff_t>(y) * win;
      for (int x = 0; x < win; ++x)
        o[x] = w.w00 * r0[x] + w.w01 * r0[x + 1] + w.w10 * r1[x] + w.w11 * r1[x + 1];
    }
    return;
  }
  for (int y = 0; y < win; ++y)
    for (int x = 0; x < win; ++x) out[y * win + x] = sample(buf, rows, cols, w, x, y);
}

/// The gradients of the rows x cols level `img` over the win x win window at w, into wx, wy;
/// g: scratch of 2 (win + 1)^2 floats.
void gradients(const std::vector<float>& img, int rows, int cols, const Bilinear& w, int win,
               float* g, float* wx, float* wy) {
  // Scharr [3 10 3] x [-1 0 1] / 32 (grey levels per pixel) at the (win + 1)^2 pixels the
  // window's bilinear samples read; zero outside the level, as OpenCV pads its derivatives.
  const int m = win + 1;
  float* gx = g;
  float* gy = g + m * m;
  auto at = [&](int x, int y) {
    return img[static_cast<std::size_t>(reflect101(y, rows)) * static_cast<std::size_t>(cols) +
               static_cast<std::size_t>(reflect101(x, cols))];
  };
  for (int j = 0; j < m; ++j) {
    const int y = w.y + j;
    for (int i = 0; i < m; ++i) {
      const int x = w.x + i;
      const auto k = static_cast<std::size_t>(j * m + i);
      if (x < 0 || x >= cols || y < 0 || y >= rows) {
        gx[k] = gy[k] = 0.f;
        continue;
      }
      const float ul = at(x - 1, y - 1), u = at(x, y - 1), ur = at(x + 1, y - 1);
      const float l = at(x - 1, y), r = at(x + 1, y);
      const float dl = at(x - 1, y + 1), d = at(x, y + 1), dr = at(x + 1, y + 1);
      gx[k] = (3.f * (ur - ul) + 10.f * (r - l) + 3.f * (dr - dl)) * (1.f / 32.f);
      gy[k] = (3.f * (dl - ul) + 10.f * (d - u) + 3.f * (dr - ur)) * (1.f / 32.f);
    }
  }
  for (int y = 0; y < win; ++y) {
    for (int x = 0; x < win; ++x) {
      const auto a = static_cast<std::size_t>(y * m + x), b = a + static_cast<std::size_t>(m);
      const auto k = static_cast<std::size_t>(y * win + x);
      wx[k] = w.w00 * gx[a] + w.w01 * gx[a + 1] + w.w10 * gx[b] + w.w11 * gx[b + 1];
      wy[k] = w.w00 * gy[a] + w.w01 * gy[a + 1] + w.w10 * gy[b] + w.w11 * gy[b + 1];
    }
  }
}

template <typename T>
void growTo(std::vector<T>& v, std::size_t n) {
  if (v.size() < n) v.resize(n);  // never shrinks: the size is the buffer's capacity
}

}  // namespace

void PyramidalLkConfig::validate() const {
  DS_REQUIRE(window >= 3 && window % 2 == 1 && window <= 101, "PyramidalLkConfig.window",
             describe("must be odd in 3..101, got ", window));
  DS_REQUIRE(levels >= 0 && levels <= 5, "PyramidalLkConfig.levels",
             describe("must lie in 0..5, got ", levels));
  // OpenCV's bounds on the criteria: 1..100 iterations, epsilon up to 10 px.
  DS_REQUIRE(max_iterations > 0 && max_iterations <= 100, "PyramidalLkConfig.max_iterations",
             describe("must lie in 1..100, got ", max_iterations));
  DS_REQUIRE(std::isfinite(epsilon) && epsilon > 0 && epsilon <= 10, "PyramidalLkConfig.epsilon",
             describe("must lie in (0, 10] px, got ", epsilon));
  DS_REQUIRE(std::isfinite(min_eigen) && min_eigen > 0, "PyramidalLkConfig.min_eigen",
             describe("must be > 0, got ", min_eigen));
}

PyramidalLk::PyramidalLk(PyramidalLkConfig config) : config_(config) {
  config_.validate();
  prev_.resize(static_cast<std::size_t>(config_.levels + 1));
  next_.resize(static_cast<std::size_t>(config_.levels + 1));
  const auto area = static_cast<std::size_t>(config_.window * config_.window);
  wi_.resize(area);
  wx_.resize(area);
  wy_.resize(area);
  wj_.resize(area);
  const auto patch = static_cast<std::size_t>((config_.window + 1) * (config_.window + 1));
  g_.resize(2 * patch);
}

void PyramidalLk::reserve(int rows, int cols) {
  DS_REQUIRE(rows > 0 && cols > 0, "PyramidalLk::reserve", "needs a positive size");
  growTo(row_, static_cast<std::size_t>(cols));
  for (int l = 0; l <= config_.levels; ++l) {
    const auto n = static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols);
    growTo(prev_[static_cast<std::size_t>(l)].img, n);
    growTo(next_[static_cast<std::size_t>(l)].img, n);
    rows = (rows + 1) / 2;
    cols = (cols + 1) / 2;
  }
}

void PyramidalLk::build(const cv::Mat& src, std::vector<Level>& pyramid) {
  Level& base = pyramid[0];
  base.rows = src.rows;
  base.cols = src.cols;
  for (int y = 0; y < src.rows; ++y) {
    const unsigned char* s = src.ptr<unsigned char>(y);
    float* d = base.img.data() + static_cast<std::ptrdiff_t>(y) * src.cols;
    for (int x = 0; x < src.cols; ++x) d[x] = static_cast<float>(s[x]);
  }
  // Each level above: the 5-tap binomial [1 4 6 4 1]/16 in y then x, every second pixel
  // (OpenCV's pyrDown). Only levels_ of them: as OpenCV's buildOpticalFlowPyramid, no level
  // whose side is not larger than the window.
  for (std::size_t l = 1; l <= static_cast<std::size_t>(levels_); ++l) {
    const Level& a = pyramid[l - 1];
    Level& b = pyramid[l];
    b.rows = (a.rows + 1) / 2;
    b.cols = (a.cols + 1) / 2;
    for (int y = 0; y < b.rows; ++y) {
      const float* r[5];
      for (int k = 0; k < 5; ++k)
        r[k] =
            a.img.data() + static_cast<std::ptrdiff_t>(reflect101(2 * y + k - 2, a.rows)) * a.cols;
      for (int x = 0; x < a.cols; ++x)
        row_[static_cast<std::size_t>(x)] =
            r[0][x] + 4.f * (r[1][x] + r[3][x]) + 6.f * r[2][x] + r[4][x];
      float* d = b.img.data() + static_cast<std::ptrdiff_t>(y) * b.cols;
      const float* t = row_.data();
      auto at = [&](int i) { return t[reflect101(i, a.cols)]; };
      for (int x = 0; x < b.cols; ++x) {
        const bool inside = 2 * x - 2 >= 0 && 2 * x + 2 < a.cols;
        const float* c = t + 2 * x;
        const float sum = inside ? c[-2] + 4.f * (c[-1] + c[1]) + 6.f * c[0] + c[2]
                                 : at(2 * x - 2) + 4.f * (at(2 * x - 1) + at(2 * x + 1)) +
                                       6.f * at(2 * x) + at(2 * x + 2);
        // Rounded to grey levels as pyrDown; sums are >= 0, so truncation is floor (and
        // vectorises).
        d[x] = static_cast<float>(static_cast<int>(sum * (1.f / 256.f) + 0.5f));
      }
    }
  }
}

bool PyramidalLk::trackPoint(const cv::Point2f& p, cv::Point2f& q, float& err) {
  const int win = config_.window;
  const float half = 0.5f * static_cast<float>(win - 1);
  const cv::Point2f halfwin(half, half);
  const float area = static_cast<float>(win * win);
  const auto eps2 = static_cast<float>(config_.epsilon * config_.epsilon);
  cv::Point2f c;  // the point's estimate in `next`, in the current level's pixels
  for (int l = levels_; l >= 0; --l) {
    const Level& I = prev_[static_cast<std::size_t>(l)];
    const Level& J = next_[static_cast<std::size_t>(l)];
    const float scale = 1.f / static_cast<float>(1 << l);
    c = l == levels_ ? p * scale : c * 2.f;
    const cv::Point2f tp = p * scale - halfwin;
    if (outside(tp, I.rows, I.cols, win)) {
      if (l == 0) return false;
      continue;
    }
    const Bilinear wp(tp);
    // G = sum of [Ix^2 IxIy; IxIy Iy^2] over prev's window, and that window itself.
    const int n = win * win;
    gather(I.img, I.rows, I.cols, wp, win, wi_.data());
    gradients(I.img, I.rows, I.cols, wp, win, g_.data(), wx_.data(), wy_.data());
    double s11 = 0.0, s12 = 0.0, s22 = 0.0;
    for (int k = 0; k < n; ++k) {
      const auto gx = static_cast<double>(wx_[static_cast<std::size_t>(k)]);
      const auto gy = static_cast<double>(wy_[static_cast<std::size_t>(k)]);
      s11 += gx * gx;
      s12 += gx * gy;
      s22 += gy * gy;
    }
    // OpenCV's units: its G is sum(g g^T) / 1024 (raw Scharr derivatives, 32 g, scaled by
    // 2^-20), its threshold min eig(G) / area and its singularity test det(G) < FLT_EPSILON.
    const double det = s11 * s22 - s12 * s12;
    const double min_eig = (s22 + s11 - std::sqrt((s11 - s22) * (s11 - s22) + 4.0 * s12 * s12)) /
                           (2.0 * 1024.0 * static_cast<double>(area));
    if (!(min_eig >= config_.min_eigen) ||
        det / (1024.0 * 1024.0) < static_cast<double>(FLT_EPSILON)) {
      if (l == 0) return false;
      continue;
    }
    const auto a11 = static_cast<float>(s11), a12 = static_cast<float>(s12),
               a22 = static_cast<float>(s22);
    const auto inv = static_cast<float>(1.0 / det);
    cv::Point2f tl = c - halfwin, prev_delta(0.f, 0.f);
    for (int j = 0; j < config_.max_iterations; ++j) {
      if (outside(tl, J.rows, J.cols, win)) {
        if (l == 0) return false;
        break;
      }
      const Bilinear wn(tl);
      gather(J.img, J.rows, J.cols, wn, win, wj_.data());
      float b1 = 0.f, b2 = 0.f;
      for (int k = 0; k < n; ++k) {
        const auto kk = static_cast<std::size_t>(k);
        const float diff = wj_[kk] - wi_[kk];
        b1 += diff * wx_[kk];
        b2 += diff * wy_[kk];
      }
      const cv::Point2f delta((a12 * b2 - a22 * b1) * inv, (a12 * b1 - a11 * b2) * inv);
      tl += delta;
      if (delta.dot(delta) <= eps2) break;
      // An oscillation between two positions: stop half-way.
      if (j > 0 && std::abs(delta.x + prev_delta.x) < 0.01f &&
          std::abs(delta.y + prev_delta.y) < 0.01f) {
        tl -= delta * 0.5f;
        break;
      }
      prev_delta = delta;
    }
    c = tl + halfwin;
  }
  if (outside(c - halfwin, next_[0].rows, next_[0].cols, win)) return false;
  const Bilinear wn(c - halfwin);
  gather(next_[0].img, next_[0].rows, next_[0].cols, wn, win, wj_.data());
  float sum = 0.f;
  for (std::size_t k = 0; k < wi_.size(); ++k) sum += std::abs(wj_[k] - wi_[k]);
  err = sum / area;
  q = c;
  return true;
}

void PyramidalLk::track(const cv::Mat& prev, const cv::Mat& next,
                        const std::vector<cv::Point2f>& from, std::vector<cv::Point2f>& to,
                        std::vector<unsigned char>& status, std::vector<float>& err) {
  DS_REQUIRE(prev.type() == CV_8UC1 && next.type() == CV_8UC1 && !prev.empty(),
             "PyramidalLk::track", "needs 8-bit grey images");
  DS_REQUIRE(prev.size() == next.size(), "PyramidalLk::track", "the images differ in size");
  reserve(prev.rows, prev.cols);
  levels_ = 0;
  for (int r = prev.rows, c = prev.cols; levels_ < config_.levels; ++levels_) {
    r = (r + 1) / 2;
    c = (c + 1) / 2;
    if (r <= config_.window || c <= config_.window) break;
  }
  build(prev, prev_);
  build(next, next_);
  to.resize(from.size());
  status.resize(from.size());
  err.resize(from.size());
  for (std::size_t i = 0; i < from.size(); ++i) {
    to[i] = from[i];
    err[i] = 0.f;
    const bool finite = std::isfinite(from[i].x) && std::isfinite(from[i].y);
    status[i] = finite && trackPoint(from[i], to[i], err[i]) ? 1 : 0;
  }
}

}  // namespace deformservo
