// The wire check: every count and string length of a received message, checked against the
// bytes that are there and the types' limits before the generated decode sizes a vector or
// copies a string. lcm-gen's C++ decode trusts them (a negative string length reaches malloc
// and memcpy, a count of 3e8 allocates gigabytes before the length check), and nothing in LCM
// validates a message against its type without decoding it, so this walker is our own. The
// layouts below follow lcmtypes/*.lcm field by field; WireCheck.MatchesTheGeneratedEncoder
// encodes messages of every type and size with the generated code and checks that each walk
// ends exactly at the message's end.

#include <deformservo/transport/translation.hpp>

namespace deformservo::detail {
namespace {

class Cursor {
 public:
  Cursor(const std::uint8_t* data, std::size_t size, std::string* error)
      : data_(data), size_(size), error_(error) {}

  bool skip(std::size_t bytes, const char* field) {
    if (size_ - pos_ < bytes) return truncated(field);
    pos_ += bytes;
    return true;
  }
  bool int8s(std::int64_t n, const char* field) { return skip(static_cast<std::size_t>(n), field); }
  bool int64s(std::int64_t n, const char* field) {
    return skip(8 * static_cast<std::size_t>(n), field);
  }
  bool doubles(std::int64_t n, const char* field) { return int64s(n, field); }

  /// A count field: an int32 in [0, limit].
  bool count(const char* field, std::int32_t limit, std::int32_t* n) {
    if (size_ - pos_ < 4) return truncated(field);
    const std::uint32_t u = (std::uint32_t{data_[pos_]} << 24) |
                            (std::uint32_t{data_[pos_ + 1]} << 16) |
                            (std::uint32_t{data_[pos_ + 2]} << 8) | std::uint32_t{data_[pos_ + 3]};
    pos_ += 4;
    *n = static_cast<std::int32_t>(u);
    if (*n >= 0 && *n <= limit) return true;
    result_ = DecodeResult::kInvalid;
    if (error_) {
      *error_ = std::string(field) + " = " + std::to_string(*n) + ", expected 0.." +
                std::to_string(limit);
    }
    return false;
  }
  bool int32(const char* field) { return skip(4, field); }

  /// An LCM string: int32 length including the terminating NUL, the bytes, the NUL.
  bool string(const char* field) {
    std::int32_t n = 0;
    if (!count(field, wire_limits::kMaxString + 1, &n)) return false;
    if (n < 1) return invalid(field, ": a string length must be >= 1 (with NUL)");
    const std::size_t at = pos_;
    if (!skip(static_cast<std::size_t>(n), field)) return false;
    if (data_[at + static_cast<std::size_t>(n) - 1] != 0)
      return invalid(field, ": the string does not end with NUL");
    return true;
  }

  bool header() { return int64s(4, "header"); }

  std::size_t position() const { return pos_; }
  DecodeResult result() const { return result_; }

