#pragma once
// Tetrahedral mesh of a box: the object geometry of a scene at its resolution, the nodes its
// regions select and the points embedded in it.

#include <array>
#include <vector>

#include <deformservo/config/scene.hpp>
#include <deformservo/core/types.hpp>

namespace deformservo::plant {

struct TetMesh {
  std::vector<Vec3> nodes;                  ///< rest positions (world, m)
  std::vector<std::array<int, 4>> tets;     ///< node ids, positive orientation
  std::vector<std::array<int, 3>> surface;  ///< boundary triangles, outward normals
  /// Volume of tet t at the given positions (m^3), positive at rest.
  double volume(int t, const std::vector<Vec3>& x) const;
};

/// Box of `size` (m) centred at `centre` with n[0] x n[1] x n[2] nodes (n >= 2 each); each cell
/// is split into 5 tetrahedra with alternating orientation, so that neighbouring cells share
/// their face diagonals (a conforming mesh). Node (i, j, k) has id i + n0 (j + n1 k).
TetMesh makeBoxMesh(const Vec3& centre, const Vec3& size, const std::array<int, 3>& n);

/// The nodes a box region (object frame: relative to `centre`, m) holds, at any resolution.
/// Nodes inside the box are taken; along an axis where the box falls between two node layers
/// (or is thinner than a cell), it grows to the layer nearest its middle (both on a tie), so a
/// fixture or tool keeps the same place on the object as the mesh is refined. Throws
/// std::invalid_argument, saying which axis, if the box misses the mesh's bounds on an axis: no
/// node layer is then a sensible stand-in.
std::vector<int> selectRegion(const TetMesh& mesh, const Vec3& centre,
                              const config::BoxRegion& region);

/// A point embedded in a tetrahedron: p = sum_j weight[j] x[node[j]].
struct Embedding {
  std::array<int, 4> node{};
  Eigen::Vector4d weight = Eigen::Vector4d::Zero();
};

/// Embeds p (world, m) in the tetrahedron that contains it (the one whose smallest barycentric
/// coordinate is largest, so points on shared faces are stable). Throws std::invalid_argument if
/// p lies outside the mesh by more than 1e-9 m-relative.
Embedding embedPoint(const TetMesh& mesh, const Vec3& p);

}  // namespace deformservo::plant
