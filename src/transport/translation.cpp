#include <cmath>
#include <cstring>
#include <limits>

#include <deformservo/transport/translation.hpp>

namespace deformservo {
namespace {

bool fail(std::string* error, const std::string& what) {
  if (error) *error = what;
  return false;
}

template <typename Derived>
bool finite(const Eigen::DenseBase<Derived>& m) {
  return m.allFinite();
}

template <typename Derived>
bool within(const Eigen::MatrixBase<Derived>& m, double limit) {
  return m.size() == 0 || m.cwiseAbs().maxCoeff() <= limit;
}

bool finiteAll(const std::vector<double>& v) {
  for (double x : v) {
    if (!std::isfinite(x)) return false;
  }
  return true;
}

bool flags01(const std::vector<std::uint8_t>& f) {
  for (std::uint8_t b : f) {
    if (b > 1) return false;
  }
  return true;
}

bool fitsInt32(Eigen::Index n) { return n >= 0 && n <= std::numeric_limits<std::int32_t>::max(); }

void toHeader(const Header& in, header_t* out) {
  out->utime = in.utime;
  out->seq = in.seq;
  out->run_id = in.run_id;
  out->source = in.source;
}

void fromHeader(const header_t& in, Header* out) {
  out->utime = in.utime;
  out->seq = in.seq;
  out->run_id = in.run_id;
  out->source = in.source;
}

void toVector(const VecX& in, std::vector<double>* out) {
  out->assign(in.data(), in.data() + in.size());
}

void fromVector(const std::vector<double>& in, VecX* out) {
  out->resize(static_cast<Eigen::Index>(in.size()));
  for (std::size_t i = 0; i < in.size(); ++i) (*out)(static_cast<Eigen::Index>(i)) = in[i];
}

// 1-bit flags travel as int8_t 0/1.
void toFlags(const std::vector<std::uint8_t>& in, std::vector<int8_t>* out) {
  out->resize(in.size());
  for (std::size_t i = 0; i < in.size(); ++i) (*out)[i] = static_cast<int8_t>(in[i]);
}

bool fromFlags(const std::vector<int8_t>& in, std::vector<std::uint8_t>* out, const char* field,
               std::string* error) {
  out->resize(in.size());
  for (std::size_t i = 0; i < in.size(); ++i) {
    if (in[i] != 0 && in[i] != 1) {
      return fail(error, std::string(field) + "[" + std::to_string(i) + "] must be 0 or 1, got " +
                             std::to_string(in[i]));
    }
    (*out)[i] = static_cast<std::uint8_t>(in[i]);
  }
  return true;
}

// Count field against the array it sizes.
bool countIs(std::size_t actual, std::int64_t count, const char* array, const char* count_name,
             std::string* error) {
  if (count < 0 || actual != static_cast<std::size_t>(count)) {
    return fail(error, std::string(array) + " has " + std::to_string(actual) + " entries but " +
                           count_name + " = " + std::to_string(count));
  }
  return true;
}

template <int Cols>
void toRows(const Eigen::Matrix<double, Eigen::Dynamic, Cols>& in,
            std::vector<std::vector<double>>* out) {
  out->resize(static_cast<std::size_t>(in.rows()));
  for (Eigen::Index r = 0; r < in.rows(); ++r) {
    auto& row = (*out)[static_cast<std::size_t>(r)];
    row.resize(static_cast<std::size_t>(in.cols()));
    for (Eigen::Index c = 0; c < in.cols(); ++c) row[static_cast<std::size_t>(c)] = in(r, c);
  }
}

// Rows of a [rows][cols] LCM array, each checked for its length.
bool rowsOk(const std::vector<std::vector<double>>& rows, std::int64_t n_rows, std::int64_t n_cols,
            const char* array, std::string* error) {
  if (!countIs(rows.size(), n_rows, array, "its row count", error)) return false;
  for (std::size_t r = 0; r < rows.size(); ++r) {
    if (n_cols < 0 || rows[r].size() != static_cast<std::size_t>(n_cols)) {
      return fail(error, std::string(array) + " row " + std::to_string(r) + " has " +
                             std::to_string(rows[r].size()) + " entries, expected " +
                             std::to_string(n_cols));
    }
    if (!finiteAll(rows[r])) {
      return fail(error, std::string(array) + " row " + std::to_string(r) + " is not finite");
    }
  }
  return true;
}

template <int Cols>
void fromRows(const std::vector<std::vector<double>>& rows, Eigen::Index cols,
              Eigen::Matrix<double, Eigen::Dynamic, Cols>* out) {
  out->resize(static_cast<Eigen::Index>(rows.size()), cols);
  for (std::size_t r = 0; r < rows.size(); ++r) {
    for (Eigen::Index c = 0; c < cols; ++c) {
      (*out)(static_cast<Eigen::Index>(r), c) = rows[r][static_cast<std::size_t>(c)];
    }
  }
}

bool dofIs3(std::int32_t n, const char* what, std::string* error) {
  if (n != kDof) {
    return fail(error, std::string(what) + " must be " + std::to_string(kDof) + " (x is the " +
                           "end-effector translation), got " + std::to_string(n));
  }
  return true;
}

}  // namespace

const char* toString(DecodeResult r) {
  switch (r) {
    case DecodeResult::kOk:
      return "ok";
    case DecodeResult::kWrongType:
      return "wrong type: fingerprint does not match";
    case DecodeResult::kTruncated:
      return "truncated: shorter than the 8-byte fingerprint";
    case DecodeResult::kInvalid:
      return "invalid content";
  }
  return "unknown";
}

namespace detail {
DecodeResult checkFingerprint(const void* data, std::size_t size, std::int64_t hash) {
  if (data == nullptr || size < 8) return DecodeResult::kTruncated;
  const auto* b = static_cast<const std::uint8_t*>(data);
  std::uint64_t h = 0;
  for (int i = 0; i < 8; ++i) h = (h << 8) | b[i];
  return h == static_cast<std::uint64_t>(hash) ? DecodeResult::kOk : DecodeResult::kWrongType;
}
}  // namespace detail

// ---------------------------------------------------------------- validate

bool validate(const RobotState& v, std::string* error) {
  if (!fitsInt32(v.q.size())) return fail(error, "RobotState.q: too many joints");
  if (v.qdot.size() != v.q.size()) {
    return fail(error, "RobotState.qdot has " + std::to_string(v.qdot.size()) +
                           " entries, expected q's " + std::to_string(v.q.size()));
  }
  if (!finite(v.q) || !finite(v.qdot)) return fail(error, "RobotState.q/qdot: not finite");
  if (!finite(v.x) || !finite(v.xdot)) return fail(error, "RobotState.x/xdot: not finite");
  if (!finite(v.ee_position) || !finite(v.ee_orientation.coeffs())) {
    return fail(error, "RobotState.ee_position/ee_orientation: not finite");
  }
  if (std::abs(v.ee_orientation.norm() - 1.0) > 1e-6) {
    return fail(error, "RobotState.ee_orientation must be a unit quaternion, norm = " +
                           std::to_string(v.ee_orientation.norm()));
  }
  const double m = wire_limits::kMaxArmValue;
  if (!within(v.q, m) || !within(v.qdot, m) || !within(v.x, m) || !within(v.xdot, m) ||
      !within(v.ee_position, m)) {
    return fail(error, "RobotState: a value beyond " + std::to_string(m) +
                           " (rad, rad/s, m or m/s): no arm's");
  }
  return true;
}

bool validate(const CameraImage& v, std::string* error) {
  if (v.width < 0 || v.height < 0) return fail(error, "CameraImage: negative width or height");
  switch (v.encoding) {
    case ImageEncoding::kGray8: {
      const auto n = static_cast<std::size_t>(v.width) * static_cast<std::size_t>(v.height);
      if (v.data.size() != n) {
        return fail(error, "CameraImage.data has " + std::to_string(v.data.size()) +
                               " bytes, GRAY8 " + std::to_string(v.width) + "x" +
                               std::to_string(v.height) + " needs " + std::to_string(n));
      }
      break;
    }
    case ImageEncoding::kPng:
    case ImageEncoding::kJpeg:
      break;
    default:
      return fail(error, "CameraImage.encoding must be GRAY8 (0), PNG (1) or JPEG (2), got " +
                             std::to_string(static_cast<int>(v.encoding)));
  }
  if (v.data.size() > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max())) {
    return fail(error, "CameraImage.data larger than 2 GiB");
  }
  return true;
}

