#pragma once
// The channels of an embedded run, published as the four processes would publish them: on a
// memq bus whose RecordingBus writes every message to an LCM log, stamped with simulated time.
// `deformservo run`, `deformservo-embedded --log` and the benchmarks record through it, so an
// embedded log and a multi-process one carry the same channels and messages.

#include <cstdint>
#include <string>

#include <deformservo/system/components.hpp>
#include <deformservo/system/image_log.hpp>
#include <deformservo/transport/bus.hpp>

namespace deformservo {

class Recorder {
 public:
  /// Writes to `path` (throws std::runtime_error naming it when it cannot be opened); camera
  /// frames go through an ImageLogFilter of `policy`. `period` (s) stamps TICK.
  Recorder(const std::string& path, double period, const ImageLogPolicy& policy);

  /// Publishes one computed tick of `loop` (before advance()): CAMERA_IMAGE (when the sim
  /// rendered one and the policy keeps it), MARKERS_TRUTH, ROBOT_STATE, TICK, FEATURE_POINTS
  /// and JACOBIAN (when the tracker had a measurement), COMMAND, DEFORMATION (when the law's
  /// status is OK), ORACLE (when one finished at this tick), and every 100 ms of simulated
  /// time a RUNNING STATUS of each component. Throws std::runtime_error when a message cannot
  /// be written.
  void publish(const ComponentLoop& loop);
  /// A STOPPING STATUS of each component, then the log flushed.
  void finish();
  std::int64_t eventCount() const { return log_.eventCount(); }

 private:
  void status(ProcessState state, std::int64_t tick);

  std::int64_t utime_ = 0;  // the stamp of every message: the sim's time of the tick
  std::int32_t period_us_;
  std::int64_t next_status_utime_ = 0;
  ImageLogFilter images_;
  LcmBus memq_;
  LogWriter log_;
  RecordingBus bus_;
  Publisher<Tick> tick_;
  Publisher<RobotState> state_;
  Publisher<CameraImage> image_;
  Publisher<MarkersTruth> truth_;
  Publisher<FeaturePoints> points_;
  Publisher<JacobianEstimate> jacobian_;
  Publisher<Command> command_;
  Publisher<DeformationState> deformation_;
  Publisher<JacobianEstimate> oracle_;
  Publisher<ProcessStatus> status_;
  ProcessStatus status_message_;
  std::int64_t last_tick_ = -1;
};

}  // namespace deformservo
