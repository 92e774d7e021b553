#pragma once
// The archives that walk the config structs' field lists (Drake's Serialize(Archive*)
// pattern): one describe(Archive&, Struct&) per struct, written beside the struct in its
// own header (model.hpp, vision_config.hpp, ...), lists its fields once with the rule each
// value keeps (enclose/config/field_rules.hpp), and every archive walks that list: ReadArchive parses and validates
// (the allowed keys are the listed ones), WriteArchive emits, FlattenArchive lists every field as path = value (the
// round-trip test compares models with it). A field added to describe() is parsed, checked, written and compared; one
// left out is none of these.

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdint>
#include <functional>
#include <initializer_list>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "enclose/config/field_rules.hpp"
#include "enclose/sim/yaml_reader.hpp"

namespace enclose::sim::detail {

// The rules and names the field lists use (enclose/config/field_rules.hpp).
using config::any_number;
using config::at_least;
using config::channel;
using config::choice_rule;
using config::greater_than;
using config::in_closed;
using config::in_closed_open;
using config::in_open;
using config::Names;
using config::nonzero;
using config::Rule;
using config::Style;
using config::whole_from;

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
//   values(key, vector<double>&, Rule each)       one number or a list (a list of one)
//   wholes(key, vector<int>&, lo, hi, words)      words(key, vector<string>&, allowed ({}: any), rule)
//   texts(key, vector<string>&, what)   a non-empty list of YAML values, each kept as its text
//   value(key, element(entry))   one value whose form varies (a count or a list), read by element
//   entries(key, vector<pair<string, T>>&, what, element(entry, T&, name))  a mapping whose
//                        keys are the file's (scenario paths); element reads each value
//                        through the entry: entry.text(string&) (any YAML value, as text),
//                        entry.texts(vector<string>&, what) (a list of them), or
//                        entry.fields(describe) (a mapping of listed keys)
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
  void values(const char* key, std::vector<double>& v, Rule each = {}) {
    each_value(key, v, [&](const YAML::Node& x, const std::string& p) {
      const double d = r_.number(x, p);
      if (!each.holds(d)) r_.fail(p, num_str(d), each.text());
      return d;
    });
  }
  void wholes(const char* key, std::vector<int>& v, int lo, int hi, const char* words) {
    each_value(key, v, [&](const YAML::Node& x, const std::string& p) {
      const double d = r_.number(x, p);
      if (!whole_from(lo, hi).holds(d)) r_.fail(p, num_str(d), words);
      return static_cast<int>(d);
    });
  }
  void words(const char* key, std::vector<std::string>& v, std::initializer_list<const char*> allowed,
             const char* rule) {
    each_value(key, v, [&](const YAML::Node& x, const std::string& p) {
      if (!x.IsScalar()) r_.fail(p, show(x), "must be a name");
      if (allowed.size() == 0) return x.Scalar();  // any text
      for (const char* a : allowed)
        if (x.Scalar() == a) return x.Scalar();
      r_.fail(p, "'" + x.Scalar() + "'", rule);
    });
  }
  void texts(const char* key, std::vector<std::string>& v, const char* what) {
    const YAML::Node n = map_[key];
    if (!n.IsDefined()) return;
    Entry(r_, n, at(key)).texts(v, what);
  }
  template <class Element>
  void value(const char* key, Element&& element) {
    const YAML::Node n = map_[key];
    if (!n.IsDefined()) return;
    Entry e(r_, n, at(key));
    element(e);
  }
  template <class T, class Element>
  void entries(const char* key, std::vector<std::pair<std::string, T>>& v, const char* what, Element&& element) {
    const YAML::Node n = map_[key];
    if (!n.IsDefined()) return;
    if (!n.IsMap()) r_.fail(at(key), show(n), what);
    v.clear();
    for (const auto& kv : n) {
      const std::string name = kv.first.as<std::string>();
      T item{};
      Entry e(r_, kv.second, at(key) + "." + name);
      element(e, item, name);
      v.emplace_back(name, std::move(item));
    }
  }
  /// One value of entries(): the node itself, with its path, read as the element wants.
  class Entry {
   public:
    Entry(const Reader& r, YAML::Node node, std::string path) : r_(r), node_(std::move(node)), path_(std::move(path)) {}
    void text(std::string& v) { v = flow_text(node_); }
    void texts(std::vector<std::string>& v, const char* what) {
      if (!node_.IsSequence() || node_.size() == 0) r_.fail(path_, show(node_), what);
      v.clear();
      for (const auto& x : node_) v.push_back(flow_text(x));
    }
    /// Its fields, when the value is a mapping that describe() lists.
    template <class Describe>
    void fields(Describe&& describe) {
      ReadArchive::read(r_, node_, path_, describe);
    }