bool validate(const MarkersTruth& v, std::string* error) {
  const Eigen::Index k = v.r.cols();
  if (!fitsInt32(k)) return fail(error, "MarkersTruth.r: too many markers");
  if (v.s.size() != 2 * k) {
    return fail(error, "MarkersTruth.s has " + std::to_string(v.s.size()) + " entries, expected " +
                           "2k = " + std::to_string(2 * k));
  }
  if (v.visible.size() != static_cast<std::size_t>(k)) {
    return fail(error, "MarkersTruth.visible has " + std::to_string(v.visible.size()) +
                           " flags, expected k = " + std::to_string(k));
  }
  if (!flags01(v.visible)) return fail(error, "MarkersTruth.visible: flags must be 0 or 1");
  if (!finite(v.r) || !finite(v.s)) return fail(error, "MarkersTruth.r/s: not finite");
  return true;
}

bool validate(const FeaturePoints& v, std::string* error) {
  if (v.s.size() % 2 != 0) {
    return fail(error, "FeaturePoints.s must have 2k entries, got " + std::to_string(v.s.size()));
  }
  const Eigen::Index k = v.s.size() / 2;
  if (!fitsInt32(k)) return fail(error, "FeaturePoints.s: too many markers");
  if (v.valid.size() != static_cast<std::size_t>(k)) {
    return fail(error, "FeaturePoints.valid has " + std::to_string(v.valid.size()) +
                           " flags, expected k = " + std::to_string(k));
  }
  if (!flags01(v.valid)) return fail(error, "FeaturePoints.valid: flags must be 0 or 1");
  if (!finite(v.s)) return fail(error, "FeaturePoints.s: not finite");
  if (!within(v.s, wire_limits::kMaxPixel)) {
    return fail(
        error, "FeaturePoints.s: a pixel beyond " + std::to_string(wire_limits::kMaxPixel) + " px");
  }
  return true;
}