 private:
  bool truncated(const char* field) {
    result_ = DecodeResult::kTruncated;
    if (error_) *error_ = std::string("truncated at ") + field;
    return false;
  }
  // The message is built only when asked for: a refused message allocates nothing.
  bool invalid(const char* field, const char* what) {
    result_ = DecodeResult::kInvalid;
    if (error_) *error_ = std::string(field) + what;
    return false;
  }

  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 8;  // after the fingerprint
  std::string* error_;
  DecodeResult result_ = DecodeResult::kOk;
};

using namespace wire_limits;

bool walk(const robot_state_t*, Cursor& c) {
  std::int32_t g = 0, n = 0;
  return c.header() && c.int64s(1, "tick") && c.count("num_joints", kMaxJoints, &g) &&
         c.doubles(2 * std::int64_t{g}, "q, qdot") && c.count("num_dof", kMaxDof, &n) &&
         c.doubles(2 * std::int64_t{n}, "x, xdot") && c.doubles(7, "ee_position, ee_orientation");
}

bool walk(const camera_image_t*, Cursor& c) {
  std::int32_t w = 0, h = 0, n = 0;
  return c.header() && c.int64s(2, "tick, capture_utime") && c.count("width", kMaxImageSide, &w) &&
         c.count("height", kMaxImageSide, &h) && c.int8s(1, "encoding") &&
         c.count("size", kMaxImageBytes, &n) && c.int8s(n, "data");
}

bool walk(const markers_truth_t*, Cursor& c) {
  std::int32_t k = 0;
  return c.header() && c.int64s(1, "tick") && c.count("num_markers", kMaxMarkers, &k) &&
         c.doubles(5 * std::int64_t{k}, "r, s") && c.int8s(k, "visible");
}

bool walk(const feature_points_t*, Cursor& c) {
  std::int32_t k = 0;
  return c.header() && c.int64s(2, "tick, capture_utime") &&
         c.count("num_markers", kMaxMarkers, &k) && c.doubles(2 * std::int64_t{k}, "s") &&
         c.int8s(k, "valid");
}

bool walk(const jacobian_t*, Cursor& c) {
  std::int32_t n = 0, rows = 0, h = 0;
  return c.header() && c.int64s(2, "tick, capture_utime") && c.string("estimator") &&
         c.count("num_dof", kMaxDof, &n) && c.count("point_rows", 2 * kMaxMarkers, &rows) &&
         c.doubles(std::int64_t{rows} * n, "point_jacobian") &&
         c.count("deformation_rows", kMaxFeatures, &h) &&
         c.doubles(std::int64_t{h} * n, "deformation_jacobian");
}

bool walk(const command_t*, Cursor& c) {
  std::int32_t n = 0, g = 0;
  return c.header() && c.int64s(1, "tick") && c.count("num_dof", kMaxDof, &n) &&
         c.doubles(n, "v") && c.int8s(n, "v_saturated") && c.count("num_joints", kMaxJoints, &g) &&
         c.doubles(g, "omega") && c.int8s(g, "omega_saturated") && c.int8s(1, "status");
}

bool walk(const deformation_t*, Cursor& c) {
  std::int32_t h = 0, n = 0, rows = 0;
  return c.header() && c.int64s(1, "tick") && c.count("num_features", kMaxFeatures, &h) &&
         c.doubles(5 * std::int64_t{h}, "y, y_desired, dy, m, ydot") && c.int8s(1, "phase") &&
         c.count("num_dof", kMaxDof, &n) && c.count("jacobian_rows", kMaxFeatures, &rows) &&
         c.doubles(std::int64_t{rows} * n, "jacobian");
}

bool walk(const tick_t*, Cursor& c) {
  return c.header() && c.int64s(2, "tick, sim_utime") && c.int32("period_us") && c.int8s(1, "mode");
}

bool walk(const status_t*, Cursor& c) {
  return c.header() && c.string("process") && c.int32("pid") && c.int8s(1, "state") &&
         c.int64s(3, "tick, deadline_misses, messages_dropped") && c.string("detail");
}

template <typename Msg>
DecodeResult check(const void* data, std::size_t size, std::string* error) {
  if (size > kMaxMessage) {
    if (error) *error = std::to_string(size) + " bytes, more than any message may have";
    return DecodeResult::kInvalid;
  }
  Cursor c(static_cast<const std::uint8_t*>(data), size, error);
  if (!walk(static_cast<const Msg*>(nullptr), c)) return c.result();
  if (c.position() != size) {
    if (error) *error = std::to_string(size - c.position()) + " trailing bytes";
    return DecodeResult::kInvalid;
  }
  return DecodeResult::kOk;
}

}  // namespace

#define DS_WIRE_CHECK(T)                                                                     \
  DecodeResult checkWire(const T*, const void* data, std::size_t size, std::string* error) { \
    return check<T>(data, size, error);                                                      \
  }
DS_WIRE_CHECK(robot_state_t)
DS_WIRE_CHECK(camera_image_t)
DS_WIRE_CHECK(markers_truth_t)
DS_WIRE_CHECK(feature_points_t)
DS_WIRE_CHECK(jacobian_t)
DS_WIRE_CHECK(command_t)
DS_WIRE_CHECK(deformation_t)
DS_WIRE_CHECK(tick_t)
DS_WIRE_CHECK(status_t)
#undef DS_WIRE_CHECK

// lcm-gen's decode leaves a vector as it was when its count is 0: without this a message
// with g joints followed by one with none would look inconsistent forever.
void clearEmptyArrays(robot_state_t* m) {
  if (m->num_joints == 0) {
    m->q.clear();
    m->qdot.clear();
  }
  if (m->num_dof == 0) {
    m->x.clear();
    m->xdot.clear();
  }
}
void clearEmptyArrays(camera_image_t* m) {
  if (m->size == 0) {
    m->data.clear();
  }
}
void clearEmptyArrays(markers_truth_t* m) {
  if (m->num_markers == 0) {
    m->r.clear();
    m->s.clear();
    m->visible.clear();
  }
}
void clearEmptyArrays(feature_points_t* m) {
  if (m->num_markers == 0) {
    m->s.clear();
    m->valid.clear();
  }
}
void clearEmptyArrays(jacobian_t* m) {
  if (m->num_dof != 0) return;
  for (auto& row : m->point_jacobian) row.clear();
  for (auto& row : m->deformation_jacobian) row.clear();
}
void clearEmptyArrays(command_t* m) {
  if (m->num_dof == 0) {
    m->v.clear();
    m->v_saturated.clear();
  }
  if (m->num_joints == 0) {
    m->omega.clear();
    m->omega_saturated.clear();
  }
}
void clearEmptyArrays(deformation_t* m) {
  if (m->num_dof == 0) {
    for (auto& row : m->jacobian) row.clear();
  }
  if (m->num_features != 0) return;
  m->y.clear();
  m->y_desired.clear();
  m->dy.clear();
  m->m.clear();
  m->ydot.clear();
}
void clearEmptyArrays(tick_t*) {}
void clearEmptyArrays(status_t*) {}

}  // namespace deformservo::detail