   private:
    const Reader& r_;
    YAML::Node node_;
    std::string path_;
  };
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
  /// A list's elements, or a lone value as a list of one (its path then key[0]); a list
  /// given empty is refused.
  template <class T, class Each>
  void each_value(const char* key, std::vector<T>& v, Each&& each) {
    const YAML::Node n = map_[key];
    if (!n.IsDefined()) return;
    v.clear();
    if (!n.IsSequence()) {
      v.push_back(each(n, at(key) + "[0]"));
      return;
    }
    if (n.size() == 0) r_.fail(at(key), show(n), "must not be empty");
    for (std::size_t i = 0; i < n.size(); ++i) v.push_back(each(n[i], at(key) + "[" + std::to_string(i) + "]"));
  }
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
  // The calls that name one key and touch no value: the key is all this archive keeps.
#define ENCLOSE_KEY_ONLY(call)            \
  template <class... Rest>                \
  void call(const char* key, Rest&&...) { \
    add(key);                             \
  }
  ENCLOSE_KEY_ONLY(number)
  ENCLOSE_KEY_ONLY(optional_number)
  ENCLOSE_KEY_ONLY(whole)
  ENCLOSE_KEY_ONLY(list)
  ENCLOSE_KEY_ONLY(points)
  ENCLOSE_KEY_ONLY(ids)
  ENCLOSE_KEY_ONLY(values)
  ENCLOSE_KEY_ONLY(wholes)
  ENCLOSE_KEY_ONLY(entries)
  ENCLOSE_KEY_ONLY(texts)
  ENCLOSE_KEY_ONLY(value)
#undef ENCLOSE_KEY_ONLY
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
  void words(const char* key, std::vector<std::string>&, std::initializer_list<const char*>, const char*) { add(key); }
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
/// A YAML emitter that writes every floating-point number in its shortest form that reads
/// back to the same double (0.2, not 0.20000000000000001); the rest passes through.
class ShortestEmitter {
 public:
  template <class T>
  ShortestEmitter& operator<<(const T& x) {
    e_ << x;
    return *this;
  }
  ShortestEmitter& operator<<(double x) {
    if (!std::isfinite(x)) {
      e_ << x;  // yaml-cpp's .nan / .inf spellings
      return *this;
    }
    e_.Write(shortest_str(x));
    return *this;
  }
  const char* c_str() const { return e_.c_str(); }

 private:
  YAML::Emitter e_;
};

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
  void ids(const char* key, std::vector<int>& v, int, int, const char*, const char*) { flow_list(key, v, true); }
  void values(const char* key, std::vector<double>& v, Rule = {}) { flow_list(key, v); }
  void wholes(const char* key, std::vector<int>& v, int, int, const char*) { flow_list(key, v); }
  void words(const char* key, std::vector<std::string>& v, std::initializer_list<const char*>, const char*) {
    flow_list(key, v);
  }
  void texts(const char* key, std::vector<std::string>& v, const char* what) {
    if (v.empty()) return;
    e_ << YAML::Key << key << YAML::Value;
    Entry(e_).texts(v, what);
  }
  template <class Element>
  void value(const char* key, Element&& element) {
    e_ << YAML::Key << key << YAML::Value;
    Entry e(e_);
    element(e);
  }
  template <class T, class Element>
  void entries(const char* key, std::vector<std::pair<std::string, T>>& v, const char*, Element&& element) {
    e_ << YAML::Key << key << YAML::Value;
    if (v.empty()) e_ << YAML::Flow;  // `key: {}`
    e_ << YAML::BeginMap;
    for (auto& [name, item] : v) {
      e_ << YAML::Key << name << YAML::Value;
      Entry e(e_);
      element(e, item, name);
    }
    e_ << YAML::EndMap;
  }
  /// One value of entries(), written as the element says: as YAML text, or as fields.
  class Entry {
   public:
    explicit Entry(Emitter& e) : e_(e) {}
    /// The value as the YAML text it was read from (a scenario value, a list of them).
    void text(std::string& v) { e_ << YAML::Load(v); }
    void texts(std::vector<std::string>& v, const char*) {
      e_ << YAML::Flow << YAML::BeginSeq;
      for (const std::string& x : v) e_ << YAML::Load(x);
      e_ << YAML::EndSeq;
    }
    template <class Describe>
    void fields(Describe&& describe) {
      e_ << YAML::Flow << YAML::BeginMap;
      WriteArchive a(e_);
      describe(a);
      e_ << YAML::EndMap;
    }