bool validate(const JacobianEstimate& v, std::string* error) {
  if (v.point.rows() % 2 != 0) {
    return fail(error,
                "JacobianEstimate.point must have 2k rows, got " + std::to_string(v.point.rows()));
  }
  if (!fitsInt32(v.point.rows()) || !fitsInt32(v.deformation.rows())) {
    return fail(error, "JacobianEstimate: too many rows");
  }
  if (!finite(v.point) || !finite(v.deformation)) {
    return fail(error, "JacobianEstimate.point/deformation: not finite");
  }
  return true;
}

bool validate(const Command& v, std::string* error) {
  if (!fitsInt32(v.omega.size())) return fail(error, "Command.omega: too many joints");
  if (v.omega_saturated.size() != static_cast<std::size_t>(v.omega.size())) {
    return fail(error, "Command.omega_saturated has " + std::to_string(v.omega_saturated.size()) +
                           " flags, expected omega's " + std::to_string(v.omega.size()));
  }
  if (!flags01(v.omega_saturated)) return fail(error, "Command.omega_saturated: flags must be 0/1");
  // NaN never reaches a robot command.
  if (!finite(v.v) || !finite(v.omega)) return fail(error, "Command.v/omega: not finite");
  switch (v.status) {
    case CommandStatus::kOk:
    case CommandStatus::kStaleInput:
    case CommandStatus::kInvalidInput:
      return true;
  }
  return fail(error, "Command.status must be OK (0), STALE_INPUT (1) or INVALID_INPUT (2), got " +
                         std::to_string(static_cast<int>(v.status)));
}

