#pragma once
// Config structs that describe themselves (Drake's Serialize(Archive*) pattern): one
// describe(Archive&, Struct&) per struct lists its fields once, with the rule each value
// keeps, and every archive walks that list: ReadArchive parses and validates (the
// allowed keys are the listed ones), WriteArchive emits, FlattenArchive lists every field
// as path = value (the round-trip test compares models with it). A field added to
// describe() is parsed, checked, written and compared; one left out is none of these.

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <functional>
#include <initializer_list>
#include <string>
#include <utility>
#include <vector>

#include "enclose/sim/model.hpp"
#include "yaml_reader.hpp"

namespace enclose::sim::detail {

/// What a number must satisfy, in the words its one-line message uses.
struct Rule {
  enum class Kind { any, greater, at_least, open_interval, closed_open, whole } kind = Kind::any;
  double lo = 0, hi = 0;
  const char* unit = "";  ///< appended to the message: "must be > 0 Hz"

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
      case Kind::whole:
        return x == std::floor(x) && x >= lo && x <= hi;
    }
    return false;
  }
  std::string text() const {
    const std::string u = *unit ? std::string(" ") + unit : "";
    switch (kind) {
      case Kind::any:
        return "";
      case Kind::greater:
        return "must be > " + num_str(lo) + u;
      case Kind::at_least:
        return "must be >= " + num_str(lo) + u;
      case Kind::open_interval:
        return "must be in (" + num_str(lo) + ", " + num_str(hi) + ")" + u;
      case Kind::closed_open:
        return "must be in [" + num_str(lo) + ", " + num_str(hi) + ")" + u;
      case Kind::whole:
        return "must be a whole number from " + num_str(lo) + " to " + num_str(hi);
    }
    return "";
  }
};
inline Rule any_number() { return {}; }
inline Rule greater_than(double lo, const char* unit = "") { return {Rule::Kind::greater, lo, 0, unit}; }
inline Rule at_least(double lo, const char* unit = "") { return {Rule::Kind::at_least, lo, 0, unit}; }
inline Rule in_open(double lo, double hi) { return {Rule::Kind::open_interval, lo, hi, ""}; }
inline Rule in_closed_open(double lo, double hi) { return {Rule::Kind::closed_open, lo, hi, ""}; }
inline Rule whole_from(int lo, int hi) { return {Rule::Kind::whole, double(lo), double(hi), ""}; }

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

/// Parses a YAML mapping into a struct, validating each field against its rule; only the
/// keys describe() lists are allowed. A key left out keeps the struct's value (a default).
class ReadArchive {
 public:
  ReadArchive(const Reader& r, const YAML::Node& map, std::string path) : r_(r), map_(map), path_(std::move(path)) {}

  /// Reads `describe`'s fields of `map` (when defined) into the struct it captures.
  template <class Describe>
  static void read(const Reader& r, const YAML::Node& map, const std::string& path, Describe&& describe) {
    if (!map.IsDefined()) return;
    std::vector<const char*> keys = keys_of(describe);
    r.allow_only(map, path, keys);
    ReadArchive a(r, map, path);
    describe(a);
  }

  void number(const char* key, double& v, Rule rule = {}) {
    const YAML::Node n = map_[key];
    if (!n.IsDefined()) return;
    v = r_.number(n, Reader::join(path_, key));
    if (!rule.holds(v)) r_.fail(Reader::join(path_, key), num_str(v), rule.text());
  }
  /// A number that may be unset (NaN: "use the default the model derives").
  void optional_number(const char* key, double& v) { number(key, v); }
  void whole(const char* key, int& v, int lo, int hi) {
    double x = v;
    number(key, x, whole_from(lo, hi));
    v = static_cast<int>(x);
  }
  void flag(const char* key, bool& v) { v = r_.boolean(map_, path_, key, v); }
  template <class E>
  void choice(const char* key, E& v, Names<E> names) {
    const YAML::Node n = map_[key];
    if (!n.IsDefined()) return;
    const std::string text = r_.text(map_, path_, key, "");
    for (const auto& [name, value] : names)
      if (text == name) {
        v = value;
        return;
      }
    r_.fail(Reader::join(path_, key), "'" + text + "'", choice_rule(names));
  }
  template <class Describe>
  void group(const char* key, Describe&& describe) {
    read(r_, map_[key], Reader::join(path_, key), describe);
  }

