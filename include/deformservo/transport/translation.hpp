#pragma once
// Translation between the plain values of messages.hpp and the generated LCM messages of
// lcmtypes/. Pure functions: nothing here publishes or subscribes (the bus does that).
//
// toMessage() checks the value first (validate()) and fails on a size mismatch or a
// non-finite number, so that no inconsistent or NaN message is ever sent. fromMessage()
// checks the message's counts against its arrays and then the value, so that a message that
// decodes but makes no sense is refused as well. Both reuse the storage of *out: with sizes
// that do not change from tick to tick they do not allocate.

#include <cstddef>
#include <cstdint>
#include <exception>
#include <string>
#include <vector>

#include <deformservo/camera_image_t.hpp>
#include <deformservo/command_t.hpp>
#include <deformservo/deformation_t.hpp>
#include <deformservo/feature_points_t.hpp>
#include <deformservo/jacobian_t.hpp>
#include <deformservo/markers_truth_t.hpp>
#include <deformservo/robot_state_t.hpp>
#include <deformservo/status_t.hpp>
#include <deformservo/tick_t.hpp>
#include <deformservo/transport/messages.hpp>

namespace deformservo {

/// Checks a value before it is sent or after it is received; on failure *error (if given)
/// names the field and what was expected.
bool validate(const RobotState& v, std::string* error);
bool validate(const CameraImage& v, std::string* error);
bool validate(const MarkersTruth& v, std::string* error);
bool validate(const FeaturePoints& v, std::string* error);
bool validate(const JacobianEstimate& v, std::string* error);
bool validate(const Command& v, std::string* error);
bool validate(const DeformationState& v, std::string* error);
bool validate(const Tick& v, std::string* error);
bool validate(const ProcessStatus& v, std::string* error);

bool toMessage(const RobotState& in, robot_state_t* out, std::string* error);
bool toMessage(const CameraImage& in, camera_image_t* out, std::string* error);
bool toMessage(const MarkersTruth& in, markers_truth_t* out, std::string* error);
bool toMessage(const FeaturePoints& in, feature_points_t* out, std::string* error);
bool toMessage(const JacobianEstimate& in, jacobian_t* out, std::string* error);
bool toMessage(const Command& in, command_t* out, std::string* error);
bool toMessage(const DeformationState& in, deformation_t* out, std::string* error);
bool toMessage(const Tick& in, tick_t* out, std::string* error);
bool toMessage(const ProcessStatus& in, status_t* out, std::string* error);

bool fromMessage(const robot_state_t& in, RobotState* out, std::string* error);
bool fromMessage(const camera_image_t& in, CameraImage* out, std::string* error);
bool fromMessage(const markers_truth_t& in, MarkersTruth* out, std::string* error);
bool fromMessage(const feature_points_t& in, FeaturePoints* out, std::string* error);
bool fromMessage(const jacobian_t& in, JacobianEstimate* out, std::string* error);
bool fromMessage(const command_t& in, Command* out, std::string* error);
bool fromMessage(const deformation_t& in, DeformationState* out, std::string* error);
bool fromMessage(const tick_t& in, Tick* out, std::string* error);
bool fromMessage(const status_t& in, ProcessStatus* out, std::string* error);

/// The generated LCM type of each value type.
template <typename T>
struct LcmTypeOf;
template <>
struct LcmTypeOf<RobotState> {
  using type = robot_state_t;
};
template <>
struct LcmTypeOf<CameraImage> {
  using type = camera_image_t;
};
template <>
struct LcmTypeOf<MarkersTruth> {
  using type = markers_truth_t;
};
template <>
struct LcmTypeOf<FeaturePoints> {
  using type = feature_points_t;
};
template <>
struct LcmTypeOf<JacobianEstimate> {
  using type = jacobian_t;
};
template <>
struct LcmTypeOf<Command> {
  using type = command_t;
};
template <>
struct LcmTypeOf<DeformationState> {
  using type = deformation_t;
};
template <>
struct LcmTypeOf<Tick> {
  using type = tick_t;
};
template <>
struct LcmTypeOf<ProcessStatus> {
  using type = status_t;
};
template <typename T>
using LcmType = typename LcmTypeOf<T>::type;

/// Outcome of decoding received bytes.
enum class DecodeResult {
  kOk,
  kWrongType,  ///< the 8-byte fingerprint is another type's
  kTruncated,  ///< fewer bytes than the message needs
  kInvalid,    ///< decodes, but counts, sizes or values are inconsistent (or trailing bytes)
};
const char* toString(DecodeResult r);

/// "jpeg", "png", "raw" or "none" for a policy's keep and encoding.
const char* imageLogName(const ImageLogPolicy& p);
/// Sets p->keep and p->encoding from such a name; false for another name.
bool parseImageLog(const std::string& name, ImageLogPolicy* p);

/// The most a message may announce, checked before anything is allocated for it (the run's
/// own sizes, e.g. its k markers, are checked by the components that use the message).
namespace wire_limits {
inline constexpr std::int32_t kMaxMarkers = 1024;         ///< k
inline constexpr std::int32_t kMaxJoints = 32;            ///< g
inline constexpr std::int32_t kMaxDof = 6;                ///< n (v and omega of the end effector)
inline constexpr std::int32_t kMaxFeatures = 256;         ///< h
inline constexpr std::int32_t kMaxImageSide = 16384;      ///< px, width or height
inline constexpr std::int32_t kMaxImageBytes = 64 << 20;  ///< bytes of one image
inline constexpr std::int32_t kMaxString = 4096;          ///< bytes of one string
inline constexpr std::size_t kMaxMessage = kMaxImageBytes + 4096;  ///< bytes of one message
/// Largest |value| of an arm state (q rad, qdot rad/s, x and ee_position m, xdot m/s) and of a
/// pixel (px): finite values beyond are no arm's or camera's, and overflow an estimator.
inline constexpr double kMaxArmValue = 1e3;
inline constexpr double kMaxPixel = 1e6;
}  // namespace wire_limits

namespace detail {
/// Big-endian fingerprint in the first 8 bytes, or kTruncated / kWrongType.
DecodeResult checkFingerprint(const void* data, std::size_t size, std::int64_t hash);
/// Walks a message of the type of the first argument (its value is not used) after its
/// fingerprint: every count within wire_limits, every string NUL-terminated, no array beyond
/// the bytes received, no trailing bytes. kOk, or kTruncated / kInvalid with *error naming
/// the field (src/transport/wire_check.cpp).
DecodeResult checkWire(const robot_state_t*, const void* data, std::size_t size,
                       std::string* error);
DecodeResult checkWire(const camera_image_t*, const void* data, std::size_t size,
                       std::string* error);
DecodeResult checkWire(const markers_truth_t*, const void* data, std::size_t size,
                       std::string* error);
DecodeResult checkWire(const feature_points_t*, const void* data, std::size_t size,
                       std::string* error);
DecodeResult checkWire(const jacobian_t*, const void* data, std::size_t size, std::string* error);
DecodeResult checkWire(const command_t*, const void* data, std::size_t size, std::string* error);
DecodeResult checkWire(const deformation_t*, const void* data, std::size_t size,
                       std::string* error);
DecodeResult checkWire(const tick_t*, const void* data, std::size_t size, std::string* error);
DecodeResult checkWire(const status_t*, const void* data, std::size_t size, std::string* error);
/// After a decode: the arrays whose count is 0 emptied (lcm-gen leaves them as they were).
void clearEmptyArrays(robot_state_t* m);
void clearEmptyArrays(camera_image_t* m);
void clearEmptyArrays(markers_truth_t* m);
void clearEmptyArrays(feature_points_t* m);
void clearEmptyArrays(jacobian_t* m);
void clearEmptyArrays(command_t* m);
void clearEmptyArrays(deformation_t* m);
void clearEmptyArrays(tick_t* m);
void clearEmptyArrays(status_t* m);
}  // namespace detail

/// Encodes a value into *bytes (resized; reuses its capacity). *scratch holds the message.
template <typename T>
bool encode(const T& value, LcmType<T>* scratch, std::vector<std::uint8_t>* bytes,
            std::string* error) {
  if (!toMessage(value, scratch, error)) return false;
  const int n = scratch->getEncodedSize();
  bytes->resize(static_cast<std::size_t>(n));
  if (scratch->encode(bytes->data(), 0, n) != n) {
    if (error) *error = "LCM encode failed";
    return false;
  }
  return true;
}

/// Decodes received bytes into *out; never throws, allocates nothing for a message that the
/// wire check refuses. *scratch holds the message.
template <typename T>
DecodeResult decode(const void* data, std::size_t size, LcmType<T>* scratch, T* out,
                    std::string* error) {
  using Msg = LcmType<T>;
  const DecodeResult fp = detail::checkFingerprint(data, size, Msg::getHash());
  if (fp != DecodeResult::kOk) {
    if (error) *error = toString(fp);
    return fp;
  }
  // Every count and length checked before the generated decode allocates or copies.
  const DecodeResult wire = detail::checkWire(scratch, data, size, error);
  if (wire != DecodeResult::kOk) return wire;
  if (scratch->decode(data, 0, static_cast<int>(size)) != static_cast<int>(size)) {
    if (error) *error = "LCM decode failed after the wire check";  // a wire_check.cpp defect
    return DecodeResult::kInvalid;
  }
  detail::clearEmptyArrays(scratch);
  return fromMessage(*scratch, out, error) ? DecodeResult::kOk : DecodeResult::kInvalid;
}

}  // namespace deformservo