bool validate(const DeformationState& v, std::string* error) {
  const Eigen::Index h = v.y.size();
  if (!fitsInt32(h)) return fail(error, "DeformationState.y: too many features");
  const std::pair<const char*, const VecX*> others[] = {
      {"y_desired", &v.y_desired}, {"dy", &v.dy}, {"m", &v.m}, {"ydot", &v.ydot}};
  for (const auto& [name, vec] : others) {
    if (vec->size() != h) {
      return fail(error, std::string("DeformationState.") + name + " has " +
                             std::to_string(vec->size()) +
                             " entries, expected h = " + std::to_string(h));
    }
    if (!finite(*vec)) return fail(error, std::string("DeformationState.") + name + ": not finite");
  }
  if (!finite(v.y)) return fail(error, "DeformationState.y: not finite");
  if (v.J.rows() != 0 && v.J.rows() != h) {
    return fail(error, "DeformationState.J has " + std::to_string(v.J.rows()) +
                           " rows, expected 0 or h = " + std::to_string(h));
  }
  if (!finite(v.J)) return fail(error, "DeformationState.J: not finite");
  switch (v.phase) {
    case RunPhase::kInit:
    case RunPhase::kServo:
    case RunPhase::kFinal:
      return true;
  }
  return fail(error, "DeformationState.phase must be INIT (0), SERVO (1) or FINAL (2), got " +
                         std::to_string(static_cast<int>(v.phase)));
}

bool validate(const Tick& v, std::string* error) {
  if (v.tick < 0) return fail(error, "Tick.tick must be >= 0, got " + std::to_string(v.tick));
  if (v.period_us < 0) return fail(error, "Tick.period_us must be >= 0");
  if (v.mode != TimingMode::kLockstep && v.mode != TimingMode::kRealtime) {
    return fail(error, "Tick.mode must be LOCKSTEP (0) or REALTIME (1), got " +
                           std::to_string(static_cast<int>(v.mode)));
  }
  return true;
}

bool validate(const ProcessStatus& v, std::string* error) {
  switch (v.state) {
    case ProcessState::kStarting:
    case ProcessState::kRunning:
    case ProcessState::kStopping:
    case ProcessState::kFailed:
      return true;
  }
  return fail(error,
              "ProcessStatus.state must be 0..3, got " + std::to_string(static_cast<int>(v.state)));
}

// ---------------------------------------------------------------- toMessage

bool toMessage(const RobotState& in, robot_state_t* out, std::string* error) {
  if (!validate(in, error)) return false;
  toHeader(in.header, &out->header);
  out->tick = in.tick;
  out->num_joints = static_cast<int32_t>(in.q.size());
  toVector(in.q, &out->q);
  toVector(in.qdot, &out->qdot);
  out->num_dof = kDof;
  out->x.assign(in.x.data(), in.x.data() + kDof);
  out->xdot.assign(in.xdot.data(), in.xdot.data() + kDof);
  for (int i = 0; i < 3; ++i) out->ee_position[i] = in.ee_position(i);
  out->ee_orientation[0] = in.ee_orientation.w();
  out->ee_orientation[1] = in.ee_orientation.x();
  out->ee_orientation[2] = in.ee_orientation.y();
  out->ee_orientation[3] = in.ee_orientation.z();
  return true;
}

bool toMessage(const CameraImage& in, camera_image_t* out, std::string* error) {
  if (!validate(in, error)) return false;
  toHeader(in.header, &out->header);
  out->tick = in.tick;
  out->capture_utime = in.capture_utime;
  out->width = in.width;
  out->height = in.height;
  out->encoding = static_cast<int8_t>(in.encoding);
  out->size = static_cast<int32_t>(in.data.size());
  out->data.assign(in.data.begin(), in.data.end());
  return true;
}

bool toMessage(const MarkersTruth& in, markers_truth_t* out, std::string* error) {
  if (!validate(in, error)) return false;
  toHeader(in.header, &out->header);
  out->tick = in.tick;
  const auto k = static_cast<std::size_t>(in.r.cols());
  out->num_markers = static_cast<int32_t>(k);
  out->r.resize(k);
  out->s.resize(k);
  for (std::size_t i = 0; i < k; ++i) {
    const auto c = static_cast<Eigen::Index>(i);
    out->r[i] = {in.r(0, c), in.r(1, c), in.r(2, c)};
    out->s[i] = {in.s(2 * c), in.s(2 * c + 1)};
  }
  toFlags(in.visible, &out->visible);
  return true;
}

