#include <chrono>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include <deformservo/runner/builders.hpp>
#include <deformservo/runner/mesh_study.hpp>

#include "world.hpp"

namespace deformservo::runner {

namespace {

double relative(double diff, double ref) {
  if (ref > 0) return diff / ref;
  return diff > 0 ? std::numeric_limits<double>::infinity() : 0.0;
}

double largestDistanceMm(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  double d = 0.0;
  for (std::size_t i = 0; i < a.size() && i < b.size(); ++i) d = std::max(d, (a[i] - b[i]).norm());
  return 1e3 * d;
}

/// y (h) and dy/dx (h x 3) at the world's state: FeatureStack::evaluate on the oracle's ds/dx,
/// as the runs pair the oracle with the features.
void featureJacobian(BulletWorld& w, const plant::OracleConfig& c, const Rig& rig,
                     const FeatureStack& f, VecX& y, MatX& J) {
  std::vector<Vec3> r;
  w.markers(r);
  VecX s(2 * f.markerCount());
  projectMarkers(rig, r, s);
  const PointJacobian Js = w.plant().oraclePixelJacobian(c);  // restores the plant after
  y.resize(f.dimension());
  DeformationJacobian Jy(f.dimension(), kDof);
  f.evaluate(s, Js, y, Jy);
  J = Jy;
}

}  // namespace

double MeshChange::worst() const {
  return std::max(std::max(y_rest, dy_target), std::max(J_rest, J_target));
}

MeshChange meshChange(const MeshLevel& c, const MeshLevel& f) {
  MeshChange m;
  m.y_rest = relative((c.y_rest - f.y_rest).norm(), f.dy_target.norm());
  m.dy_target = relative((c.dy_target - f.dy_target).norm(), f.dy_target.norm());
  m.J_rest = relative((c.J_rest - f.J_rest).norm(), f.J_rest.norm());
  m.J_target = relative((c.J_target - f.J_target).norm(), f.J_target.norm());
  m.marker_rest_mm = largestDistanceMm(c.r_rest, f.r_rest);
  m.marker_target_mm = largestDistanceMm(c.r_target, f.r_target);
  return m;
}

void checkMeshStudy(const ExperimentSpec& spec, const MeshStudyOptions& options) {
  DS_REQUIRE(spec.plant == PlantKind::kBullet, spec.file,
             "a mesh study needs plant: bullet (an analytic scene has no mesh)");
  DS_REQUIRE(!spec.target.y_star && !spec.target.scene_target, spec.file + ": target",
             "a mesh study needs target.displacement (the target is computed on each mesh)");
  const std::vector<int>& r = options.refinements;
  DS_REQUIRE(!r.empty(), "--levels", "no refinement given");
  for (std::size_t i = 0; i < r.size(); ++i) {
    DS_REQUIRE(
        r[i] >= 1 && (i == 0 || r[i] > r[i - 1]), "--levels",
        describe("expected increasing refinements >= 1, got ", r[i], " at position ", i + 1));
  }
}

MeshStudy runMeshStudy(const ExperimentSpec& spec, const MeshStudyOptions& options,
                       const std::function<void(const MeshLevel&)>& done) {
  checkMeshStudy(spec, options);
  const std::vector<int>& refinements = options.refinements;
  MeshStudy study;
  study.experiment = spec.name;
  study.scene_file = spec.scene.file;
  const FeatureStack f = spec.featureStack();
  const Rig rig = makeRig(spec);
  VecX y_target;
  for (int r : refinements) {
    ExperimentSpec e = spec;
    MeshLevel L;
    L.refinement = r;
    for (int a = 0; a < 3; ++a) L.nodes[a] = r * (spec.scene.object.nodes[a] - 1) + 1;
    e.scene.object.nodes = L.nodes;
    BulletWorld w(e.scene);
    L.node_count = w.plant().nodeCount();
    L.tet_count = w.plant().tetraCount();
    const auto t0 = std::chrono::steady_clock::now();
    const long ticks0 = w.plant().ticks();
    settleAtRest(w, e);
    const auto t1 = std::chrono::steady_clock::now();
    w.markers(L.r_rest);
    featureJacobian(w, options.oracle, rig, f, L.y_rest, L.J_rest);
    const auto t2 = std::chrono::steady_clock::now();
    moveToTarget(w, e);
    const auto t3 = std::chrono::steady_clock::now();
    DS_REQUIRE(w.healthy(), e.scene.file,
               describe("the plant became unstable at ", L.nodes[0], " x ", L.nodes[1], " x ",
                        L.nodes[2], " nodes"));
    L.ticks = w.plant().ticks() - ticks0;
    L.plant_ms_per_tick = 1e3 * std::chrono::duration<double>((t1 - t0) + (t3 - t2)).count() /
                          static_cast<double>(std::max(1L, L.ticks));
    L.oracle_settle_ticks = w.plant().lastOracleSettleTicks();
    w.markers(L.r_target);
    {
      const plant::PlantState at_target = w.plant().saveState();
      std::vector<Vec3> later;
      holdStill(w, 25 * e.period, e.period);
      w.markers(later);
      L.target_creep_mm = largestDistanceMm(L.r_target, later);
      w.plant().restoreState(at_target);
    }
    featureJacobian(w, options.oracle, rig, f, y_target, L.J_target);
    L.oracle_settle_ticks = std::max(L.oracle_settle_ticks, w.plant().lastOracleSettleTicks());
    L.dy_target.resize(f.dimension());
    f.error(y_target, L.y_rest, L.dy_target);
    if (done) done(L);
    study.levels.push_back(std::move(L));
  }
  for (std::size_t i = 0; i + 1 < study.levels.size(); ++i) {
    study.changes.push_back(meshChange(study.levels[i], study.levels[i + 1]));
  }
  return study;
}

namespace {

std::string fixed(double v, int digits) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}

std::string general(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

std::string percent(double v) { return fixed(100 * v, 1) + " %"; }

std::string vec(const VecX& v) {
  std::string out = "(";
  for (Eigen::Index i = 0; i < v.size(); ++i) out += (i ? ", " : "") + fixed(v(i), 4);
  return out + ")";
}

std::string meshName(const MeshLevel& L) {
  return std::to_string(L.nodes[0]) + " x " + std::to_string(L.nodes[1]) + " x " +
         std::to_string(L.nodes[2]);
}

}  // namespace

std::string meshStudyMarkdown(const MeshStudy& study, double tolerance) {
  std::string md = "mesh study of " + study.experiment + " (scene " + study.scene_file + ")\n\n";
  md +=
      "| h / | nodes | tets | ms per tick | y after hold | y* - y | target creep, mm per 0.1 s "
      "| oracle settle, ticks | norm of J at rest | at target |\n";
  md += "| ---: | --- | ---: | ---: | --- | --- | ---: | ---: | ---: | ---: |\n";
  for (const MeshLevel& L : study.levels) {
    md += "| " + std::to_string(L.refinement) + " | " + meshName(L) + " = " +
          std::to_string(L.node_count) + " | " + std::to_string(L.tet_count) + " | " +
          fixed(L.plant_ms_per_tick, 2) + " | " + vec(L.y_rest) + " | " + vec(L.dy_target) + " | " +
          fixed(L.target_creep_mm, 3) + " | " + std::to_string(L.oracle_settle_ticks) + " | " +
          general(L.J_rest.norm()) + " | " + general(L.J_target.norm()) + " |\n";
  }
  if (study.changes.empty()) return md;
  md += "\nchange on refinement, relative to the finer mesh (tolerance " +
        general(100 * tolerance) + " %):\n\n";
  md +=
      "| mesh -> finer | y after hold (of y* - y) | y* - y | J at rest | J at target | "
      "markers at rest, mm | at target, mm | within |\n";
  md += "| --- | ---: | ---: | ---: | ---: | ---: | ---: | --- |\n";
  for (std::size_t i = 0; i < study.changes.size(); ++i) {
    const MeshChange& c = study.changes[i];
    md += "| " + meshName(study.levels[i]) + " -> " + meshName(study.levels[i + 1]) + " | " +
          percent(c.y_rest) + " | " + percent(c.dy_target) + " | " + percent(c.J_rest) + " | " +
          percent(c.J_target) + " | " + fixed(c.marker_rest_mm, 2) + " | " +
          fixed(c.marker_target_mm, 2) + " | " + (c.worst() <= tolerance ? "ok" : "NO") + " |\n";
  }
  return md;
}

std::string meshStudyJson(const MeshStudy& study, double tolerance) {
  using nlohmann::ordered_json;
  auto vecJson = [](const VecX& v) { return std::vector<double>(v.data(), v.data() + v.size()); };
  auto matJson = [&](const MatX& m) {
    ordered_json rows = ordered_json::array();
    for (Eigen::Index i = 0; i < m.rows(); ++i) rows.push_back(vecJson(m.row(i).transpose()));
    return rows;
  };
  auto points = [](const std::vector<Vec3>& p) {
    ordered_json a = ordered_json::array();
    for (const Vec3& q : p) a.push_back({q.x(), q.y(), q.z()});
    return a;
  };
  ordered_json j;
  j["experiment"] = study.experiment;
  j["scene"] = study.scene_file;
  j["tolerance"] = tolerance;
  j["levels"] = ordered_json::array();
  for (const MeshLevel& L : study.levels) {
    j["levels"].push_back({{"refinement", L.refinement},
                           {"nodes", L.nodes},
                           {"node_count", L.node_count},
                           {"tet_count", L.tet_count},
                           {"ticks", L.ticks},
                           {"plant_ms_per_tick", L.plant_ms_per_tick},
                           {"markers_rest", points(L.r_rest)},
                           {"markers_target", points(L.r_target)},
                           {"y_rest", vecJson(L.y_rest)},
                           {"dy_target", vecJson(L.dy_target)},
                           {"J_rest", matJson(L.J_rest)},
                           {"J_target", matJson(L.J_target)},
                           {"oracle_settle_ticks", L.oracle_settle_ticks},
                           {"target_creep_mm", L.target_creep_mm}});
  }
  j["changes"] = ordered_json::array();
  for (const MeshChange& c : study.changes) {
    j["changes"].push_back({{"y_rest", c.y_rest},
                            {"dy_target", c.dy_target},
                            {"J_rest", c.J_rest},
                            {"J_target", c.J_target},
                            {"marker_rest_mm", c.marker_rest_mm},
                            {"marker_target_mm", c.marker_target_mm},
                            {"within", c.worst() <= tolerance}});
  }
  return j.dump(2) + "\n";
}

}  // namespace deformservo::runner
