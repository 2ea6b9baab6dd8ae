#pragma once
// A small streaming JSON writer for run summaries: objects, arrays, strings, numbers, booleans
// and null. Non-finite numbers are written as null (JSON has no NaN or infinity).

#include <optional>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

#include <deformservo/core/types.hpp>

namespace deformservo {

/// Writes one JSON value to a stream, indented by two spaces. Misuse (a value where a key is
/// expected, unbalanced ends) throws std::logic_error.
class JsonWriter {
 public:
  explicit JsonWriter(std::ostream& out);

  void beginObject();
  void endObject();
  void beginArray();
  void endArray();
  /// The next member's name (inside an object).
  void key(std::string_view name);

  void value(std::string_view text);
  void value(const char* text) { value(std::string_view(text)); }
  void value(double number);  ///< shortest round-trip form; NaN and inf become null
  void value(long number);
  void value(int number) { value(static_cast<long>(number)); }
  void value(bool flag);
  void value(const std::optional<double>& number);  ///< null when empty
  void value(const VecX& numbers);                  ///< an array of numbers
  void null();

  /// key(name) then value(v).
  template <typename T>
  void member(std::string_view name, const T& v) {
    key(name);
    value(v);
  }

  /// Text of a JSON string literal for `text`, quotes included.
  static std::string quote(std::string_view text);
  /// Shortest text that reads back as `number` (finite numbers only).
  static std::string number(double number);

 private:
  void beforeValue();
  void newline();

  std::ostream& out_;
  /// Per open container: true for an object; and whether it holds a member yet.
  std::vector<bool> is_object_, has_member_;
  bool expect_value_ = false;  ///< a key was written, its value is due
  bool done_ = false;          ///< the top-level value is complete
};

}  // namespace deformservo
