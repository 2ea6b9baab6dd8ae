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

namespace detail {
/// Big-endian fingerprint in the first 8 bytes, or kTruncated / kWrongType.
DecodeResult checkFingerprint(const void* data, std::size_t size, std::int64_t hash);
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

/// Decodes received bytes into *out; never throws. *scratch holds the message.
template <typename T>
DecodeResult decode(const void* data, std::size_t size, LcmType<T>* scratch, T* out,
                    std::string* error) {
  using Msg = LcmType<T>;
  const DecodeResult fp = detail::checkFingerprint(data, size, Msg::getHash());
  if (fp != DecodeResult::kOk) {
    if (error) *error = toString(fp);
    return fp;
  }
  if (size > static_cast<std::size_t>(INT32_MAX)) {
    if (error) *error = "message larger than 2 GiB";
    return DecodeResult::kInvalid;
  }
  int used = -1;
  try {
    used = scratch->decode(data, 0, static_cast<int>(size));
  } catch (const std::exception& e) {  // a negative or absurd count: vector::resize throws
    if (error) *error = std::string("bad array count (") + e.what() + ")";
    return DecodeResult::kInvalid;
  }
  if (used < 0) {
    if (error) *error = "truncated: the message's arrays need more bytes than received";
    return DecodeResult::kTruncated;
  }
  if (static_cast<std::size_t>(used) != size) {
    if (error) *error = std::to_string(size - static_cast<std::size_t>(used)) + " trailing bytes";
    return DecodeResult::kInvalid;
  }
  return fromMessage(*scratch, out, error) ? DecodeResult::kOk : DecodeResult::kInvalid;
}

}  // namespace deformservo
