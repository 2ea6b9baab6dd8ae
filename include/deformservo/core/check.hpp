#pragma once
// Input validation that throws std::invalid_argument with a message naming the offending value.

#include <sstream>
#include <stdexcept>
#include <string>

namespace deformservo {

/// Throws std::invalid_argument("<where>: <what>") when cond is false.
inline void require(bool cond, const std::string& where, const std::string& what) {
  if (!cond) throw std::invalid_argument(where + ": " + what);
}

/// Builds a message from streamable parts: describe("expected ", 3, " got ", n).
template <typename... Args>
std::string describe(const Args&... args) {
  std::ostringstream os;
  (os << ... << args);
  return os.str();
}

}  // namespace deformservo
