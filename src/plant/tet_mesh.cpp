#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include <Eigen/Dense>

#include <deformservo/core/check.hpp>
#include <deformservo/plant/tet_mesh.hpp>

namespace deformservo::plant {

namespace {

double signedVolume(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  return (b - a).dot((c - a).cross(d - a)) / 6.0;
}

}  // namespace

double TetMesh::volume(int t, const std::vector<Vec3>& x) const {
  const auto& q = tets[static_cast<std::size_t>(t)];
  return signedVolume(x[q[0]], x[q[1]], x[q[2]], x[q[3]]);
}

TetMesh makeBoxMesh(const Vec3& centre, const Vec3& size, const std::array<int, 3>& n) {
  for (int a = 0; a < 3; ++a) {
    DS_REQUIRE(n[a] >= 2, "makeBoxMesh", describe("need >= 2 nodes per axis, got ", n[a]));
    DS_REQUIRE(size(a) > 0, "makeBoxMesh", describe("size must be positive, got ", size(a)));
  }
  TetMesh m;
  const Vec3 lo = centre - 0.5 * size;
  auto id = [&](int i, int j, int k) { return i + n[0] * (j + n[1] * k); };
  m.nodes.reserve(static_cast<std::size_t>(n[0] * n[1] * n[2]));
  for (int k = 0; k < n[2]; ++k) {
    for (int j = 0; j < n[1]; ++j) {
      for (int i = 0; i < n[0]; ++i) {
        const Vec3 f(static_cast<double>(i) / (n[0] - 1), static_cast<double>(j) / (n[1] - 1),
                     static_cast<double>(k) / (n[2] - 1));
        m.nodes.push_back(lo + size.cwiseProduct(f));
      }
    }
  }
  // Corner c = dx + 2 dy + 4 dz of a cell. Even cells keep corner 0's diagonals, odd cells the
  // mirrored ones, which makes the face diagonals of neighbours agree.
  static const int kEven[5][4] = {
      {0, 1, 2, 4}, {3, 1, 2, 7}, {5, 1, 4, 7}, {6, 2, 4, 7}, {1, 2, 4, 7}};
  static const int kOdd[5][4] = {
      {1, 0, 3, 5}, {2, 0, 3, 6}, {4, 0, 5, 6}, {7, 3, 5, 6}, {0, 3, 5, 6}};
  for (int k = 0; k + 1 < n[2]; ++k) {
    for (int j = 0; j + 1 < n[1]; ++j) {
      for (int i = 0; i + 1 < n[0]; ++i) {
        int c[8];
        for (int b = 0; b < 8; ++b) c[b] = id(i + (b & 1), j + ((b >> 1) & 1), k + ((b >> 2) & 1));
        const auto& pattern = ((i + j + k) % 2 == 0) ? kEven : kOdd;
        for (const auto& t : pattern) {
          std::array<int, 4> q{c[t[0]], c[t[1]], c[t[2]], c[t[3]]};
          if (signedVolume(m.nodes[q[0]], m.nodes[q[1]], m.nodes[q[2]], m.nodes[q[3]]) < 0) {
            std::swap(q[2], q[3]);
          }
          m.tets.push_back(q);
        }
      }
    }
  }
  // Boundary triangles: faces used by one tetrahedron, oriented away from its fourth node.
  std::map<std::array<int, 3>, std::pair<int, std::array<int, 3>>> faces;
  static const int kFace[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};
  for (const auto& q : m.tets) {
    for (const auto& f : kFace) {
      std::array<int, 3> tri{q[f[0]], q[f[1]], q[f[2]]};
      std::array<int, 3> key = tri;
      std::sort(key.begin(), key.end());
      auto& e = faces[key];
      ++e.first;
      e.second = tri;
    }
  }
  for (const auto& [key, e] : faces) {
    if (e.first == 1) m.surface.push_back(e.second);
  }
  return m;
}

std::vector<int> selectRegion(const TetMesh& mesh, const Vec3& centre,
                              const config::BoxRegion& region) {
  DS_REQUIRE(!mesh.nodes.empty(), "selectRegion", "the mesh has no nodes");
  static const char* const kAxis[3] = {"x", "y", "z"};
  Vec3 lo = region.min, hi = region.max;
  for (int a = 0; a < 3; ++a) {
    std::vector<double> layers;
    layers.reserve(mesh.nodes.size());
    for (const Vec3& n : mesh.nodes) layers.push_back(n(a) - centre(a));
    std::sort(layers.begin(), layers.end());
    const double span = layers.back() - layers.front();
    const double tol = 1e-9 * std::max(1.0, span);
    DS_REQUIRE(region.min(a) <= region.max(a) + tol && region.max(a) >= layers.front() - tol &&
                   region.min(a) <= layers.back() + tol,
               "selectRegion",
               describe("the region's ", kAxis[a], " range [", region.min(a), ", ", region.max(a),
                        "] m misses the object's [", layers.front(), ", ", layers.back(), "] m"));
    const auto first = std::lower_bound(layers.begin(), layers.end(), region.min(a) - tol);
    if (first != layers.end() && *first <= region.max(a) + tol) continue;  // a layer inside
    // Between two layers: grow to the one nearest the middle (both when equally near).
    const double mid = 0.5 * (region.min(a) + region.max(a));
    double best = std::numeric_limits<double>::infinity();
    for (double l : layers) best = std::min(best, std::abs(l - mid));
    lo(a) = std::numeric_limits<double>::infinity();
    hi(a) = -lo(a);
    for (double l : layers) {
      if (std::abs(l - mid) <= best + tol) {
        lo(a) = std::min(lo(a), l);
        hi(a) = std::max(hi(a), l);
      }
    }
  }
  const config::BoxRegion grown{lo, hi};
  std::vector<int> out;
  for (std::size_t i = 0; i < mesh.nodes.size(); ++i) {
    if (grown.contains(mesh.nodes[i] - centre, 1e-9)) out.push_back(static_cast<int>(i));
  }
  return out;
}

Embedding embedPoint(const TetMesh& mesh, const Vec3& p) {
  Embedding best;
  double best_min = -std::numeric_limits<double>::infinity();
  for (std::size_t t = 0; t < mesh.tets.size(); ++t) {
    const auto& q = mesh.tets[t];
    Mat3 D;
    D << mesh.nodes[q[1]] - mesh.nodes[q[0]], mesh.nodes[q[2]] - mesh.nodes[q[0]],
        mesh.nodes[q[3]] - mesh.nodes[q[0]];
    const Vec3 l = D.partialPivLu().solve(p - mesh.nodes[q[0]]);
    const Eigen::Vector4d w(1.0 - l.sum(), l(0), l(1), l(2));
    if (w.minCoeff() > best_min) {
      best_min = w.minCoeff();
      best.node = q;
      best.weight = w;
    }
  }
  DS_REQUIRE(best_min > -1e-9, "embedPoint",
             describe("point (", p.transpose(), ") lies outside the mesh"));
  return best;
}

}  // namespace deformservo::plant
