#pragma once
/// @file
/// The vocabulary of the self-describing config structs (Drake's Serialize pattern):
/// the rule each number keeps, said in the words its one-line error uses, the names of a
/// choice's values, and a group's written layout. A struct's field list is a template
/// over the archive, `describe(A& a, S& s)`, written beside the struct in the struct's
/// own header; it uses only these words, so that header needs no YAML and no archive.
/// The archives that walk the lists (read and check, write, list keys, flatten) are the
/// simulation core's own (enclose/sim/archive.hpp).

#include <cmath>
#include <initializer_list>
#include <iomanip>
#include <sstream>
#include <string>
#include <utility>

namespace enclose::config {

/// A number as messages show it: six significant digits.
inline std::string number_text(double v) {
  std::ostringstream o;
  o << std::setprecision(6) << v;
  return o.str();
}

/// What a number must satisfy, in the words its one-line message uses.
struct Rule {
  enum class Kind { any, greater, at_least, open_interval, closed_open, closed, whole, nonzero } kind = Kind::any;
  double lo = 0, hi = 0;
  const char* unit = "";     ///< appended to the message: "must be > 0 Hz"
  const char* note = "";     ///< appended after the unit: ", a fraction of a funnel side"
  const char* wording = "";  ///< replaces the whole message where the rule has its own words

  bool holds(double x) const {
    switch (kind) {
      case Kind::any:
        return true;
      case Kind::greater:
        return x > lo;
      case Kind::at_least:
        return x >= lo;
      case Kind::open_interval:
        return x > lo && x < hi;
      case Kind::closed_open:
        return x >= lo && x < hi;
      case Kind::closed:
        return x >= lo && x <= hi;
      case Kind::whole:
        return x == std::floor(x) && x >= lo && x <= hi;
      case Kind::nonzero:
        return x != 0;
    }
    return false;
  }
  std::string text() const {
    if (*wording) return wording;
    const std::string u = *unit ? std::string(" ") + unit : "";
    switch (kind) {
      case Kind::any:
        return "";
      case Kind::greater:
        return "must be > " + number_text(lo) + u + note;
      case Kind::at_least:
        return "must be >= " + number_text(lo) + u + note;
      case Kind::open_interval:
        return "must be in (" + number_text(lo) + ", " + number_text(hi) + ")" + u + note;
      case Kind::closed_open:
        return "must be in [" + number_text(lo) + ", " + number_text(hi) + ")" + u + note;
      case Kind::closed:
        return "must be in [" + number_text(lo) + ", " + number_text(hi) + "]" + u + note;
      case Kind::whole:
        return "must be a whole number from " + number_text(lo) + " to " + number_text(hi) + note;
      case Kind::nonzero:
        return "must be nonzero" + std::string(note);
    }
    return "";
  }
  /// The same rule, its message followed by `why`.
  Rule because(const char* why) const {
    Rule r = *this;
    r.note = why;
    return r;
  }
  /// The same rule, said in the given words.
  Rule worded(const char* words) const {
    Rule r = *this;
    r.wording = words;
    return r;
  }
};
inline Rule any_number() { return {}; }
inline Rule greater_than(double lo, const char* unit = "") { return {Rule::Kind::greater, lo, 0, unit}; }
inline Rule at_least(double lo, const char* unit = "") { return {Rule::Kind::at_least, lo, 0, unit}; }
inline Rule in_open(double lo, double hi, const char* unit = "") { return {Rule::Kind::open_interval, lo, hi, unit}; }
inline Rule in_closed_open(double lo, double hi) { return {Rule::Kind::closed_open, lo, hi}; }
inline Rule in_closed(double lo, double hi) { return {Rule::Kind::closed, lo, hi}; }
inline Rule whole_from(int lo, int hi) { return {Rule::Kind::whole, double(lo), double(hi)}; }
inline Rule nonzero() { return {Rule::Kind::nonzero}; }
/// A colour channel: each of r, g, b.
inline Rule channel() { return in_closed(0, 1).worded("each channel must be in [0, 1]"); }

template <class E>
using Names = std::initializer_list<std::pair<const char*, E>>;

template <class E>
std::string choice_rule(Names<E> names) {
  std::string list;
  std::size_t k = 0;
  for (const auto& [name, value] : names) {
    (void)value;
    list += (k == 0 ? "" : (k + 1 == names.size() ? " or " : ", ")) + std::string(name);
    ++k;
  }
  return "must be " + list;
}

/// How WriteArchive lays a group out: one `key: {a: 1, b: 2}` line, or a block.
enum class Style { flow, block };

}  // namespace enclose::config