bool toMessage(const FeaturePoints& in, feature_points_t* out, std::string* error) {
  if (!validate(in, error)) return false;
  toHeader(in.header, &out->header);
  out->tick = in.tick;
  out->capture_utime = in.capture_utime;
  const auto k = static_cast<std::size_t>(in.s.size() / 2);
  out->num_markers = static_cast<int32_t>(k);
  out->s.resize(k);
  for (std::size_t i = 0; i < k; ++i) {
    const auto c = static_cast<Eigen::Index>(i);
    out->s[i] = {in.s(2 * c), in.s(2 * c + 1)};
  }
  toFlags(in.valid, &out->valid);
  return true;
}

bool toMessage(const JacobianEstimate& in, jacobian_t* out, std::string* error) {
  if (!validate(in, error)) return false;
  toHeader(in.header, &out->header);
  out->tick = in.tick;
  out->capture_utime = in.capture_utime;
  out->estimator = in.estimator;
  out->num_dof = kDof;
  out->point_rows = static_cast<int32_t>(in.point.rows());
  toRows(in.point, &out->point_jacobian);
  out->deformation_rows = static_cast<int32_t>(in.deformation.rows());
  toRows(in.deformation, &out->deformation_jacobian);
  return true;
}

bool toMessage(const Command& in, command_t* out, std::string* error) {
  if (!validate(in, error)) return false;
  toHeader(in.header, &out->header);
  out->tick = in.tick;
  out->num_dof = kDof;
  out->v.assign(in.v.data(), in.v.data() + kDof);
  out->v_saturated.resize(kDof);
  for (std::size_t i = 0; i < kDof; ++i) out->v_saturated[i] = in.v_saturated[i] ? 1 : 0;
  out->num_joints = static_cast<int32_t>(in.omega.size());
  toVector(in.omega, &out->omega);
  toFlags(in.omega_saturated, &out->omega_saturated);
  out->status = static_cast<int8_t>(in.status);
  return true;
}

bool toMessage(const DeformationState& in, deformation_t* out, std::string* error) {
  if (!validate(in, error)) return false;
  toHeader(in.header, &out->header);
  out->tick = in.tick;
  out->num_features = static_cast<int32_t>(in.y.size());
  toVector(in.y, &out->y);
  toVector(in.y_desired, &out->y_desired);
  toVector(in.dy, &out->dy);
  toVector(in.m, &out->m);
  toVector(in.ydot, &out->ydot);
  out->phase = static_cast<int8_t>(in.phase);
  out->num_dof = kDof;
  out->jacobian_rows = static_cast<int32_t>(in.J.rows());
  toRows(in.J, &out->jacobian);
  return true;
}

bool toMessage(const Tick& in, tick_t* out, std::string* error) {
  if (!validate(in, error)) return false;
  toHeader(in.header, &out->header);
  out->tick = in.tick;
  out->sim_utime = in.sim_utime;
  out->period_us = in.period_us;
  out->mode = static_cast<int8_t>(in.mode);
  return true;
}

bool toMessage(const ProcessStatus& in, status_t* out, std::string* error) {
  if (!validate(in, error)) return false;
  toHeader(in.header, &out->header);
  out->process = in.process;
  out->pid = in.pid;
  out->state = static_cast<int8_t>(in.state);
  out->tick = in.tick;
  out->deadline_misses = in.deadline_misses;
  out->messages_dropped = in.messages_dropped;
  out->detail = in.detail;
  return true;
}

// ---------------------------------------------------------------- fromMessage

