#pragma once
// The finite-difference oracle of a SoftBodyPlant (evaluation only) on a thread of its own: a
// second plant of the same scene, restored from the state the run hands over, holds the
// displaced states while the run goes on. The result is the same bits as the run's own plant
// would give (restoreState continues a run exactly).

#include <future>
#include <memory>

#include <deformservo/plant/soft_body_plant.hpp>

namespace deformservo::plant {

class OracleWorker {
 public:
  /// The second plant is built on the first start(), on the worker's thread.
  explicit OracleWorker(config::SceneSpec scene, OracleConfig config = {});
  ~OracleWorker();  ///< waits for a running oracle
  OracleWorker(const OracleWorker&) = delete;
  OracleWorker& operator=(const OracleWorker&) = delete;

  /// Starts the oracle at `plant`'s current state and returns; one oracle at a time: a pending
  /// one must be collected first (std::logic_error). A plant of another scene makes collect()
  /// throw std::invalid_argument.
  void start(const SoftBodyPlant& plant);
  /// An oracle was started and not collected yet.
  bool pending() const { return result_.valid(); }
  /// Waits for the oracle started last: ds/dx (2k x 3, px/m) at the state handed to start().
  /// std::logic_error when none is pending; rethrows what the oracle threw.
  PointJacobian collect();
  /// Ticks the collected oracle held its displaced states (SoftBodyPlant::lastOracleSettleTicks).
  int lastSettleTicks() const { return settle_ticks_; }

 private:
  config::SceneSpec scene_;
  OracleConfig config_;
  std::unique_ptr<SoftBodyPlant> plant_;
  std::future<PointJacobian> result_;
  int settle_ticks_ = 0;
};

}  // namespace deformservo::plant
