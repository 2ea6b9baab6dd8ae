#pragma once
// Strict YAML reading over yaml-cpp: every value is read through a MapReader that knows its file,
// line and dotted key path, so that unknown keys, missing keys, wrong types and out-of-range
// values become a ConfigError naming all three and what was expected.

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include <deformservo/core/types.hpp>

namespace deformservo::config {

/// A configuration error: "<file>:<line>: <key>: <what>" (line 0 and an empty key are omitted).
class ConfigError : public std::invalid_argument {
 public:
  ConfigError(std::string file, int line, std::string key, std::string what);
  const std::string& file() const { return file_; }
  /// 1-based line of the offending node, 0 when unknown (e.g. a value set by an override).
  int line() const { return line_; }
  /// Dotted key path, e.g. "material.young_modulus" or "markers[2].position".
  const std::string& key() const { return key_; }
  /// What was expected, e.g. "expected a number > 0, got -3".
  const std::string& what_expected() const { return what_; }

 private:
  std::string file_;
  int line_;
  std::string key_;
  std::string what_;
};

/// Where a document came from: its file and the "a.b.c=VALUE" overrides applied to it (values
/// set by an override are reported as such instead of by line).
struct Source {
  std::string file;
  std::vector<std::string> overrides;
};

/// Loads a YAML file; a missing file or a syntax error is a ConfigError naming file and line.
YAML::Node loadFile(const std::string& path);

/// Applies "a.b.c=VALUE" to root before validation: VALUE is parsed as YAML (a number, a string,
/// a list such as [1, 2, 3], ...); a path component that is a number indexes a sequence. Missing
/// map keys are created (validation then rejects unknown ones). Throws ConfigError (file
/// "<override>") on a malformed assignment, a path through a scalar or an index out of range.
void applyOverride(YAML::Node& root, const std::string& assignment);

class MapReader;

/// Reads a sequence of maps (e.g. the markers of a scene).
std::vector<MapReader> readMapSequence(const MapReader& parent, const std::string& key);

/// Strict reader of one YAML map. Read every key you accept, then call finish(): any key that
/// was not read is reported as unknown. Readers are cheap to copy (the file name is shared).
class MapReader {
 public:
  /// Throws ConfigError unless node is a map. path: dotted path of node ("" for the root).
  MapReader(YAML::Node node, std::shared_ptr<const Source> source, std::string path);

  /// Whether key is present; it becomes a known key of this map (see finish()).
  bool has(const std::string& key) const;

  /// Required values; T is double, int, bool, std::string, std::uint64_t, Vec3, std::array<int, 3>
  /// or std::vector<double>.
  template <typename T>
  T required(const std::string& key) const;
  /// Optional values with a default.
  template <typename T>
  T optional(const std::string& key, const T& fallback) const {
    return has(key) ? required<T>(key) : fallback;
  }
  /// Required double with a closed or open range check ("expected a number in (lo, hi]").
  double number(const std::string& key, double lo, double hi, bool lo_open = false,
                bool hi_open = false) const;
  double number(const std::string& key, double fallback, double lo, double hi, bool lo_open = false,
                bool hi_open = false) const;
  /// Required integer in [lo, hi].
  int integer(const std::string& key, int lo, int hi) const;
  int integer(const std::string& key, int fallback, int lo, int hi) const;
  /// Required string among choices.
  std::string choice(const std::string& key, const std::vector<std::string>& choices) const;
  std::string choice(const std::string& key, const std::string& fallback,
                     const std::vector<std::string>& choices) const;

  /// Required / optional sub-map.
  MapReader map(const std::string& key) const;
  std::optional<MapReader> optionalMap(const std::string& key) const;

  /// Throws ConfigError naming the first key that was never read ("unknown key; expected one
  /// of ...").
  void finish() const;

  /// A ConfigError at key (its value's line if present, the map's line otherwise).
  ConfigError error(const std::string& key, const std::string& what) const;
  /// Throws error(key, what) unless cond.
  void check(bool cond, const std::string& key, const std::string& what) const {
    if (!cond) throw error(key, what);
  }

  const std::string& path() const { return path_; }
  std::string childPath(const std::string& key) const;
  const YAML::Node& node() const { return node_; }
  const std::shared_ptr<const Source>& source() const { return source_; }
  /// 1-based line of this map (0 if it came from an override).
  int line() const;

 private:
  friend std::vector<MapReader> readMapSequence(const MapReader& parent, const std::string& key);
  YAML::Node value(const std::string& key) const;
  int lineOf(const YAML::Node& n, const std::string& path) const;

  YAML::Node node_;
  std::shared_ptr<const Source> source_;
  std::string path_;
  std::shared_ptr<std::set<std::string>> read_;
};

template <>
double MapReader::required<double>(const std::string& key) const;
template <>
int MapReader::required<int>(const std::string& key) const;
template <>
std::uint64_t MapReader::required<std::uint64_t>(const std::string& key) const;
template <>
bool MapReader::required<bool>(const std::string& key) const;
template <>
std::string MapReader::required<std::string>(const std::string& key) const;
template <>
std::vector<double> MapReader::required<std::vector<double>>(const std::string& key) const;
template <>
Vec3 MapReader::required<Vec3>(const std::string& key) const;
template <>
std::array<int, 3> MapReader::required<std::array<int, 3>>(const std::string& key) const;

}  // namespace deformservo::config