bool fromMessage(const robot_state_t& in, RobotState* out, std::string* error) {
  if (!countIs(in.q.size(), in.num_joints, "robot_state_t.q", "num_joints", error) ||
      !countIs(in.qdot.size(), in.num_joints, "robot_state_t.qdot", "num_joints", error) ||
      !dofIs3(in.num_dof, "robot_state_t.num_dof", error) ||
      !countIs(in.x.size(), in.num_dof, "robot_state_t.x", "num_dof", error) ||
      !countIs(in.xdot.size(), in.num_dof, "robot_state_t.xdot", "num_dof", error)) {
    return false;
  }
  fromHeader(in.header, &out->header);
  out->tick = in.tick;
  fromVector(in.q, &out->q);
  fromVector(in.qdot, &out->qdot);
  out->x = Vec3(in.x[0], in.x[1], in.x[2]);
  out->xdot = Vec3(in.xdot[0], in.xdot[1], in.xdot[2]);
  out->ee_position = Vec3(in.ee_position[0], in.ee_position[1], in.ee_position[2]);
  out->ee_orientation = Eigen::Quaterniond(in.ee_orientation[0], in.ee_orientation[1],
                                           in.ee_orientation[2], in.ee_orientation[3]);
  return validate(*out, error);
}

bool fromMessage(const camera_image_t& in, CameraImage* out, std::string* error) {
  if (!countIs(in.data.size(), in.size, "camera_image_t.data", "size", error)) return false;
  fromHeader(in.header, &out->header);
  out->tick = in.tick;
  out->capture_utime = in.capture_utime;
  out->width = in.width;
  out->height = in.height;
  out->encoding = static_cast<ImageEncoding>(in.encoding);
  out->data.assign(in.data.begin(), in.data.end());
  return validate(*out, error);
}

bool fromMessage(const markers_truth_t& in, MarkersTruth* out, std::string* error) {
  if (!countIs(in.r.size(), in.num_markers, "markers_truth_t.r", "num_markers", error) ||
      !countIs(in.s.size(), in.num_markers, "markers_truth_t.s", "num_markers", error) ||
      !countIs(in.visible.size(), in.num_markers, "markers_truth_t.visible", "num_markers",
               error)) {
    return false;
  }
  const auto k = static_cast<Eigen::Index>(in.num_markers);
  fromHeader(in.header, &out->header);
  out->tick = in.tick;
  out->r.resize(3, k);
  out->s.resize(2 * k);
  for (Eigen::Index i = 0; i < k; ++i) {
    const auto& r = in.r[static_cast<std::size_t>(i)];
    const auto& s = in.s[static_cast<std::size_t>(i)];
    out->r.col(i) = Vec3(r[0], r[1], r[2]);
    out->s.segment<2>(2 * i) = Vec2(s[0], s[1]);
  }
  if (!fromFlags(in.visible, &out->visible, "markers_truth_t.visible", error)) return false;
  return validate(*out, error);
}

bool fromMessage(const feature_points_t& in, FeaturePoints* out, std::string* error) {
  if (!countIs(in.s.size(), in.num_markers, "feature_points_t.s", "num_markers", error) ||
      !countIs(in.valid.size(), in.num_markers, "feature_points_t.valid", "num_markers", error)) {
    return false;
  }
  const auto k = static_cast<Eigen::Index>(in.num_markers);
  fromHeader(in.header, &out->header);
  out->tick = in.tick;
  out->capture_utime = in.capture_utime;
  out->s.resize(2 * k);
  for (Eigen::Index i = 0; i < k; ++i) {
    const auto& s = in.s[static_cast<std::size_t>(i)];
    out->s.segment<2>(2 * i) = Vec2(s[0], s[1]);
  }
  if (!fromFlags(in.valid, &out->valid, "feature_points_t.valid", error)) return false;
  return validate(*out, error);
}

bool fromMessage(const jacobian_t& in, JacobianEstimate* out, std::string* error) {
  if (!dofIs3(in.num_dof, "jacobian_t.num_dof", error) ||
      !rowsOk(in.point_jacobian, in.point_rows, in.num_dof, "jacobian_t.point_jacobian", error) ||
      !rowsOk(in.deformation_jacobian, in.deformation_rows, in.num_dof,
              "jacobian_t.deformation_jacobian", error)) {
    return false;
  }
  fromHeader(in.header, &out->header);
  out->tick = in.tick;
  out->capture_utime = in.capture_utime;
  out->estimator = in.estimator;
  fromRows(in.point_jacobian, kDof, &out->point);
  fromRows(in.deformation_jacobian, kDof, &out->deformation);
  return validate(*out, error);
}

