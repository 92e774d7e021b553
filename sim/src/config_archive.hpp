#pragma once
// Config structs that describe themselves (Drake's Serialize(Archive*) pattern): one
// describe(Archive&, Struct&) per struct lists its fields once, with the rule each value
// keeps, and every archive walks that list: ReadArchive parses and validates (the
// allowed keys are the listed ones), WriteArchive emits, FlattenArchive lists every field
// as path = value (the round-trip test compares models with it). A field added to
// describe() is parsed, checked, written and compared; one left out is none of these.

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdint>
#include <functional>
#include <initializer_list>
#include <string>
#include <utility>
#include <vector>

#include "enclose/render/renderer_options.hpp"
#include "enclose/sim/model.hpp"
#include "yaml_reader.hpp"

namespace enclose::sim::detail {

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
        return "must be > " + num_str(lo) + u + note;
      case Kind::at_least:
        return "must be >= " + num_str(lo) + u + note;
      case Kind::open_interval:
        return "must be in (" + num_str(lo) + ", " + num_str(hi) + ")" + u + note;
      case Kind::closed_open:
        return "must be in [" + num_str(lo) + ", " + num_str(hi) + ")" + u + note;
      case Kind::closed:
        return "must be in [" + num_str(lo) + ", " + num_str(hi) + "]" + u + note;
      case Kind::whole:
        return "must be a whole number from " + num_str(lo) + " to " + num_str(hi) + note;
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

/// A step of validation that needs more than one field (a cross-field rule, a default
/// derived from another section); ReadArchive runs it where describe() lists it, with the
/// group's map and path; the other archives skip it.
using Check = std::function<void(const Reader&, const YAML::Node& map, const std::string& path)>;

// Every archive answers the same calls, so one describe() serves them all:
//   number(key, double&, Rule)        optional_number(key, double&, Rule)  (NaN/inf: unset)
//   whole(key, int&, lo, hi, words)   count(key, uint64&)   flag(key, bool&)
//   text(key, string&)                optional_text(key, string&)  (empty: unset)
//   choice(key, E&, names, words)     vec(key, Eigen vector&, Rule for each element)
//   group(key, fields, Style)         variant(key, E&, names, fields(archive, E), words)
//   list(key, vector<T>&, what, element(archive, T&, i, n), first(i, n) -> T, Style)
//   points(key, vector<Vector2d>&, min, words)    ids(key, vector<int>&, lo, hi, words, what)
//   refuse(key, why)     a key that does not apply here (read: an error naming why)
//   input_only(key)      a key read by the loader's own code and never written back
//   required(key, words) read: an error when the key is missing
//   input_group(key, fields)  read like group, never written (robots.defaults)
//   check(Check)         read: a validation step in the order listed
//   note(text)           write: a comment

/// Parses a YAML mapping into a struct, validating each field against its rule; only the
/// keys describe() lists are allowed. A key left out keeps the struct's value (a default).
class ReadArchive {
 public:
  ReadArchive(const Reader& r, const YAML::Node& map, std::string path) : r_(r), map_(map), path_(std::move(path)) {}

  /// Reads `describe`'s fields of `map` (when defined) into the struct it captures.
  template <class Describe>
  static void read(const Reader& r, const YAML::Node& map, const std::string& path, Describe&& describe) {
    if (!map.IsDefined()) return;
    r.allow_only(map, path, keys_of(map, describe));
    ReadArchive a(r, map, path);
    describe(a);
  }