 private:
  template <class Describe>
  static std::vector<const char*> keys_of(Describe& describe);
  const Reader& r_;
  YAML::Node map_;
  std::string path_;
};

/// Collects the keys a describe() lists (ReadArchive's allowed keys), touching no value.
class KeyArchive {
 public:
  std::vector<const char*> keys;
  template <class T, class... Rest>
  void number(const char* key, T&, Rest&&...) {
    keys.push_back(key);
  }
  void optional_number(const char* key, double&) { keys.push_back(key); }
  template <class T>
  void whole(const char* key, T&, int, int) {
    keys.push_back(key);
  }
  void flag(const char* key, bool&) { keys.push_back(key); }
  template <class E>
  void choice(const char* key, E&, Names<E>) {
    keys.push_back(key);
  }
  template <class Describe>
  void group(const char* key, Describe&&) {
    keys.push_back(key);
  }
};

template <class Describe>
std::vector<const char*> ReadArchive::keys_of(Describe& describe) {
  KeyArchive k;
  describe(k);
  return k.keys;
}

/// Emits a struct's fields as a YAML mapping (numbers shortest round-trip).
template <class Emitter>
class WriteArchive {
 public:
  explicit WriteArchive(Emitter& e) : e_(e) {}
  void number(const char* key, double& v, Rule = {}) { e_ << YAML::Key << key << YAML::Value << v; }
  void optional_number(const char* key, double& v) {
    if (!std::isnan(v)) number(key, v);
  }
  void whole(const char* key, int& v, int, int) { e_ << YAML::Key << key << YAML::Value << v; }
  void flag(const char* key, bool& v) { e_ << YAML::Key << key << YAML::Value << (v ? "true" : "false"); }
  template <class E>
  void choice(const char* key, E& v, Names<E> names) {
    for (const auto& [name, value] : names)
      if (v == value) e_ << YAML::Key << key << YAML::Value << name;
  }
  template <class Describe>
  void group(const char* key, Describe&& describe) {
    e_ << YAML::Key << key << YAML::Value << YAML::Flow << YAML::BeginMap;
    describe(*this);
    e_ << YAML::EndMap;
  }

 private:
  Emitter& e_;
};

/// Lists every field as (path, exact text), for comparing two structs field by field.
class FlattenArchive {
 public:
  explicit FlattenArchive(std::vector<std::pair<std::string, std::string>>& out, std::string path)
      : out_(out), path_(std::move(path)) {}
  void number(const char* key, double& v, Rule = {}) { add(key, shortest_str(v)); }
  void optional_number(const char* key, double& v) { add(key, std::isnan(v) ? "(unset)" : shortest_str(v)); }
  void whole(const char* key, int& v, int, int) { add(key, std::to_string(v)); }
  void flag(const char* key, bool& v) { add(key, v ? "true" : "false"); }
  template <class E>
  void choice(const char* key, E& v, Names<E> names) {
    std::string text = "(unnamed value " + std::to_string(static_cast<int>(v)) + ")";
    for (const auto& [name, value] : names)
      if (v == value) text = name;
    add(key, text);
  }
  template <class Describe>
  void group(const char* key, Describe&& describe) {
    FlattenArchive inner(out_, Reader::join(path_, key));
    describe(inner);
  }

 private:
  void add(const char* key, std::string value) { out_.emplace_back(Reader::join(path_, key), std::move(value)); }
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
  a.number("control_rate", s.control_rate, greater_than(0, "Hz"));
  a.number("output_rate", s.output_rate, greater_than(0, "Hz"));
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
                                         {"area", perception::EdgeMethod::area}});
  a.choice("render", v.render_regions, Names<bool>{{"regions", true}, {"full", false}});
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
  a.number("vignetting", g.vignetting);
  a.whole("jpeg_quality", g.jpeg_quality, 0, 100);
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
