#pragma once
// The schedule of a run's evaluation oracles (the plant's own Jacobian, computed while the run
// goes on): header only, used by the sim component.

#include <utility>

namespace deformservo {

/// When a run's oracles start and come out, the one rule of every run: one at
/// every tick t with t % every == 0 (the caller says which ticks may start one), collected
/// every - 1 ticks later, so that it is out before the next starts, or at the run's end.
class OracleSchedule {
 public:
  /// every: ticks between two oracles; 0 = none.
  explicit OracleSchedule(long every = 0) : every_(every) {}
  long every() const { return every_; }
  /// Whether an oracle is due to start at `tick`.
  bool startsAt(long tick) const { return every_ > 0 && tick % every_ == 0; }
  void started(long tick) { pending_ = tick; }
  bool pending() const { return pending_ >= 0; }
  /// Whether the pending oracle comes out at `tick`.
  bool dueAt(long tick) const { return pending_ >= 0 && tick >= pending_ + every_ - 1; }
  /// The start tick of the pending oracle, which is no longer pending; -1 if none was.
  long take() { return std::exchange(pending_, -1); }

 private:
  long every_;
  long pending_ = -1;
};

}  // namespace deformservo
