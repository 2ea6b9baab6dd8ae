#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include <deformservo/core/check.hpp>
#include <deformservo/experiment/trace_writer.hpp>

namespace deformservo {

namespace {
constexpr std::size_t kMaxNumberChars = 32;  // shortest round-trip double < 25 chars
}

std::vector<std::string> TraceWriter::columns(int markers, int features) {
  std::vector<std::string> c{"t", "phase"};
  for (int i = 0; i < kDof; ++i) c.push_back("x_" + std::to_string(i));
  for (int i = 0; i < kDof; ++i) c.push_back("v_" + std::to_string(i));
  for (const char* name : {"y", "dy", "ydot", "m"}) {
    for (int j = 0; j < features; ++j) c.push_back(std::string(name) + "_" + std::to_string(j));
  }
  for (int i = 0; i < 2 * markers; ++i) c.push_back("s_" + std::to_string(i));
  c.push_back("saturated");
  c.push_back("rank_deficient");
  return c;
}

TraceWriter::TraceWriter(const std::string& path, int markers, int features)
    : path_(path), k_(markers), h_(features) {
  DS_REQUIRE(
      markers >= 1 && features >= 1, "TraceWriter",
      describe("needs k >= 1 markers and h >= 1 features, got k = ", markers, ", h = ", features));
  file_ = std::fopen(path.c_str(), "w");
  if (file_ == nullptr) {
    throw std::runtime_error(describe(path, ": cannot open for writing: ", std::strerror(errno)));
  }
  const auto cols = columns(markers, features);
  std::string header;
  for (std::size_t i = 0; i < cols.size(); ++i) header += (i ? "," : "") + cols[i];
  header += '\n';
  std::fputs(header.c_str(), file_);
  line_.resize(cols.size() * (kMaxNumberChars + 1) + 16);
}

TraceWriter::~TraceWriter() {
  if (file_ != nullptr) std::fclose(file_);
}

void TraceWriter::put(double v) {
  char* p = line_.data() + len_;
  if (len_ > 0) *p++ = ',';
  if (std::isfinite(v)) {
    p = std::to_chars(p, p + kMaxNumberChars, v).ptr;
  } else {
    std::memcpy(p, "nan", 3);
    p += 3;
  }
  len_ = static_cast<std::size_t>(p - line_.data());
}

void TraceWriter::put(const VecX& v) {
  for (Eigen::Index i = 0; i < v.size(); ++i) put(v[i]);
}

void TraceWriter::add(const TickRecord& tick) {
  DS_REQUIRE(file_ != nullptr, "TraceWriter::add", describe(path_, " is closed"));
  DS_REQUIRE(tick.y.size() == h_ && tick.dy.size() == h_ && tick.ydot.size() == h_ &&
                 tick.m.size() == h_ && tick.s.size() == 2 * k_,
             "TraceWriter::add",
             describe("expected y, dy, ydot, m of h = ", h_, " and s of 2k = ", 2 * k_,
                      " entries, got ", tick.y.size(), ", ", tick.dy.size(), ", ", tick.ydot.size(),
                      ", ", tick.m.size(), ", ", tick.s.size()));
  len_ = 0;
  put(tick.t);
  const char* phase = tick.phase == ServoPhase::kServo ? ",servo" : ",init";
  const std::size_t n = std::strlen(phase);
  std::memcpy(line_.data() + len_, phase, n);
  len_ += n;
  for (int i = 0; i < kDof; ++i) put(tick.x[i]);
  for (int i = 0; i < kDof; ++i) put(tick.v[i]);
  put(tick.y);
  put(tick.dy);
  put(tick.ydot);
  put(tick.m);
  put(tick.s);
  put(tick.saturated ? 1.0 : 0.0);
  put(tick.rank_deficient ? 1.0 : 0.0);
  line_[len_++] = '\n';
  std::fwrite(line_.data(), 1, len_, file_);
  ++rows_;
}

void TraceWriter::close() {
  if (file_ == nullptr) return;
  const bool failed = std::ferror(file_) != 0;
  const int rc = std::fclose(file_);
  file_ = nullptr;
  if (failed || rc != 0) throw std::runtime_error(describe(path_, ": write failed"));
}

}  // namespace deformservo
