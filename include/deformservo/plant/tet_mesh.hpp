#pragma once
// Tetrahedral mesh of a box: the object geometry of a scene at its resolution (Eigen only).

#include <array>
#include <vector>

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
