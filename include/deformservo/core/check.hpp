#pragma once
// Input validation that throws std::invalid_argument with a message naming the offending value.
// The message is only built when the check fails, so checks cost nothing inside a control tick.

#include <sstream>
#include <stdexcept>
#include <string>

namespace deformservo {

/// Throws std::invalid_argument("<where>: <what>").
[[noreturn]] inline void throwInvalid(const std::string& where, const std::string& what) {
  throw std::invalid_argument(where + ": " + what);
}

/// Builds a message from streamable parts: describe("expected ", 3, " got ", n).
template <typename... Args>
std::string describe(const Args&... args) {
  std::ostringstream os;
  (os << ... << args);
  return os.str();
}

}  // namespace deformservo

/// Throws std::invalid_argument("<where>: <what>") unless cond holds; `what` (often a
/// describe(...) call) is evaluated only on failure.
#define DS_REQUIRE(cond, where, what)                          \
  do {                                                         \
    if (!(cond)) ::deformservo::throwInvalid((where), (what)); \
  } while (false)
