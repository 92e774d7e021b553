#pragma once
// The strict YAML reader behind every loader in sim: each value is read with its path
// ("robots.list[2].pose"), unknown keys are refused, and a failure throws ConfigError
// whose message is one line naming the file, the key, the value and the rule.
#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <initializer_list>
#include <sstream>
#include <string>
#include <vector>

#include "enclose/config/input_checks.hpp"
#include "enclose/config/config_error.hpp"
#include "enclose/config/field_rules.hpp"
#include "enclose/config/scalar_expression.hpp"
#include "enclose/sim/file_readers.hpp"

namespace enclose::sim::detail {

using config::ConfigError;
using config::InitialConditionError;

/// A value as messages show it: short and on one line, whatever the document holds.
inline std::string show(const YAML::Node& n) { return config::yaml_excerpt(n); }

inline std::string num_str(double v) { return config::number_text(v); }

/// A YAML value as one line of YAML text (a scenario value given in a sweep, kept to be
/// written at its key later).
inline std::string flow_text(const YAML::Node& n) {
  YAML::Emitter e;
  e << YAML::Flow << n;
  return e.c_str();
}

/// The shortest decimal text that reads back to the same double (0.2, not
/// 0.20000000000000001; a generated pose or a drawn value loads back exactly); YAML's
/// spellings for the non-finite.
inline std::string shortest_str(double v) {
  if (std::isnan(v)) return ".nan";
  if (std::isinf(v)) return v > 0 ? ".inf" : "-.inf";
  char buf[32];
  const std::to_chars_result r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

/// Reads one YAML document with paths for every message, and rejects unknown keys.
class Reader {
 public:
  explicit Reader(std::string file, const FileReaders* readers = nullptr) : file_(std::move(file)), readers_(readers) {}

  [[noreturn]] void fail(const std::string& key, const std::string& value, const std::string& rule) const {
    throw ConfigError(message(key, value, rule));
  }
  /// The same message, as a failure of the initial layout (Assumption 1).
  [[noreturn]] void fail_initial(const std::string& key, const std::string& value, const std::string& rule) const {
    throw InitialConditionError(message(key, value, rule));
  }
  std::string message(const std::string& key, const std::string& value, const std::string& rule) const {
    // Keys and values come from the file: a quoted key may hold a newline.
    return file_ + ": " + config::printable(key) + (value.empty() ? "" : " = " + config::printable(value)) + ": " +
           rule;
  }

  void require_map(const YAML::Node& n, const std::string& path) const {
    if (!n.IsMap()) fail(path.empty() ? "(top level)" : path, show(n), "must be a mapping of keys");
  }

  void allow_only(const YAML::Node& n, const std::string& path, const std::vector<const char*>& keys) const {
    require_map(n, path);
    for (const auto& kv : n) {
      const std::string k = kv.first.as<std::string>();
      bool ok = false;
      std::string list;
      for (const char* a : keys) {
        ok = ok || k == a;
        list += (list.empty() ? "" : ", ") + std::string(a);
      }
      if (!ok) fail(join(path, k), "", "unknown key (allowed here: " + list + ")");
    }
  }

  /// A value as messages show it (show()); a member, so that the field lists' checks in
  /// the structs' headers (generic lambdas) reach it through the reader.
  static std::string excerpt(const YAML::Node& n) { return show(n); }

  static std::string join(const std::string& path, const std::string& key) {
    return path.empty() ? key : path + "." + key;
  }

  double number(const YAML::Node& n, const std::string& path) const {
    if (!n.IsScalar()) fail(path, show(n), "must be a number");
    double v;
    try {
      v = config::parse_scalar_expression(n.Scalar());
    } catch (const std::invalid_argument&) {
      fail(path, show(n), "must be a number or an expression like pi/9, 2*pi/3, 7 deg");
    }
    if (!std::isfinite(v)) fail(path, show(n), "must be finite");
    return v;
  }

  double number(const YAML::Node& map, const std::string& path, const char* key, double fallback) const {
    const YAML::Node n = map[key];
    return n.IsDefined() ? number(n, join(path, key)) : fallback;
  }

  double required_number(const YAML::Node& map, const std::string& path, const char* key) const {
    const YAML::Node n = map[key];
    if (!n.IsDefined()) fail(join(path, key), "", "missing (required)");
    return number(n, join(path, key));
  }

  std::string text(const YAML::Node& map, const std::string& path, const char* key, const std::string& fallback) const {
    const YAML::Node n = map[key];
    if (!n.IsDefined()) return fallback;
    if (!n.IsScalar()) fail(join(path, key), show(n), "must be a string");
    return n.Scalar();
  }

  bool boolean(const YAML::Node& map, const std::string& path, const char* key, bool fallback) const {
    const YAML::Node n = map[key];
    if (!n.IsDefined()) return fallback;
    bool b;
    if (!n.IsScalar() || !YAML::convert<bool>::decode(n, b)) fail(join(path, key), show(n), "must be true or false");
    return b;
  }

  Eigen::VectorXd vector(const YAML::Node& n, const std::string& path, int size) const {
    if (!n.IsSequence() || static_cast<int>(n.size()) != size)
      fail(path, show(n), "must be a list of " + std::to_string(size) + " numbers");
    Eigen::VectorXd v(size);
    for (int i = 0; i < size; ++i) v[i] = number(n[i], path + "[" + std::to_string(i) + "]");
    return v;
  }

  Eigen::Vector2d vec2(const YAML::Node& map, const std::string& path, const char* key,
                       const Eigen::Vector2d& fallback) const {
    const YAML::Node n = map[key];
    return n.IsDefined() ? Eigen::Vector2d(vector(n, join(path, key), 2)) : fallback;
  }

  const std::string& file() const { return file_; }
  /// The readers of other files the document may name (nullptr: none).
  const FileReaders* readers() const { return readers_; }

 private:
  std::string file_;
  const FileReaders* readers_ = nullptr;
};

/// Loads one YAML document and hands it to build(root, reader); yaml-cpp's exceptions
/// become ConfigError naming the file and the line.
template <typename Build>
auto parse_document(const std::string& text, const std::string& file, Build&& build,
                    const FileReaders* readers = nullptr) {
  // Text that is not UTF-8 is refused here, before it can reach a JSON summary at the
  // end of a run.
  if (const auto bad = config::invalid_utf8_offset(text))
    throw ConfigError(file + ": line " + std::to_string(config::line_at(text, *bad)) + ": not UTF-8 text (byte " +
                      std::to_string(*bad) + ")");
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(file + ": line " + std::to_string(e.mark.line + 1) +
                      ": not valid YAML: " + config::printable(e.msg));
  }
  if (const auto dup = config::find_duplicate_key(root))
    throw ConfigError(file + ": " + dup->path + ": line " + std::to_string(dup->line) +
                      ": key given twice (YAML keys must be unique)");
  const Reader r(file, readers);
  try {
    return build(root, r);
  } catch (const YAML::Exception& e) {
    throw ConfigError(file + ": line " + std::to_string(e.mark.line + 1) + ": " + config::printable(e.msg));
  }
}

/// The whole file; ConfigError "<path>: cannot open the <what> (<reason>)" if unreadable.
inline std::string read_config_file(const std::string& path, const std::string& what) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw ConfigError(path + ": is a folder, not a " + what);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path + ": cannot open the " + what + " (" + std::strerror(errno) + ")");
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

}  // namespace enclose::sim::detail