  void number(const char* key, double& v, Rule rule = {}) {
    const YAML::Node n = map_[key];
    if (!n.IsDefined()) return;
    v = r_.number(n, at(key));
    if (!rule.holds(v)) r_.fail(at(key), num_str(v), rule.text());
  }
  void optional_number(const char* key, double& v, Rule rule = {}) { number(key, v, rule); }
  void whole(const char* key, int& v, int lo, int hi, const char* words = "") {
    const YAML::Node n = map_[key];
    if (!n.IsDefined()) return;
    const double x = r_.number(n, at(key));
    const Rule rule = whole_from(lo, hi).worded(words);
    if (!rule.holds(x)) r_.fail(at(key), show(n), rule.text());
    v = static_cast<int>(x);
  }
  void count(const char* key, std::uint64_t& v) {
    const YAML::Node n = map_[key];
    if (!n.IsDefined()) return;
    long long x;
    if (!n.IsScalar() || !YAML::convert<long long>::decode(n, x) || x < 0)
      r_.fail(at(key), show(n), "must be a non-negative integer");
    v = static_cast<std::uint64_t>(x);
  }
  void flag(const char* key, bool& v) { v = r_.boolean(map_, path_, key, v); }
  void text(const char* key, std::string& v) { v = r_.text(map_, path_, key, v); }
  void optional_text(const char* key, std::string& v) { text(key, v); }
  template <class E>
  void choice(const char* key, E& v, Names<E> names, const char* words = "") {
    const YAML::Node n = map_[key];
    if (!n.IsDefined()) return;
    const std::string text = r_.text(map_, path_, key, "");
    for (const auto& [name, value] : names)
      if (text == name) {
        v = value;
        return;
      }
    r_.fail(at(key), "'" + text + "'", *words ? std::string(words) : choice_rule(names));
  }
  template <int N>
  void vec(const char* key, Eigen::Matrix<double, N, 1>& v, Rule each = {}) {
    const YAML::Node n = map_[key];
    if (!n.IsDefined()) return;
    const Eigen::VectorXd x = r_.vector(n, at(key), N);
    for (int k = 0; k < N; ++k)
      if (!each.holds(x[k])) r_.fail(at(key), show(n), each.text());
    v = x;
  }
  template <class Fields>
  void group(const char* key, Fields&& fields, Style = Style::flow) {
    read(r_, map_[key], at(key), fields);
  }
  template <class Fields>
  void input_group(const char* key, Fields&& fields) {
    group(key, fields);
  }
  template <class E, class Fields>
  void variant(const char* key, E& v, Names<E> names, Fields&& fields, const char* words = "") {
    choice(key, v, names, words);
    fields(*this, v);
  }
  template <class T, class Element, class First>
  void list(const char* key, std::vector<T>& v, const char* what, Element&& element, First&& first,
            Style = Style::block) {
    const YAML::Node n = map_[key];
    if (!n.IsDefined()) return;
    if (!n.IsSequence()) r_.fail(at(key), show(n), what);
    const int count = static_cast<int>(n.size());
    v.clear();
    for (int i = 0; i < count; ++i) {
      T item = first(i, count);
      read(r_, n[i], at(key) + "[" + std::to_string(i) + "]", [&](auto& a) { element(a, item, i, count); });
      v.push_back(std::move(item));
    }
  }
  void points(const char* key, std::vector<Eigen::Vector2d>& v, std::size_t min, const char* words) {
    const YAML::Node n = map_[key];
    if (!n.IsDefined()) return;
    if (!n.IsSequence() || n.size() < min) r_.fail(at(key), show(n), words);
    v.clear();
    for (std::size_t i = 0; i < n.size(); ++i)
      v.emplace_back(r_.vector(n[i], at(key) + "[" + std::to_string(i) + "]", 2));
  }
  void ids(const char* key, std::vector<int>& v, int lo, int hi, const char* words, const char* what) {
    const YAML::Node n = map_[key];
    if (!n.IsDefined()) return;
    if (!n.IsSequence()) r_.fail(at(key), show(n), what);
    v.clear();
    for (std::size_t i = 0; i < n.size(); ++i) {
      const std::string p = at(key) + "[" + std::to_string(i) + "]";
      const double id = r_.number(n[i], p);
      if (!whole_from(lo, hi).holds(id)) r_.fail(p, show(n[i]), words);
      v.push_back(static_cast<int>(id));
    }
  }
  void refuse(const char* key, const std::string& why) {
    if (map_[key].IsDefined()) r_.fail(at(key), "", why);
  }
  void input_only(const char*) {}
  void required(const char* key, const std::string& words) {
    if (!map_[key].IsDefined()) r_.fail(at(key), "", words);
  }
  void check(const Check& c) { c(r_, map_, path_); }
  void note(const std::string&) {}

