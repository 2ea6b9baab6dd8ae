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

/// "a, b or c" from the `name` of each entry: a registry's names, for messages.
template <typename Entries>
std::string joinNames(const Entries& entries) {
  std::string s;
  std::size_t i = 0;
  for (const auto& e : entries) {
    if (i > 0) s += i + 1 == entries.size() ? " or " : ", ";
    s += e.name;
    ++i;
  }
  return s;
}

/// The entry of `entries` whose `name` is `name`; throws std::invalid_argument("unknown
/// <what> '<name>' (expected a, b or c)").
template <typename Entries>
const auto& findByName(const Entries& entries, const std::string& name, const char* what) {
  for (const auto& e : entries)
    if (e.name == name) return e;
  throw std::invalid_argument(
      describe("unknown ", what, " '", name, "' (expected ", joinNames(entries), ")"));
}

}  // namespace deformservo

/// Throws std::invalid_argument("<where>: <what>") unless cond holds; `what` (often a
/// describe(...) call) is evaluated only on failure.
#define DS_REQUIRE(cond, where, what)                          \
  do {                                                         \
    if (!(cond)) ::deformservo::throwInvalid((where), (what)); \
  } while (false)
