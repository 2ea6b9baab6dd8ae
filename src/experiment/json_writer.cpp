#include <charconv>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include <deformservo/experiment/json_writer.hpp>

namespace deformservo {

JsonWriter::JsonWriter(std::ostream& out) : out_(out) {}

void JsonWriter::newline() {
  out_ << '\n';
  for (std::size_t i = 0; i < is_object_.size(); ++i) out_ << "  ";
}

void JsonWriter::beforeValue() {
  if (done_) throw std::logic_error("JsonWriter: the top-level value is already complete");
  if (is_object_.empty()) return;
  if (is_object_.back()) {
    if (!expect_value_) throw std::logic_error("JsonWriter: a value inside an object needs a key");
    expect_value_ = false;
    return;
  }
  if (has_member_.back()) out_ << ',';
  has_member_.back() = true;
  newline();
}

void JsonWriter::key(std::string_view name) {
  if (is_object_.empty() || !is_object_.back() || expect_value_) {
    throw std::logic_error("JsonWriter: a key belongs directly inside an object");
  }
  if (has_member_.back()) out_ << ',';
  has_member_.back() = true;
  newline();
  out_ << quote(name) << ": ";
  expect_value_ = true;
}

void JsonWriter::beginObject() {
  beforeValue();
  out_ << '{';
  is_object_.push_back(true);
  has_member_.push_back(false);
}

void JsonWriter::beginArray() {
  beforeValue();
  out_ << '[';
  is_object_.push_back(false);
  has_member_.push_back(false);
}

void JsonWriter::endObject() {
  if (is_object_.empty() || !is_object_.back() || expect_value_) {
    throw std::logic_error("JsonWriter: endObject without a matching beginObject");
  }
  const bool had = has_member_.back();
  is_object_.pop_back();
  has_member_.pop_back();
  if (had) newline();
  out_ << '}';
  if (is_object_.empty()) {
    done_ = true;
    out_ << '\n';
  }
}

void JsonWriter::endArray() {
  if (is_object_.empty() || is_object_.back()) {
    throw std::logic_error("JsonWriter: endArray without a matching beginArray");
  }
  const bool had = has_member_.back();
  is_object_.pop_back();
  has_member_.pop_back();
  if (had) newline();
  out_ << ']';
  if (is_object_.empty()) {
    done_ = true;
    out_ << '\n';
  }
}

void JsonWriter::value(std::string_view text) {
  beforeValue();
  out_ << quote(text);
}

void JsonWriter::value(double number) {
  if (!std::isfinite(number)) {
    null();
    return;
  }
  beforeValue();
  out_ << JsonWriter::number(number);
}

void JsonWriter::value(long number) {
  beforeValue();
  out_ << number;
}

void JsonWriter::value(bool flag) {
  beforeValue();
  out_ << (flag ? "true" : "false");
}

void JsonWriter::value(const std::optional<double>& number) {
  if (number) {
    value(*number);
  } else {
    null();
  }
}

void JsonWriter::value(const VecX& numbers) {
  beginArray();
  for (Eigen::Index i = 0; i < numbers.size(); ++i) value(numbers[i]);
  endArray();
}

void JsonWriter::null() {
  beforeValue();
  out_ << "null";
}

std::string JsonWriter::quote(std::string_view text) {
  std::string q;
  q.reserve(text.size() + 2);
  q += '"';
  for (const char c : text) {
    switch (c) {
      case '"':
        q += "\\\"";
        break;
      case '\\':
        q += "\\\\";
        break;
      case '\n':
        q += "\\n";
        break;
      case '\r':
        q += "\\r";
        break;
      case '\t':
        q += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(c));
          q += buf;
        } else {
          q += c;
        }
    }
  }
  q += '"';
  return q;
}

std::string JsonWriter::number(double number) {
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof buf, number);
  return std::string(buf, res.ptr);
}

}  // namespace deformservo