   private:
    Emitter& e_;
  };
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
  /// A list read is never empty: an empty one is a field not given (RandomAxis's), not
  /// written, unless `empty_too` (ids: `tags: []`, none).
  template <class T>
  void flow_list(const char* key, const std::vector<T>& v, bool empty_too = false) {
    if (v.empty() && !empty_too) return;
    e_ << YAML::Key << key << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (const T& x : v) e_ << x;
    e_ << YAML::EndSeq;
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
    std::string text;
    if constexpr (std::is_enum_v<E>) text = "(unnamed value " + std::to_string(static_cast<int>(v)) + ")";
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
  void ids(const char* key, std::vector<int>& v, int, int, const char*, const char*) { each(key, v); }
  void values(const char* key, std::vector<double>& v, Rule = {}) { each(key, v); }
  void wholes(const char* key, std::vector<int>& v, int, int, const char*) { each(key, v); }
  void texts(const char* key, std::vector<std::string>& v, const char*) { each(key, v); }
  template <class Element>
  void value(const char* key, Element&& element) {
    Entry e(out_, Reader::join(path_, key));
    element(e);
  }
  void words(const char* key, std::vector<std::string>& v, std::initializer_list<const char*>, const char*) {
    each(key, v);
  }
  template <class T, class Element>
  void entries(const char* key, std::vector<std::pair<std::string, T>>& v, const char*, Element&& element) {
    for (auto& [name, item] : v) {
      Entry e(out_, Reader::join(Reader::join(path_, key), name));
      element(e, item, name);
    }
  }
  /// One value of entries(), listed as its text or as its fields.
  class Entry {
   public:
    Entry(std::vector<std::pair<std::string, std::string>>& out, std::string path)
        : out_(out), path_(std::move(path)) {}
    void text(std::string& v) { out_.emplace_back(path_, v); }
    void texts(std::vector<std::string>& v, const char*) {
      for (std::size_t i = 0; i < v.size(); ++i) out_.emplace_back(path_ + "[" + std::to_string(i) + "]", v[i]);
    }
    template <class Describe>
    void fields(Describe&& describe) {
      FlattenArchive a(out_, path_);
      describe(a);
    }

   private:
    std::vector<std::pair<std::string, std::string>>& out_;
    std::string path_;
  };
  void refuse(const char*, const std::string&) {}
  void input_only(const char*) {}
  void required(const char*, const std::string&) {}
  void check(const Check&) {}
  void note(const std::string&) {}

 private:
  void add(const std::string& key, std::string value) { out_.emplace_back(Reader::join(path_, key), std::move(value)); }
  template <class T>
  void each(const char* key, const std::vector<T>& v) {
    for (std::size_t i = 0; i < v.size(); ++i) {
      const std::string k = std::string(key) + "[" + std::to_string(i) + "]";
      if constexpr (std::is_same_v<T, std::string>)
        add(k, v[i]);
      else if constexpr (std::is_same_v<T, double>)
        add(k, shortest_str(v[i]));
      else
        add(k, std::to_string(v[i]));
    }
  }
  std::vector<std::pair<std::string, std::string>>& out_;
  std::string path_;
};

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

namespace enclose::sim {

/// A config struct read from a YAML file through its field list (describe(a, config)):
/// keys the list does not name are refused, each value is checked against its rule, and a
/// key left out keeps `config`'s value. Throws config::ConfigError naming the file, the
/// key, the value and the rule.
template <class Config>
Config load_config(const std::string& path, const std::string& what, Config config = Config{}) {
  const std::string text = detail::read_config_file(path, what);
  return detail::parse_document(text, path, [&](const YAML::Node& root, const detail::Reader& r) {
    r.require_map(root, "");
    detail::read_fields(r, root, "", config);
    return config;
  });
}

/// `config` as the YAML file load_config reads back, its fields in their list's order,
/// `comment` on the first line.
template <class Config>
std::string config_yaml(Config config, const std::string& comment) {
  detail::ShortestEmitter e;
  if (!comment.empty()) e << YAML::Comment(comment) << YAML::Newline;
  e << YAML::BeginMap;
  detail::WriteArchive<detail::ShortestEmitter> fields(e);
  describe(fields, config);
  e << YAML::EndMap;
  return std::string(e.c_str()) + "\n";
}

/// Every field of `config` as (path, exact text): two configs are the same job when these are equal.
template <class Config>
std::vector<std::pair<std::string, std::string>> config_fields(const Config& config) {
  std::vector<std::pair<std::string, std::string>> out;
  detail::flatten_fields(out, "", config);
  return out;
}

}  // namespace enclose::sim