 private:
  template <class Describe>
  static std::vector<const char*> keys_of(const YAML::Node& map, Describe& describe);
  std::string at(const char* key) const { return Reader::join(path_, key); }
  const Reader& r_;
  YAML::Node map_;
  std::string path_;
};

/// Collects the keys a describe() lists (ReadArchive's allowed keys), touching no value.
/// A variant's keys are those of the alternative the map names (all of them when it names
/// none, so that the bad name is the error reported).
class KeyArchive {
 public:
  explicit KeyArchive(const YAML::Node* map = nullptr) : map_(map) {}
  std::vector<const char*> keys;
  template <class... Rest>
  void number(const char* key, Rest&&...) {
    add(key);
  }
  template <class... Rest>
  void optional_number(const char* key, Rest&&...) {
    add(key);
  }
  template <class... Rest>
  void whole(const char* key, Rest&&...) {
    add(key);
  }
  void count(const char* key, std::uint64_t&) { add(key); }
  void flag(const char* key, bool&) { add(key); }
  void text(const char* key, std::string&) { add(key); }
  void optional_text(const char* key, std::string&) { add(key); }
  template <class E, class... Rest>
  void choice(const char* key, E&, Names<E>, Rest&&...) {
    add(key);
  }
  template <class V, class... Rest>
  void vec(const char* key, V&, Rest&&...) {
    add(key);
  }
  template <class Fields>
  void group(const char* key, Fields&&, Style = Style::flow) {
    add(key);
  }
  template <class Fields>
  void input_group(const char* key, Fields&&) {
    add(key);
  }
  template <class E, class Fields>
  void variant(const char* key, E&, Names<E> names, Fields&& fields, const char* = "") {
    add(key);
    const YAML::Node n = map_ ? (*map_)[key] : YAML::Node();
    for (const auto& [name, value] : names)
      if (n.IsDefined() && n.IsScalar() && n.Scalar() == name) {
        fields(*this, value);
        return;
      }
    for (const auto& [name, value] : names) fields(*this, value);
  }
  template <class... Rest>
  void list(const char* key, Rest&&...) {
    add(key);
  }
  template <class... Rest>
  void points(const char* key, Rest&&...) {
    add(key);
  }
  template <class... Rest>
  void ids(const char* key, Rest&&...) {
    add(key);
  }
  void refuse(const char* key, const std::string&) { add(key); }
  void input_only(const char* key) { add(key); }
  void required(const char*, const std::string&) {}
  void check(const Check&) {}
  void note(const std::string&) {}

