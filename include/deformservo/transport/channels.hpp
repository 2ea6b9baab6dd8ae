#pragma once
// The deformservo LCM channels: one name each, its type and its publisher. docs/channels.md
// lists the same table (a test checks that the two agree).

#include <array>
#include <string_view>

namespace deformservo::channels {

inline constexpr std::string_view kTick = "TICK";                     ///< tick_t, sim
inline constexpr std::string_view kRobotState = "ROBOT_STATE";        ///< robot_state_t, sim
inline constexpr std::string_view kCameraImage = "CAMERA_IMAGE";      ///< camera_image_t, sim
inline constexpr std::string_view kMarkersTruth = "MARKERS_TRUTH";    ///< markers_truth_t, sim
inline constexpr std::string_view kFeaturePoints = "FEATURE_POINTS";  ///< feature_points_t, track
inline constexpr std::string_view kJacobian = "JACOBIAN";             ///< jacobian_t, estimate
inline constexpr std::string_view kCommand = "COMMAND";               ///< command_t, command
inline constexpr std::string_view kDeformation = "DEFORMATION";       ///< deformation_t, command
inline constexpr std::string_view kStatus = "STATUS";                 ///< status_t, every process
inline constexpr std::string_view kOracle = "ORACLE";                 ///< jacobian_t, sim

/// A channel, the lcmtypes/ type it carries and who publishes it.
struct ChannelInfo {
  std::string_view name;
  std::string_view type;
  std::string_view publisher;
};

inline constexpr std::array<ChannelInfo, 10> kAll = {{
    {kTick, "deformservo.tick_t", "sim"},
    {kRobotState, "deformservo.robot_state_t", "sim"},
    {kCameraImage, "deformservo.camera_image_t", "sim"},
    {kMarkersTruth, "deformservo.markers_truth_t", "sim"},
    {kFeaturePoints, "deformservo.feature_points_t", "track"},
    {kJacobian, "deformservo.jacobian_t", "estimate"},
    {kCommand, "deformservo.command_t", "command"},
    {kDeformation, "deformservo.deformation_t", "command"},
    {kStatus, "deformservo.status_t", "every process"},
    {kOracle, "deformservo.jacobian_t", "sim"},
}};

}  // namespace deformservo::channels
