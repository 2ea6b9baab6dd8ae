#pragma once
// Per-tick trace of a run as CSV, for plots when no LCM log is at hand (tools/plot_run.py).

#include <cstdio>
#include <string>
#include <vector>

#include <deformservo/servo/loops.hpp>

namespace deformservo {

/// Writes one CSV row per control tick. Columns (docs/outputs.md): t (s since the phase
/// started), phase (init | servo), x_0..x_2 (m), v_0..v_2 (m/s), y_j, dy_j, ydot_j, m_j
/// (j < h; feature units and per second), s_0..s_{2k-1} (px; s_{2i} = mu_i, s_{2i+1} = nu_i),
/// saturated, rank_deficient (0/1). Numbers in shortest round-trip form, "nan" when not
/// finite. Opening allocates; add() does not.
class TraceWriter {
 public:
  /// markers: k; features: h. Throws std::runtime_error naming the path when it cannot be
  /// opened, std::invalid_argument on k < 1 or h < 1.
  TraceWriter(const std::string& path, int markers, int features);
  ~TraceWriter();
  TraceWriter(const TraceWriter&) = delete;
  TraceWriter& operator=(const TraceWriter&) = delete;

  /// One row. Throws std::invalid_argument when a vector's size differs from k or h.
  void add(const TickRecord& tick);
  /// Flushes and closes (also done by the destructor); throws std::runtime_error naming the
  /// path when a write failed.
  void close();

  long rows() const { return rows_; }
  /// The header's column names, in order.
  static std::vector<std::string> columns(int markers, int features);

 private:
  void put(double v);
  void put(const VecX& v);

  std::string path_;
  int k_, h_;
  std::FILE* file_ = nullptr;
  std::vector<char> line_;  ///< one row, reused
  std::size_t len_ = 0;
  long rows_ = 0;
};

}  // namespace deformservo