 private:
  void add(const char* key) {
    for (const char* k : keys)
      if (std::string(k) == key) return;
    keys.push_back(key);
  }
  const YAML::Node* map_;
};

template <class Describe>
std::vector<const char*> ReadArchive::keys_of(const YAML::Node& map, Describe& describe) {
  KeyArchive k(&map);
  describe(k);
  return k.keys;
}

/// Emits a struct's fields as YAML (numbers shortest round-trip).
template <class Emitter>
class WriteArchive {
 public:
  explicit WriteArchive(Emitter& e) : e_(e) {}
  void number(const char* key, double& v, Rule = {}) { e_ << YAML::Key << key << YAML::Value << v; }
  void optional_number(const char* key, double& v, Rule = {}) {
    if (std::isfinite(v)) number(key, v);
  }
  void whole(const char* key, int& v, int, int, const char* = "") { e_ << YAML::Key << key << YAML::Value << v; }
  void count(const char* key, std::uint64_t& v) { e_ << YAML::Key << key << YAML::Value << v; }
  void flag(const char* key, bool& v) { e_ << YAML::Key << key << YAML::Value << (v ? "true" : "false"); }
  void text(const char* key, std::string& v) { e_ << YAML::Key << key << YAML::Value << v; }
  void optional_text(const char* key, std::string& v) {
    if (!v.empty()) text(key, v);
  }
  template <class E>
  void choice(const char* key, E& v, Names<E> names, const char* = "") {
    for (const auto& [name, value] : names)
      if (v == value) {
        e_ << YAML::Key << key << YAML::Value << name;
        return;
      }
  }
  template <int N>
  void vec(const char* key, Eigen::Matrix<double, N, 1>& v, Rule = {}) {
    e_ << YAML::Key << key << YAML::Value;
    seq(v);
  }
  template <class Fields>
  void group(const char* key, Fields&& fields, Style style = Style::flow) {
    e_ << YAML::Key << key << YAML::Value;
    map(style, [&] { fields(*this); });
  }
  template <class Fields>
  void input_group(const char*, Fields&&) {}
  template <class E, class Fields>
  void variant(const char* key, E& v, Names<E> names, Fields&& fields, const char* = "") {
    choice(key, v, names);
    fields(*this, v);
  }
  template <class T, class Element, class First>
  void list(const char* key, std::vector<T>& v, const char*, Element&& element, First&&, Style style = Style::block) {
    e_ << YAML::Key << key << YAML::Value;
    if (v.empty()) e_ << YAML::Flow;  // `key: []`
    e_ << YAML::BeginSeq;
    const int count = static_cast<int>(v.size());
    for (int i = 0; i < count; ++i) map(style, [&] { element(*this, v[i], i, count); });
    e_ << YAML::EndSeq;
  }
  void points(const char* key, std::vector<Eigen::Vector2d>& v, std::size_t, const char*) {
    e_ << YAML::Key << key << YAML::Value << YAML::BeginSeq;
    for (const Eigen::Vector2d& p : v) seq(p);
    e_ << YAML::EndSeq;
  }
  void ids(const char* key, std::vector<int>& v, int, int, const char*, const char*) {
    e_ << YAML::Key << key << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (int id : v) e_ << id;
    e_ << YAML::EndSeq;
  }
  void refuse(const char*, const std::string&) {}
  void input_only(const char*) {}
  void required(const char*, const std::string&) {}
  void check(const Check&) {}
  void note(const std::string& text) { e_ << YAML::Comment(text); }