bool fromMessage(const command_t& in, Command* out, std::string* error) {
  if (!dofIs3(in.num_dof, "command_t.num_dof", error) ||
      !countIs(in.v.size(), in.num_dof, "command_t.v", "num_dof", error) ||
      !countIs(in.v_saturated.size(), in.num_dof, "command_t.v_saturated", "num_dof", error) ||
      !countIs(in.omega.size(), in.num_joints, "command_t.omega", "num_joints", error) ||
      !countIs(in.omega_saturated.size(), in.num_joints, "command_t.omega_saturated", "num_joints",
               error)) {
    return false;
  }
  fromHeader(in.header, &out->header);
  out->tick = in.tick;
  out->v = Vec3(in.v[0], in.v[1], in.v[2]);
  for (std::size_t i = 0; i < kDof; ++i) {
    if (in.v_saturated[i] != 0 && in.v_saturated[i] != 1) {
      return fail(error, "command_t.v_saturated[" + std::to_string(i) + "] must be 0 or 1");
    }
    out->v_saturated[i] = in.v_saturated[i] == 1;
  }
  fromVector(in.omega, &out->omega);
  if (!fromFlags(in.omega_saturated, &out->omega_saturated, "command_t.omega_saturated", error)) {
    return false;
  }
  out->status = static_cast<CommandStatus>(in.status);
  return validate(*out, error);
}

bool fromMessage(const deformation_t& in, DeformationState* out, std::string* error) {
  const std::pair<const char*, const std::vector<double>*> arrays[] = {
      {"deformation_t.y", &in.y},
      {"deformation_t.y_desired", &in.y_desired},
      {"deformation_t.dy", &in.dy},
      {"deformation_t.m", &in.m},
      {"deformation_t.ydot", &in.ydot}};
  for (const auto& [name, vec] : arrays) {
    if (!countIs(vec->size(), in.num_features, name, "num_features", error)) return false;
  }
  if (!dofIs3(in.num_dof, "deformation_t.num_dof", error) ||
      !rowsOk(in.jacobian, in.jacobian_rows, in.num_dof, "deformation_t.jacobian", error)) {
    return false;
  }
  fromHeader(in.header, &out->header);
  out->tick = in.tick;
  fromVector(in.y, &out->y);
  fromVector(in.y_desired, &out->y_desired);
  fromVector(in.dy, &out->dy);
  fromVector(in.m, &out->m);
  fromVector(in.ydot, &out->ydot);
  out->phase = static_cast<RunPhase>(in.phase);
  fromRows(in.jacobian, kDof, &out->J);
  return validate(*out, error);
}

bool fromMessage(const tick_t& in, Tick* out, std::string* error) {
  fromHeader(in.header, &out->header);
  out->tick = in.tick;
  out->sim_utime = in.sim_utime;
  out->period_us = in.period_us;
  out->mode = static_cast<TimingMode>(in.mode);
  return validate(*out, error);
}

bool fromMessage(const status_t& in, ProcessStatus* out, std::string* error) {
  fromHeader(in.header, &out->header);
  out->process = in.process;
  out->pid = in.pid;
  out->state = static_cast<ProcessState>(in.state);
  out->tick = in.tick;
  out->deadline_misses = in.deadline_misses;
  out->messages_dropped = in.messages_dropped;
  out->detail = in.detail;
  return validate(*out, error);
}

const char* imageLogName(const ImageLogPolicy& p) {
  if (!p.keep) return "none";
  switch (p.encoding) {
    case ImageEncoding::kPng:
      return "png";
    case ImageEncoding::kJpeg:
      return "jpeg";
    default:
      return "raw";
  }
}

bool parseImageLog(const std::string& name, ImageLogPolicy* p) {
  if (name == "none") {
    p->keep = false;
    return true;
  }
  const ImageEncoding e = name == "jpeg"  ? ImageEncoding::kJpeg
                          : name == "png" ? ImageEncoding::kPng
                                          : ImageEncoding::kGray8;
  if (e == ImageEncoding::kGray8 && name != "raw") return false;
  p->keep = true;
  p->encoding = e;
  return true;
}

}  // namespace deformservo
