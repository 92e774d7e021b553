#include "enclose/config/input_checks.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <set>
#include <utility>
#include <vector>

namespace enclose::config {

std::optional<double> parse_finite_number(std::string_view text) {
  const auto blank = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; };
  while (!text.empty() && blank(text.front())) text.remove_prefix(1);
  while (!text.empty() && blank(text.back())) text.remove_suffix(1);
  if (text.empty()) return std::nullopt;
  const std::string s(text);  // strtod needs a terminator
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size() || errno == ERANGE || !std::isfinite(v)) return std::nullopt;
  return v;
}

std::optional<std::size_t> invalid_utf8_offset(std::string_view text) {
  const auto* p = reinterpret_cast<const unsigned char*>(text.data());
  const std::size_t n = text.size();
  for (std::size_t i = 0; i < n;) {
    const unsigned char c = p[i];
    if (c < 0x80) {
      ++i;
      continue;
    }
    // The length and the range of the second byte follow RFC 3629's table, which
    // rules out overlong forms, surrogates and code points past U+10FFFF.
    std::size_t len = 0;
    unsigned char lo = 0x80, hi = 0xBF;
    if (c >= 0xC2 && c <= 0xDF)
      len = 2;
    else if (c == 0xE0)
      len = 3, lo = 0xA0;
    else if ((c >= 0xE1 && c <= 0xEC) || c == 0xEE || c == 0xEF)
      len = 3;
    else if (c == 0xED)
      len = 3, hi = 0x9F;
    else if (c == 0xF0)
      len = 4, lo = 0x90;
    else if (c >= 0xF1 && c <= 0xF3)
      len = 4;
    else if (c == 0xF4)
      len = 4, hi = 0x8F;
    else
      return i;
    if (i + len > n || p[i + 1] < lo || p[i + 1] > hi) return i;
    for (std::size_t k = 2; k < len; ++k)
      if (p[i + k] < 0x80 || p[i + k] > 0xBF) return i;
    i += len;
  }
  return std::nullopt;
}

int line_at(std::string_view text, std::size_t offset) {
  int line = 1;
  for (std::size_t i = 0; i < offset && i < text.size(); ++i) line += text[i] == '\n';
  return line;
}

std::string printable(std::string_view text) {
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (unsigned char c : text) {
    if (c < 0x20 || c == 0x7f) {
      out += "\\x";
      out += hex[c >> 4];
      out += hex[c & 15];
    } else {
      out += static_cast<char>(c);
    }
  }
  return out;
}

namespace {

/// Appends `node` to `out` until `out` holds `budget` characters; false once cut.
bool excerpt_into(const YAML::Node& node, std::string& out, std::size_t budget) {
  if (out.size() >= budget) return false;
  if (!node.IsDefined() || node.IsNull()) {
    out += "(empty)";
  } else if (node.IsScalar()) {
    out += "'" + printable(node.Scalar()) + "'";
  } else if (node.IsSequence()) {
    out += "[";
    bool first = true;
    for (const YAML::Node& item : node) {
      if (!first) out += ", ";
      first = false;
      if (!excerpt_into(item, out, budget)) return false;
    }
    out += "]";
  } else if (node.IsMap()) {
    out += "{";
    bool first = true;
    for (const auto& kv : node) {
      if (!first) out += ", ";
      first = false;
      if (!excerpt_into(kv.first, out, budget)) return false;
      out += ": ";
      if (!excerpt_into(kv.second, out, budget)) return false;
    }
    out += "}";
  }
  return out.size() < budget;
}

}  // namespace

std::string yaml_excerpt(const YAML::Node& node, std::size_t max_chars) {
  std::string out;
  if (!excerpt_into(node, out, max_chars) || out.size() > max_chars) {
    out.resize(std::min(out.size(), max_chars));
    out += "...";
  }
  return out;
}

std::optional<DuplicateKey> find_duplicate_key(const YAML::Node& root) {
  // An alias is the same node as its anchor, and so has the anchor's mark: collections
  // are visited once per mark, which keeps an alias bomb linear.
  std::set<std::pair<int, int>> visited;
  std::vector<std::pair<YAML::Node, std::string>> stack{{root, ""}};
  while (!stack.empty()) {
    auto [node, path] = stack.back();
    stack.pop_back();
    if (!node.IsMap() && !node.IsSequence()) continue;
    if (!visited.insert({node.Mark().line, node.Mark().column}).second) continue;
    if (node.IsSequence()) {
      int i = 0;
      for (const YAML::Node& item : node) stack.push_back({item, path + "[" + std::to_string(i++) + "]"});
      continue;
    }
    std::set<std::string> keys;
    for (const auto& kv : node) {
      const std::string key = kv.first.IsScalar() ? printable(kv.first.Scalar()) : yaml_excerpt(kv.first);
      const std::string child = path.empty() ? key : path + "." + key;
      if (!keys.insert(key).second) return DuplicateKey{child, kv.first.Mark().line + 1};
      stack.push_back({kv.second, child});
    }
  }
  return std::nullopt;
}

}  // namespace enclose::config
