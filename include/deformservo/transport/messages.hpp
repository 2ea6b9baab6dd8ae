#pragma once
// Plain values carried on the deformservo channels: what the components produce and consume.
// They know nothing of LCM; translation.hpp maps each to its lcmtypes/ message.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include <deformservo/core/types.hpp>

namespace deformservo {

/// Message header (lcmtypes/header_t.lcm).
struct Header {
  /// Publish time, microseconds on the run clock (simulated time in lockstep mode).
  std::int64_t utime = 0;
  /// Publisher's per-channel counter, 0 first.
  std::int64_t seq = 0;
  /// The run (Bus::identity): 0 for processes started by hand and embedded runs.
  std::int64_t run_id = 0;
  /// The publisher: a process id, 0 inside an embedded run.
  std::int64_t source = 0;
};

/// Arm state at one tick (ROBOT_STATE).
struct RobotState {
  Header header;
  std::int64_t tick = 0;
  VecX q;                           ///< g joint positions, rad
  VecX qdot;                        ///< g joint velocities, rad/s (same size as q)
  Vec3 x = Vec3::Zero();            ///< end-effector displacement x, m, robot base frame
  Vec3 xdot = Vec3::Zero();         ///< m/s, robot base frame
  Vec3 ee_position = Vec3::Zero();  ///< tool position, m, robot base frame
  Eigen::Quaterniond ee_orientation = Eigen::Quaterniond::Identity();  ///< tool in base frame
};

/// Pixel encoding of a CameraImage (camera_image_t constants).
enum class ImageEncoding : std::int8_t { kGray8 = 0, kPng = 1, kJpeg = 2 };

/// What a log keeps of the camera frames. The wire carries GRAY8, the tracker's exact pixels;
/// a log need not: 640 x 480 raw frames at 30 Hz are 9 MB/s. Named "jpeg" (the default), "png"
/// (lossless), "raw" (GRAY8 as sent) or "none" (imageLogName, parseImageLog in translation.hpp).
struct ImageLogPolicy {
  bool keep = true;                               ///< false ("none"): no CAMERA_IMAGE logged
  ImageEncoding encoding = ImageEncoding::kJpeg;  ///< kGray8: as sent
  int every = 1;                                  ///< one frame in `every` is logged (>= 1)
};

/// One camera frame (CAMERA_IMAGE).
struct CameraImage {
  Header header;
  std::int64_t tick = 0;
  std::int64_t capture_utime = 0;  ///< exposure time, microseconds on the run clock
  int width = 0;                   ///< px
  int height = 0;                  ///< px
  ImageEncoding encoding = ImageEncoding::kGray8;
  /// kGray8: width * height bytes, row-major, no padding; otherwise one PNG or JPEG file.
  std::vector<std::uint8_t> data;
};

/// Ground truth of the markers, for evaluation only (MARKERS_TRUTH).
struct MarkersTruth {
  Header header;
  std::int64_t tick = 0;
  Eigen::Matrix3Xd r;  ///< 3 x k marker positions r_i, m, world frame
  VecX s;              ///< 2k analytic pixels, marker i at (2i, 2i+1), px
  MarkerMask visible;  ///< k flags (1 = visible); size k
};

/// Tracked marker pixels (FEATURE_POINTS).
struct FeaturePoints {
  Header header;
  std::int64_t tick = 0;
  std::int64_t capture_utime = 0;  ///< of the image they were measured in
  VecX s;                          ///< 2k pixels (mu_i, nu_i) at (2i, 2i+1), px
  MarkerMask valid;                ///< k flags (1 = tracked); size k
};

/// Jacobian estimates (JACOBIAN); either matrix may have 0 rows.
struct JacobianEstimate {
  Header header;
  std::int64_t tick = 0;
  std::int64_t capture_utime = 0;   ///< of the feature points of the latest update
  std::string estimator;            ///< e.g. "perspective", "broyden", "affine"
  PointJacobian point;              ///< J_s-hat, 2k x 3, px/m
  DeformationJacobian deformation;  ///< J-hat, h x 3, feature units per m
};

/// Why a Command holds the values it does (command_t constants).
enum class CommandStatus : std::int8_t { kOk = 0, kStaleInput = 1, kInvalidInput = 2 };

/// Velocity command after the limits of eq 2 (COMMAND).
struct Command {
  Header header;
  std::int64_t tick = 0;                      ///< tick of the robot state it answers
  Vec3 v = Vec3::Zero();                      ///< end-effector velocity, m/s, robot base frame
  std::array<bool, kDof> v_saturated{};       ///< component i clipped to its limit
  VecX omega;                                 ///< g joint velocities, rad/s
  std::vector<std::uint8_t> omega_saturated;  ///< g flags (1 = clipped); size of omega
  CommandStatus status = CommandStatus::kOk;
};

/// Phase of a run at a tick (deformation_t constants).
enum class RunPhase : std::int8_t {
  kInit = 0,   ///< Algorithm 1 / Algorithm 2 step 1
  kServo = 1,  ///< the law's loop
  kFinal = 2,  ///< the last measurement (converged or duration reached): no command follows
};

/// Deformation features and errors (DEFORMATION); all vectors have size h.
struct DeformationState {
  Header header;
  std::int64_t tick = 0;
  VecX y;          ///< y(s)
  VecX y_desired;  ///< y*
  VecX dy;         ///< y - y*
  VecX m;          ///< J-hat xdot, per s
  VecX ydot;       ///< measured ydot, per s
  RunPhase phase = RunPhase::kInit;
  DeformationJacobian J;  ///< the law's J-hat (h x 3, feature units per m), or 0 rows
};

/// Timing mode of a run (tick_t constants).
enum class TimingMode : std::int8_t { kLockstep = 0, kRealtime = 1 };

/// Start of a control tick (TICK).
struct Tick {
  Header header;
  std::int64_t tick = 0;
  std::int64_t sim_utime = 0;  ///< simulated time, microseconds since run start
  std::int32_t period_us = 0;  ///< control period, microseconds
  TimingMode mode = TimingMode::kLockstep;
};

/// Life cycle of a process (status_t constants).
enum class ProcessState : std::int8_t { kStarting = 0, kRunning = 1, kStopping = 2, kFailed = 3 };

/// Heartbeat of a process (STATUS).
struct ProcessStatus {
  Header header;
  std::string process;
  std::int32_t pid = 0;
  ProcessState state = ProcessState::kStarting;
  std::int64_t tick = -1;  ///< last tick processed
  std::int64_t deadline_misses = 0;
  std::int64_t messages_dropped = 0;
  std::string detail;
};

}  // namespace deformservo