 private:
  template <class V>
  void seq(const V& v) {
    e_ << YAML::Flow << YAML::BeginSeq;
    for (Eigen::Index k = 0; k < v.size(); ++k) e_ << double(v[k]);
    e_ << YAML::EndSeq;
  }
  template <class Body>
  void map(Style style, Body&& body) {
    if (style == Style::flow) e_ << YAML::Flow;
    e_ << YAML::BeginMap;
    body();
    e_ << YAML::EndMap;
  }
  Emitter& e_;
};

/// Lists every field as (path, exact text), for comparing two structs field by field.
class FlattenArchive {
 public:
  explicit FlattenArchive(std::vector<std::pair<std::string, std::string>>& out, std::string path)
      : out_(out), path_(std::move(path)) {}
  void number(const char* key, double& v, Rule = {}) { add(key, shortest_str(v)); }
  void optional_number(const char* key, double& v, Rule = {}) {
    add(key, std::isfinite(v) ? shortest_str(v) : "(unset)");
  }
  void whole(const char* key, int& v, int, int, const char* = "") { add(key, std::to_string(v)); }
  void count(const char* key, std::uint64_t& v) { add(key, std::to_string(v)); }
  void flag(const char* key, bool& v) { add(key, v ? "true" : "false"); }
  void text(const char* key, std::string& v) { add(key, v); }
  void optional_text(const char* key, std::string& v) { add(key, v); }
  template <class E>
  void choice(const char* key, E& v, Names<E> names, const char* = "") {
    std::string text = "(unnamed value " + std::to_string(static_cast<int>(v)) + ")";
    for (const auto& [name, value] : names)
      if (v == value) {
        text = name;
        break;
      }
    add(key, text);
  }
  template <int N>
  void vec(const char* key, Eigen::Matrix<double, N, 1>& v, Rule = {}) {
    for (int k = 0; k < N; ++k) add(std::string(key) + "[" + std::to_string(k) + "]", shortest_str(v[k]));
  }
  template <class Fields>
  void group(const char* key, Fields&& fields, Style = Style::flow) {
    FlattenArchive inner(out_, Reader::join(path_, key));
    fields(inner);
  }
  template <class Fields>
  void input_group(const char*, Fields&&) {}
  template <class E, class Fields>
  void variant(const char* key, E& v, Names<E> names, Fields&& fields, const char* = "") {
    choice(key, v, names);
    fields(*this, v);
  }
  template <class T, class Element, class First>
  void list(const char* key, std::vector<T>& v, const char*, Element&& element, First&&, Style = Style::block) {
    const int count = static_cast<int>(v.size());
    for (int i = 0; i < count; ++i) {
      FlattenArchive inner(out_, Reader::join(path_, key) + "[" + std::to_string(i) + "]");
      element(inner, v[i], i, count);
    }
  }
  void points(const char* key, std::vector<Eigen::Vector2d>& v, std::size_t, const char*) {
    for (std::size_t i = 0; i < v.size(); ++i)
      for (int k = 0; k < 2; ++k)
        add(std::string(key) + "[" + std::to_string(i) + "][" + std::to_string(k) + "]", shortest_str(v[i][k]));
  }
  void ids(const char* key, std::vector<int>& v, int, int, const char*, const char*) {
    for (std::size_t i = 0; i < v.size(); ++i)
      add(std::string(key) + "[" + std::to_string(i) + "]", std::to_string(v[i]));
  }
  void refuse(const char*, const std::string&) {}
  void input_only(const char*) {}
  void required(const char*, const std::string&) {}
  void check(const Check&) {}
  void note(const std::string&) {}

