#pragma once
// Mesh convergence of a Bullet experiment: the same target computed on the scene's mesh refined
// r times per axis (cells of size h / r), with the marker positions, the features and the oracle
// deformation Jacobian at rest and at the target compared between successive meshes.

#include <array>
#include <functional>
#include <string>
#include <vector>

#include <deformservo/core/types.hpp>
#include <deformservo/plant/soft_body_plant.hpp>
#include <deformservo/runner/experiment.hpp>

namespace deformservo::runner {

/// One mesh of the study.
struct MeshLevel {
  int refinement = 1;          ///< r: r times the scene's cells per axis
  std::array<int, 3> nodes{};  ///< nodes per axis, r (n - 1) + 1
  int node_count = 0, tet_count = 0;
  long ticks = 0;                      ///< plant ticks from rest to the settled target
  double plant_ms_per_tick = 0.0;      ///< wall-clock ms per plant tick over those
  std::vector<Vec3> r_rest, r_target;  ///< k marker positions (world, m) after hold / at target
  VecX y_rest;                         ///< h features after the hold
  VecX dy_target;                      ///< h, y* - y_rest (angle rows wrapped)
  MatX J_rest, J_target;               ///< h x 3 oracle dy/dx (feature units per m), eq 19
  int oracle_settle_ticks = 0;         ///< the longest the oracles held a displaced state
  /// Largest marker motion over the 25 ticks after the target was read (mm): whether the
  /// target's settle was long enough on this mesh.
  double target_creep_mm = 0.0;
};

/// Level `coarse` against the finer `fine`, each as a fraction of the finer value (the markers
/// in mm).
struct MeshChange {
  double y_rest =
      0.0;  ///< ||y_rest_c - y_rest_f|| / ||dy_target_f||: the start, on the task's scale
  double dy_target = 0.0;                               ///< ||dy_c - dy_f|| / ||dy_f||
  double J_rest = 0.0;                                  ///< ||J_c - J_f||_F / ||J_f||_F at rest
  double J_target = 0.0;                                ///< the same at the target
  double marker_rest_mm = 0.0, marker_target_mm = 0.0;  ///< largest marker distance
  /// The largest of the four relative changes.
  double worst() const;
};
MeshChange meshChange(const MeshLevel& coarse, const MeshLevel& fine);

struct MeshStudy {
  std::string experiment;
  std::string scene_file;
  std::vector<MeshLevel> levels;  ///< coarse to fine
  /// changes[i] = meshChange(levels[i], levels[i + 1]).
  std::vector<MeshChange> changes;
};

struct MeshStudyOptions {
  std::vector<int> refinements = {1, 2};  ///< r >= 1, increasing
  /// The finite-difference Jacobian's step and settling: held until settled.
  plant::OracleConfig oracle = plant::OracleConfig::settled();
};

/// Throws std::invalid_argument, naming the file or flag, for an analytic plant, a given y*, or
/// refinements that are not increasing integers >= 1.
void checkMeshStudy(const ExperimentSpec& spec, const MeshStudyOptions& options);

/// Runs the study on refinements r of a Bullet experiment's scene: each level holds, moves to
/// the target as computeTarget does, and evaluates the plant's oracle at rest and at the target.
/// `done` is called after each level. Checks its input first (checkMeshStudy).
MeshStudy runMeshStudy(const ExperimentSpec& spec, const MeshStudyOptions& options,
                       const std::function<void(const MeshLevel&)>& done = {});

/// The study as Markdown: one table of the levels (nodes, cost, features) and one of the
/// changes, with "ok" where every relative change is within `tolerance`.
std::string meshStudyMarkdown(const MeshStudy& study, double tolerance);
/// The same as JSON (every level's values and every change).
std::string meshStudyJson(const MeshStudy& study, double tolerance);

}  // namespace deformservo::runner
