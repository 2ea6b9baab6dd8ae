#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <sstream>

#include <deformservo/config/yaml.hpp>

namespace deformservo::config {

namespace {

std::string formatMessage(const std::string& file, int line, const std::string& key,
                          const std::string& what) {
  std::ostringstream os;
  os << (file.empty() ? std::string("<config>") : file);
  if (line > 0) os << ':' << line;
  os << ": ";
  if (!key.empty()) os << key << ": ";
  os << what;
  return os.str();
}

std::string scalarText(const YAML::Node& n) {
  if (n.IsScalar()) return "'" + n.Scalar() + "'";
  if (n.IsSequence()) return "a sequence";
  if (n.IsMap()) return "a map";
  return "nothing";
}

bool isIndex(const std::string& s) {
  // At most 9 digits: an index that fits any sequence's size type (and std::stoul).
  return !s.empty() && s.size() <= 9 &&
         std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

std::vector<std::string> splitPath(const std::string& path) {
  std::vector<std::string> parts;
  std::string cur;
  for (char c : path) {
    if (c == '.') {
      parts.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  parts.push_back(cur);
  return parts;
}

// "markers.0.position" -> "markers[0].position", the form MapReader paths take.
std::string normalisePath(const std::vector<std::string>& parts) {
  std::string out;
  for (const std::string& p : parts) {
    if (isIndex(p)) {
      out += "[" + p + "]";
    } else {
      if (!out.empty()) out += '.';
      out += p;
    }
  }
  return out;
}

std::string overrideKey(const std::string& assignment) {
  const auto eq = assignment.find('=');
  return normalisePath(splitPath(assignment.substr(0, eq)));
}

bool overridden(const Source& src, const std::string& path) {
  for (const std::string& o : src.overrides) {
    const std::string k = overrideKey(o);
    if (path == k) return true;
    if (path.size() > k.size() && path.compare(0, k.size(), k) == 0 &&
        (path[k.size()] == '.' || path[k.size()] == '[')) {
      return true;
    }
    // A map an override created on its way to its key (e.g. "foo" for "foo.bar=1").
    if (k.size() > path.size() && k.compare(0, path.size(), path) == 0 &&
        (k[path.size()] == '.' || k[path.size()] == '[')) {
      return true;
    }
  }
  return false;
}

template <typename T>
bool convertScalar(const YAML::Node& n, T& out) {
  if (!n.IsScalar()) return false;
  try {
    out = n.as<T>();
    return true;
  } catch (const YAML::Exception&) {
    return false;
  }
}

bool convertDouble(const YAML::Node& n, double& out) {
  if (!convertScalar(n, out)) return false;
  return std::isfinite(out);
}

std::string describeRange(double lo, double hi, bool lo_open, bool hi_open) {
  const bool has_lo = lo > -std::numeric_limits<double>::infinity();
  const bool has_hi = hi < std::numeric_limits<double>::infinity();
  std::ostringstream os;
  if (has_lo && has_hi) {
    os << "in " << (lo_open ? '(' : '[') << lo << ", " << hi << (hi_open ? ')' : ']');
  } else if (has_lo) {
    os << (lo_open ? "> " : ">= ") << lo;
  } else if (has_hi) {
    os << (hi_open ? "< " : "<= ") << hi;
  } else {
    os << "finite";
  }
  return os.str();
}

}  // namespace

ConfigError::ConfigError(std::string file, int line, std::string key, std::string what)
    : std::invalid_argument(formatMessage(file, line, key, what)),
      file_(std::move(file)),
      line_(line),
      key_(std::move(key)),
      what_(std::move(what)) {}

YAML::Node loadFile(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw ConfigError(path, 0, "",
                      std::filesystem::exists(path, ec)
                          ? "cannot open the file: not a regular file (a directory?)"
                          : "cannot open the file: no such file");
  }
  std::vector<YAML::Node> docs;
  try {
    docs = YAML::LoadAllFromFile(path);
  } catch (const YAML::BadFile&) {
    throw ConfigError(path, 0, "", "cannot open the file");
  } catch (const YAML::ParserException& e) {
    throw ConfigError(path, e.mark.line + 1, "", "YAML syntax error: " + e.msg);
  } catch (const std::exception& e) {  // e.g. a read error
    throw ConfigError(path, 0, "", std::string("cannot read the file: ") + e.what());
  }
  if (docs.size() > 1) {
    const YAML::Mark m = docs[1].Mark();
    throw ConfigError(path, m.is_null() ? 0 : m.line + 1, "",
                      "expected one YAML document, got " + std::to_string(docs.size()) +
                          " (a second '---' starts one)");
  }
  return docs.empty() ? YAML::Node() : docs.front();
}

void applyOverride(YAML::Node& root, const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw ConfigError("<override>", 0, assignment, "expected an assignment key.path=VALUE");
  }
  const std::vector<std::string> parts = splitPath(assignment.substr(0, eq));
  const std::string key = normalisePath(parts);
  for (const std::string& p : parts) {
    if (p.empty()) throw ConfigError("<override>", 0, key, "empty component in the key path");
  }
  YAML::Node value;
  try {
    value = YAML::Load(assignment.substr(eq + 1));
  } catch (const YAML::ParserException& e) {
    throw ConfigError("<override>", 0, key, "the value is not valid YAML: " + e.msg);
  }
  if (!root || root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
  // yaml-cpp nodes are handles: walking with copies and assigning writes into root.
  std::vector<YAML::Node> chain{root};
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    YAML::Node cur = chain.back();
    const std::string& p = parts[i];
    if (cur.IsSequence()) {
      if (!isIndex(p) || std::stoul(p) >= cur.size()) {
        throw ConfigError("<override>", 0, key,
                          "'" + p + "' is not an index of the sequence (size " +
                              std::to_string(cur.size()) + ")");
      }
      chain.push_back(cur[std::stoul(p)]);
    } else if (cur.IsMap() || cur.IsNull() || !cur.IsDefined()) {
      YAML::Node next = cur[p];
      if (!next.IsDefined() || next.IsNull()) {
        cur[p] = YAML::Node(YAML::NodeType::Map);
        next = cur[p];
      }
      chain.push_back(next);
    } else {
      throw ConfigError("<override>", 0, key, "'" + p + "' is a scalar, not a map");
    }
  }
  YAML::Node last = chain.back();
  const std::string& p = parts.back();
  if (last.IsSequence()) {
    if (!isIndex(p) || std::stoul(p) >= last.size()) {
      throw ConfigError("<override>", 0, key, "'" + p + "' is not an index of the sequence");
    }
    last[std::stoul(p)] = value;
  } else if (last.IsMap() || last.IsNull()) {
    last[p] = value;
  } else {
    throw ConfigError("<override>", 0, key, "the parent is a scalar, not a map");
  }
}

MapReader::MapReader(YAML::Node node, std::shared_ptr<const Source> source, std::string path)
    : node_(std::move(node)),
      source_(std::move(source)),
      path_(std::move(path)),
      read_(std::make_shared<std::set<std::string>>()) {
  if (!node_.IsMap()) {
    throw ConfigError(source_->file, lineOf(node_, path_), path_,
                      "expected a map, got " + scalarText(node_));
  }
  // yaml-cpp keeps both entries of a repeated key and n[key] finds the first: refuse it, or a
  // later "period: -1" would be silently ignored.
  std::map<std::string, int> first_line;
  for (auto it = node_.begin(); it != node_.end(); ++it) {
    if (!it->first.IsScalar()) continue;  // finish() reports it
    const std::string k = it->first.Scalar();
    const int line = lineOf(it->first, childPath(k));
    const auto [at, inserted] = first_line.emplace(k, line);
    if (!inserted) {
      throw ConfigError(source_->file, line, childPath(k),
                        "duplicate key (first on line " + std::to_string(at->second) + ")");
    }
  }
}

std::string MapReader::childPath(const std::string& key) const {
  return path_.empty() ? key : path_ + "." + key;
}

int MapReader::lineOf(const YAML::Node& n, const std::string& path) const {
  if (overridden(*source_, path)) return 0;
  const YAML::Mark m = n.Mark();
  return m.is_null() ? 0 : m.line + 1;
}

int MapReader::line() const { return lineOf(node_, path_); }

bool MapReader::has(const std::string& key) const {
  read_->insert(key);
  const YAML::Node& n = node_;
  return static_cast<bool>(n[key]) && !n[key].IsNull();
}

YAML::Node MapReader::value(const std::string& key) const {
  const YAML::Node& n = node_;
  const YAML::Node v = n[key];
  if (!v || v.IsNull()) throw error(key, "missing required key");
  read_->insert(key);
  return v;
}

ConfigError MapReader::error(const std::string& key, const std::string& what) const {
  const std::string p = childPath(key);
  const YAML::Node& n = node_;
  int line = 0;
  if (overridden(*source_, p)) {
    return ConfigError(source_->file + " (set by an override)", 0, p, what);
  }
  if (n[key] && !n[key].IsNull()) {
    line = lineOf(n[key], p);
  } else {
    line = this->line();
  }
  return ConfigError(source_->file, line, p, what);
}

template <>
double MapReader::required<double>(const std::string& key) const {
  const YAML::Node v = value(key);
  double out = 0.0;
  if (!convertDouble(v, out)) throw error(key, "expected a number, got " + scalarText(v));
  return out;
}

template <>
int MapReader::required<int>(const std::string& key) const {
  const YAML::Node v = value(key);
  int out = 0;
  if (!convertScalar(v, out)) throw error(key, "expected an integer, got " + scalarText(v));
  return out;
}

template <>
std::uint64_t MapReader::required<std::uint64_t>(const std::string& key) const {
  const YAML::Node v = value(key);
  std::uint64_t out = 0;
  if (!convertScalar(v, out) || v.Scalar().find('-') != std::string::npos) {
    throw error(key, "expected a non-negative integer, got " + scalarText(v));
  }
  return out;
}

template <>
bool MapReader::required<bool>(const std::string& key) const {
  const YAML::Node v = value(key);
  bool out = false;
  if (!convertScalar(v, out)) throw error(key, "expected true or false, got " + scalarText(v));
  return out;
}

template <>
std::string MapReader::required<std::string>(const std::string& key) const {
  const YAML::Node v = value(key);
  if (!v.IsScalar()) throw error(key, "expected a string, got " + scalarText(v));
  return v.Scalar();
}

template <>
std::vector<double> MapReader::required<std::vector<double>>(const std::string& key) const {
  const YAML::Node v = value(key);
  if (!v.IsSequence()) throw error(key, "expected a sequence of numbers, got " + scalarText(v));
  std::vector<double> out(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!convertDouble(v[i], out[i])) {
      throw error(key, "expected a sequence of numbers, element " + std::to_string(i) + " is " +
                           scalarText(v[i]));
    }
  }
  return out;
}

template <>
Vec3 MapReader::required<Vec3>(const std::string& key) const {
  const YAML::Node v = value(key);
  Vec3 out;
  bool ok = v.IsSequence() && v.size() == 3;
  for (int i = 0; ok && i < 3; ++i) ok = convertDouble(v[i], out(i));
  if (!ok) throw error(key, "expected a sequence of 3 numbers [x, y, z], got " + scalarText(v));
  return out;
}

template <>
std::array<int, 3> MapReader::required<std::array<int, 3>>(const std::string& key) const {
  const YAML::Node v = value(key);
  std::array<int, 3> out{};
  bool ok = v.IsSequence() && v.size() == 3;
  for (std::size_t i = 0; ok && i < 3; ++i) ok = convertScalar(v[i], out[i]);
  if (!ok) throw error(key, "expected a sequence of 3 integers, got " + scalarText(v));
  return out;
}

double MapReader::number(const std::string& key, double lo, double hi, bool lo_open,
                         bool hi_open) const {
  const double x = required<double>(key);
  const bool ok = (lo_open ? x > lo : x >= lo) && (hi_open ? x < hi : x <= hi);
  if (!ok) {
    std::ostringstream os;
    os << "expected a number " << describeRange(lo, hi, lo_open, hi_open) << ", got " << x;
    throw error(key, os.str());
  }
  return x;
}

double MapReader::number(const std::string& key, double fallback, double lo, double hi,
                         bool lo_open, bool hi_open) const {
  return has(key) ? number(key, lo, hi, lo_open, hi_open) : fallback;
}

int MapReader::integer(const std::string& key, int lo, int hi) const {
  const int x = required<int>(key);
  if (x < lo || x > hi) {
    throw error(key, "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                         "], got " + std::to_string(x));
  }
  return x;
}

int MapReader::integer(const std::string& key, int fallback, int lo, int hi) const {
  return has(key) ? integer(key, lo, hi) : fallback;
}

std::string MapReader::choice(const std::string& key,
                              const std::vector<std::string>& choices) const {
  const std::string s = required<std::string>(key);
  if (std::find(choices.begin(), choices.end(), s) == choices.end()) {
    std::string list;
    for (const std::string& c : choices) list += (list.empty() ? "" : ", ") + c;
    throw error(key, "expected one of " + list + ", got '" + s + "'");
  }
  return s;
}

std::string MapReader::choice(const std::string& key, const std::string& fallback,
                              const std::vector<std::string>& choices) const {
  return has(key) ? choice(key, choices) : fallback;
}

MapReader MapReader::map(const std::string& key) const {
  const YAML::Node v = value(key);
  return MapReader(v, source_, childPath(key));
}

std::optional<MapReader> MapReader::optionalMap(const std::string& key) const {
  if (!has(key)) return std::nullopt;
  return map(key);
}

void MapReader::finish() const {
  std::string accepted;
  for (const std::string& k : *read_) accepted += (accepted.empty() ? "" : ", ") + k;
  for (auto it = node_.begin(); it != node_.end(); ++it) {
    if (!it->first.IsScalar()) throw error("", "keys must be plain names, not sequences or maps");
    const std::string k = it->first.Scalar();
    if (read_->count(k) == 0) {
      const std::string p = childPath(k);
      const int line = overridden(*source_, p) ? 0 : lineOf(it->first, p);
      throw ConfigError(
          overridden(*source_, p) ? source_->file + " (set by an override)" : source_->file, line,
          p,
          "unknown key" +
              (accepted.empty() ? std::string() : " (expected one of: " + accepted + ")"));
    }
  }
}

std::vector<MapReader> readMapSequence(const MapReader& parent, const std::string& key) {
  const YAML::Node v = parent.value(key);
  if (!v.IsSequence()) throw parent.error(key, "expected a sequence of maps, got " + scalarText(v));
  std::vector<MapReader> out;
  out.reserve(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) {
    out.emplace_back(v[i], parent.source(), parent.childPath(key) + "[" + std::to_string(i) + "]");
  }
  return out;
}

}  // namespace deformservo::config
