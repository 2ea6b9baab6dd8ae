#include <stdexcept>

#include <deformservo/core/check.hpp>
#include <deformservo/plant/oracle_worker.hpp>

namespace deformservo::plant {

OracleWorker::OracleWorker(config::SceneSpec scene, OracleConfig config)
    : scene_(std::move(scene)), config_(config) {}

OracleWorker::~OracleWorker() {
  if (result_.valid()) result_.wait();
}

void OracleWorker::start(const SoftBodyPlant& plant) {
  if (result_.valid())
    throw std::logic_error("OracleWorker::start: the last oracle has not been collected");
  // The thread owns plant_ until collect(): nothing else touches it meanwhile. It is built
  // there too, off the caller's tick.
  result_ = std::async(std::launch::async, [this, state = plant.saveState()] {
    if (!plant_) plant_ = std::make_unique<SoftBodyPlant>(scene_);
    DS_REQUIRE(state.positions.size() == 3 * static_cast<std::size_t>(plant_->nodeCount()),
               "OracleWorker::start", "the plant belongs to a different scene");
    plant_->restoreState(state);
    return plant_->oraclePixelJacobian(config_);
  });
}

PointJacobian OracleWorker::collect() {
  if (!result_.valid()) throw std::logic_error("OracleWorker::collect: no oracle was started");
  PointJacobian Js = result_.get();
  settle_ticks_ = plant_->lastOracleSettleTicks();
  return Js;
}

}  // namespace deformservo::plant