 private:
  void add(const std::string& key, std::string value) { out_.emplace_back(Reader::join(path_, key), std::move(value)); }
  std::vector<std::pair<std::string, std::string>>& out_;
  std::string path_;
};

// ---- The field lists. ----

template <class A>
void describe(A& a, IntegratorSpec& s) {
  a.choice("mode", s.mode, Names<TimeMode>{{"continuous", TimeMode::continuous}, {"sampled", TimeMode::sampled}});
  a.number("rtol", s.rtol, in_open(0, 1));
  a.number("atol", s.atol, greater_than(0));
  a.number("max_step", s.max_step, greater_than(0, "s"));
  // Beyond any camera's or logger's rate; unbounded, a sampled run of 1e12 Hz took a step
  // per picosecond and never ended (the fault corpus's control_rate-2).
  a.number("control_rate", s.control_rate, in_open(0, 1e5, "Hz"));
  a.number("output_rate", s.output_rate, in_open(0, 1e5, "Hz"));
  a.whole("prediction_substeps", s.prediction_substeps, 1, 1000);
  a.whole("heading_substeps", s.heading_substeps, 1, 1000);
}

template <class A>
void describe(A& a, MeasurementNoise& n) {
  a.number("phi_std", n.phi_std, at_least(0));
  a.number("beta_std", n.beta_std, at_least(0));
  a.number("rho_std", n.rho_std, at_least(0));
}

template <class A>
void describe(A& a, control::Gains& g) {
  a.number("k1", g.k1);
  a.number("k2", g.k2);
  a.number("k3", g.k3);
  a.number("gamma", g.gamma);
  a.number("sigma", g.sigma);
}

template <class A>
void describe(A& a, Bounds& b) {
  a.number("min", b.min);
  a.number("desired", b.desired);
  a.number("max", b.max);
}

template <class A>
void describe(A& a, FunnelSpec& f) {
  a.number("final", f.final);
  a.number("rate", f.rate);
  a.optional_number("initial_upper", f.initial_upper);
  a.optional_number("initial_lower", f.initial_lower);
}

/// The camera loop's fields of `measurement:` (source: vision); faults are a list, read
/// on their own.
template <class A>
void describe(A& a, VisionLoopSpec& v) {
  a.choice("edge_method", v.edge_method,
           Names<perception::EdgeMethod>{{"canny", perception::EdgeMethod::canny},
                                         {"gradient", perception::EdgeMethod::gradient},
                                         {"area", perception::EdgeMethod::area},
                                         {"model", perception::EdgeMethod::model}});
  a.choice("render", v.render_regions, Names<bool>{{"regions", true}, {"full", false}});
  a.choice("perception", v.geometric_perception, Names<bool>{{"images", false}, {"geometry", true}});
  a.whole("tag_interval", v.tag_interval, 1, 10000);
  a.whole("hold_frames", v.hold_frames, 0, 100000);
  a.number("outlier", v.outlier_rad, greater_than(0, "rad"));
  a.group("pan", [&](auto& p) {
    p.number("gain", v.pan_gain, greater_than(0, "1/s"));
    p.number("max_rate", v.pan_max_rate, greater_than(0, "rad/s"));
    p.number("max_angle", v.pan_max_angle, greater_than(0, "rad"));
  });
  a.group("encoder_noise", [&](auto& n) {
    n.number("pan", v.pan_noise, at_least(0, "rad"));
    n.number("heading", v.heading_noise, at_least(0, "rad"));
  });
  a.group("link", [&](auto& l) {
    l.number("latency", v.link_latency, at_least(0, "s"));
    l.number("loss", v.link_loss, in_closed_open(0, 1));
    l.number("timeout", v.link_timeout, any_number());
    l.choice("compensate", v.link_compensate, Names<bool>{{"true", true}, {"false", false}});
  });
}

template <class A>
void describe(A& a, VisionFault& f) {
  a.choice("kind", f.kind,
           Names<VisionFault::Kind>{{"blind", VisionFault::Kind::blind},
                                    {"wrong_detection", VisionFault::Kind::wrong_detection},
                                    {"link_down", VisionFault::Kind::link_down},
                                    {"renderer_error", VisionFault::Kind::renderer_error}});
  a.number("from", f.from);
  a.number("to", f.to);
  a.number("phi_offset", f.phi_offset);
}

template <class A>
void describe(A& a, render::Degradations& g) {
  a.number("gaussian_noise", g.gaussian_noise);
  a.number("shot_noise_full_well", g.shot_noise_full_well);
  a.number("defocus_px", g.defocus_px);
  a.number("motion_blur_px", g.motion_blur_px);
  a.number("motion_blur_angle", g.motion_blur_angle);
  a.number("exposure", g.exposure);
  a.number("gamma", g.gamma);
  a.choice("encoding", g.srgb, Names<bool>{{"linear", false}, {"srgb", true}});
  a.number("vignetting", g.vignetting);
  a.whole("jpeg_quality", g.jpeg_quality, 0, 100);
}

// ---- camera: and scene: (scenario files and image-set specs) ----

template <class A>
void describe(A& a, render::TagRing& t) {
  a.ids("ids", t.ids, 0, 586, "tag36h11 ids are integers 0..586", "must be a list of tag36h11 ids");
  a.number("size", t.size, greater_than(0));
  a.number("center_height", t.center_height, greater_than(0));
  a.number("phase", t.phase);
  a.ids("quarter_turns", t.quarter_turns, 0, 3, "quarter turns are integers 0..3",
        "must be a list of quarter turns, one per tag");
}

template <class A>
void describe(A& a, render::TargetAppearance& t) {
  a.number("height", t.height, greater_than(0));
  a.vec("color", t.color, channel());
  a.vec("top_color", t.top_color, channel());
  a.group("tags", [&](auto& g) { describe(g, t.tags); });
  a.number("gloss", t.gloss, in_closed(0, 1));
  a.number("fresnel_f0", t.fresnel_f0, in_closed(0, 1));
}

template <class A>
void describe(A& a, render::RobotAppearance& r) {
  a.number("radius", r.radius, greater_than(0));
  a.number("height", r.height, greater_than(0));
  a.vec("color", r.color, channel());
  a.vec("top_color", r.top_color, channel());
  a.whole("first_tag_id", r.first_tag_id, 0, 586);
  a.whole("tags_per_robot", r.tags_per_robot, 0, 32);
  a.number("tag_size", r.tag_size, greater_than(0));
  a.number("tag_center_height", r.tag_center_height, greater_than(0));
}

template <class A>
void describe(A& a, render::Lighting& l) {
  a.vec("sun_direction", l.sun_direction_W);
  a.check([&](const Reader& r, const YAML::Node& map, const std::string& path) {
    if (!(l.sun_direction_W.norm() > 0))
      r.fail(Reader::join(path, "sun_direction"), show(map["sun_direction"]), "must be a non-zero direction");
  });
  a.number("sun", l.sun, at_least(0));
  a.number("ambient", l.ambient, at_least(0));
  a.vec("background", l.background, channel());
  a.flag("shadows", l.shadows);
  a.number("sun_angular_radius", l.sun_angular_radius, in_closed(0, 0.2));
}

template <class A>
void describe(A& a, render::Ground& g) {
  a.flag("visible", g.visible);
  a.number("tile_size", g.tile_size, greater_than(0));
  a.vec("color_a", g.color_a, channel());
  a.vec("color_b", g.color_b, channel());
}

template <class A>
void describe(A& a, render::Box& b) {
  a.required("center", "missing (required)");
  a.vec("center", b.center_W);
  a.vec("size", b.size, greater_than(0).worded("every extent must be > 0 m"));
  a.check([&](const Reader& r, const YAML::Node& map, const std::string& path) {
    if (b.center_W.z() - 0.5 * b.size.z() < -1e-9)
      r.fail(Reader::join(path, "center"), show(map["center"]),
             "the box's bottom (z - size.z / 2) must be >= 0: boxes stand on or above the ground");
  });
  a.number("yaw", b.yaw);
  a.vec("color", b.color, channel());
}

/// `scene:`: what the cameras see besides the geometry the model fixes.
template <class A>
void describe_scene(A& a, VisionSpec& v) {
  a.group(
      "target", [&](auto& t) { describe(t, v.target); }, Style::block);
  a.group(
      "robots", [&](auto& r) { describe(r, v.robot); }, Style::block);
  a.group(
      "lighting", [&](auto& l) { describe(l, v.lighting); }, Style::block);
  a.group(
      "ground", [&](auto& g) { describe(g, v.ground); }, Style::block);
  a.list(
      "clutter", v.clutter, "must be a list of boxes", [](auto& b, render::Box& box, int, int) { describe(b, box); },
      [](int, int) { return render::Box{}; }, Style::flow);
  a.group(
      "degradations",
      [&](auto& d) {
        describe(d, v.degradations);
        d.check([&](const Reader& r, const YAML::Node&, const std::string&) {
          try {
            render::validate(v.degradations);
          } catch (const std::invalid_argument& e) {
            throw ConfigError(r.file() + ": scene." + e.what());  // e.what() names the field, value and rule
          }
        });
      },
      Style::block);
}

/// Fills the camera's intrinsics from whichever spelling `cam` uses: a calibration file
/// (a relative path is resolved against the config file's folder), hfov, or fx/fy/cx/cy
/// with their defaults (vision_config.cpp).
void read_intrinsics(const Reader& r, const YAML::Node& cam, VisionSpec& v);
/// The camera model's own rules and the renderer's (a distortion that folds the image),
/// at load rather than at the first frame of a run.
void check_camera_model(const Reader& r, const VisionSpec& v);

/// `camera:` as the resolved config writes it: explicit intrinsics, whatever the file
/// said (hfov, a calibration file: read by read_camera, which fills the intrinsics first,
/// and never written back, since a calibration path would not travel with the config).
template <class A>
void describe_camera(A& a, VisionSpec& v) {
  perception::Intrinsics& k = v.mount.model.intrinsics;
  perception::Distortion& d = v.mount.model.distortion;
  a.input_only("calibration");
  a.input_only("hfov");
  a.check([&](const Reader& r, const YAML::Node& cam, const std::string&) { read_intrinsics(r, cam, v); });
  a.whole("width", k.width, 1, 8192);
  a.whole("height", k.height, 1, 8192);
  a.number("fx", k.fx, greater_than(0));
  a.number("fy", k.fy, greater_than(0));
  a.number("cx", k.cx);
  a.number("cy", k.cy);
  // The lens model first: it says how many coefficients `distortion` holds (5, 8 or 4).
  a.choice("distortion_model", d.model,
           Names<perception::DistortionModel>{{"plumb_bob", perception::DistortionModel::plumb_bob},
                                              {"rational_polynomial", perception::DistortionModel::rational_polynomial},
                                              {"equidistant", perception::DistortionModel::equidistant}});
  if (d.model == perception::DistortionModel::rational_polynomial) {
    Eigen::Matrix<double, 8, 1> c;
    c << d.k1, d.k2, d.p1, d.p2, d.k3, d.k4, d.k5, d.k6;
    a.vec("distortion", c);
    d = {c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], d.model};
  } else if (d.model == perception::DistortionModel::equidistant) {
    Eigen::Matrix<double, 4, 1> c(d.k1, d.k2, d.k3, d.k4);
    a.vec("distortion", c);
    d = {c[0], c[1], 0, 0, c[2], c[3], 0, 0, d.model};
  } else {
    Eigen::Matrix<double, 5, 1> c(d.k1, d.k2, d.p1, d.p2, d.k3);
    a.vec("distortion", c);
    d = {c[0], c[1], c[2], c[3], c[4], 0, 0, 0, d.model};
  }
  a.number("mount_height", v.mount.height, greater_than(0));
  a.number("tilt", v.mount.tilt, in_open(-M_PI / 2, M_PI / 2).worded("must be within (-90, 90) deg"));
  a.number("near", v.mount.near_m, greater_than(0));
  a.number("far", v.mount.far_m);
  a.check([&](const Reader& r, const YAML::Node&, const std::string& path) {
    if (!(v.mount.far_m > v.mount.near_m))
      r.fail(Reader::join(path, "far"), num_str(v.mount.far_m), "must be greater than camera.near");
  });
  a.choice("antialiasing", v.renderer.antialiasing,
           Names<render::Antialiasing>{{"none", render::Antialiasing::none},
                                       {"analytic", render::Antialiasing::analytic},
                                       {"msaa4", render::Antialiasing::msaa4}});
  a.choice("backend", v.renderer.backend,
           Names<render::Backend>{{"osmesa", render::Backend::osmesa}, {"egl", render::Backend::egl}});
  a.check([&](const Reader& r, const YAML::Node&, const std::string&) { check_camera_model(r, v); });
}

/// Reads `describe(archive, s)`'s fields of `map` into s.
template <class T>
void read_fields(const Reader& r, const YAML::Node& map, const std::string& path, T& s) {
  ReadArchive::read(r, map, path, [&](auto& a) { describe(a, s); });
}

/// The fields of `s` as (path, value) rows under `path`.
template <class T>
void flatten_fields(std::vector<std::pair<std::string, std::string>>& out, const std::string& path, const T& s) {
  T copy = s;  // archives take mutable references (one field list for reading and writing)
  FlattenArchive a(out, path);
  describe(a, copy);
}

}  // namespace enclose::sim::detail
