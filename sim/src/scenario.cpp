#include "enclose/sim/scenario.hpp"
#include "enclose/perception/angles.hpp"
#include "enclose/sim/vision_config.hpp"

#include <yaml-cpp/yaml.h>

#include <cerrno>
#include <filesystem>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <random>
#include <algorithm>

#include "enclose/sim/measurement.hpp"
#include "enclose/sim/archive.hpp"
#include "initial_layout.hpp"
#include "enclose/sim/yaml_reader.hpp"

namespace enclose::sim {

namespace {

using detail::check_initial_layout;
using detail::Names;
using detail::num_str;
using detail::radial_key_of;
using detail::Reader;
using detail::resolve_direction;
using detail::robot_path;
using detail::show;
using detail::Style;

const Names<TargetMotion::Type> kMotionTypes{{"stationary", TargetMotion::Type::stationary},
                                             {"constant_velocity", TargetMotion::Type::constant_velocity},
                                             {"sine_drift", TargetMotion::Type::sine_drift},
                                             {"circle", TargetMotion::Type::circle},
                                             {"waypoints", TargetMotion::Type::waypoints}};

/// The radial key the model's law does not use, and why it is refused.
const char* other_radial_key(const Model& m) { return m.variant == control::Variant::bearing ? "rho" : "beta"; }
std::string not_for_law(const Model& m) {
  return std::string("does not apply to the ") + (m.variant == control::Variant::bearing ? "bearing" : "position") +
         " law";
}

// ---- target: ----

// The rules a motion's fields keep together (and the start a circle or a path implies).
void check_motion(const Reader& r, const YAML::Node& map, const std::string& path, TargetMotion& t) {
  if (t.type == TargetMotion::Type::sine_drift && t.omega == 0.0)
    r.fail(Reader::join(path, "omega"), "0", "must be nonzero for sine_drift");
  if (t.type == TargetMotion::Type::circle) {
    if (!(t.radius > 0)) r.fail(Reader::join(path, "radius"), num_str(t.radius), "must be > 0");
    t.start = t.position(0.0);
  }
  if (t.type == TargetMotion::Type::waypoints) {
    if (t.points.size() < 2)
      r.fail(Reader::join(path, "points"), show(map["points"]), "must be a list of at least 2 points [x, y]");
    if (!(t.speed > 0)) r.fail(Reader::join(path, "speed"), num_str(t.speed), "must be > 0");
    t.start = t.points.front();
  }
}

template <class A>
void describe_motion(A& a, TargetMotion& t) {
  using Type = TargetMotion::Type;
  a.variant(
      "type", t.type, kMotionTypes,
      [&](auto& f, Type type) {
        if (type == Type::circle) {
          f.vec("center", t.center);
          f.number("radius", t.radius);
          f.number("omega", t.omega);
          f.number("phase", t.phase);
        } else if (type == Type::waypoints) {
          f.points("points", t.points, 2, "must be a list of at least 2 points [x, y]");
          f.number("speed", t.speed);
        } else {
          f.vec("start", t.start);
          if (type == Type::stationary) return;
          f.vec("velocity", t.velocity);
          if (type != Type::sine_drift) return;
          f.number("amplitude", t.amplitude);
          f.number("omega", t.omega);
        }
      },
      "must be one of stationary, constant_velocity, sine_drift, circle, waypoints");
  a.check([&](const Reader& r, const YAML::Node& map, const std::string& path) { check_motion(r, map, path, t); });
}

TargetMotion read_motion(const Reader& r, const YAML::Node& n, const std::string& path) {
  TargetMotion t;
  detail::ReadArchive::read(r, n, path, [&](auto& a) { describe_motion(a, t); });
  return t;
}

template <class A>
void describe_target(A& a, Model& m) {
  a.number("radius", m.target_radius, config::greater_than(0, "m"));
  a.group(
      "motion", [&](auto& g) { describe_motion(g, m.target); }, Style::block);
}

// ---- controller: ----

template <class A>
void describe_controller(A& a, Model& m) {
  a.choice("law", m.variant,
           Names<control::Variant>{{"bearing", control::Variant::bearing}, {"position", control::Variant::position}},
           "must be bearing (laws 18-21) or position (Remark 7)");
  a.flag("precision", m.precision);
  a.number("eps", m.eps, config::greater_than(0));
  a.number("wbar", m.wbar, config::greater_than(0));
  a.number("guard_margin", m.guard_margin, detail::in_open(0, 0.5).because(", a fraction of a funnel side"));
  // Its default depends on robots.sensor_offset: resolve_heading_loop.
  a.flag("heading_loop", m.heading_loop);
}

// ---- robots: ----

// What robots.defaults gives a robot that does not say.
struct RobotDefaults {
  bool heading_loop_asked = false;  ///< controller.heading_loop was written (its default depends on d)
  Bounds radial;
  Bounds alpha{M_PI / 6, 2 * M_PI / 5, 11 * M_PI / 24};
  control::Gains gains{2.0, 5.0, 15.0, 0.01};
  double vhat0 = 0.0;

  static RobotDefaults for_law(control::Variant v) {
    RobotDefaults d;
    d.radial = v == control::Variant::bearing ? Bounds{7 * M_PI / 180, M_PI / 9, M_PI / 6} : Bounds{2.0, 3.0, 6.0};
    return d;
  }
  /// Robot i of n before its entry is read: the driver (robot n) has no controlled pair,
  /// so its alpha bounds stay unset (zero), whatever the defaults say, and a model and its
  /// resolved config agree field by field.
  RobotSpec robot(int i, int n) const {
    RobotSpec r;
    r.vhat0 = vhat0;
    r.radial = radial;
    if (i + 1 < n) r.alpha = alpha;
    r.law.gains = gains;
    return r;
  }
};

const detail::Rule kSpeedBoundEstimate = detail::at_least(0).worded("must be >= 0 (an estimate of a speed bound)");

template <class A>
void describe_defaults(A& a, RobotDefaults& d, const Model& m) {
  a.refuse(other_radial_key(m), not_for_law(m));
  a.group(radial_key_of(m), [&](auto& b) { describe(b, d.radial); });
  a.group("alpha", [&](auto& b) { describe(b, d.alpha); });
  a.group("gains", [&](auto& g) { describe(g, d.gains); });
  a.number("vhat0", d.vhat0, kSpeedBoundEstimate);
}

// robots.list[i] as written: the law it runs is put together by assemble_laws.
template <class A>
void describe_robot(A& a, RobotSpec& r, int i, int n, const Model& m) {
  a.required("pose", "missing (required): [x, y, theta]");
  a.vec("pose", r.initial_pose);
  a.number("vhat0", r.vhat0, kSpeedBoundEstimate);
  a.refuse(other_radial_key(m), not_for_law(m));
  a.group(radial_key_of(m), [&](auto& b) { describe(b, r.radial); });
  if (i == n - 1)
    a.refuse("alpha", "robot n (the driver) has no controlled pair; alpha_{n,1} is implied by (10)");
  else
    a.group("alpha", [&](auto& b) { describe(b, r.alpha); });
  a.group("gains", [&](auto& g) { describe(g, r.law.gains); });
}

void resolve_heading_loop(const Reader& r, Model& m, bool asked);

template <class A>
void describe_robots(A& a, Model& m, RobotDefaults& defaults) {
  a.number("sensor_offset", m.sensor_offset);
  a.check([&](const Reader& r, const YAML::Node&, const std::string&) {
    resolve_heading_loop(r, m, defaults.heading_loop_asked);
  });
  a.number("safety_radius", m.robot_radius, detail::at_least(0, "m"));
  a.optional_number("max_speed", m.max_speed, config::greater_than(0, "m/s"));  // unset: unbounded
  a.optional_number("max_turn_rate", m.max_turn_rate, config::greater_than(0, "rad/s"));
  a.input_group("defaults", [&](auto& d) { describe_defaults(d, defaults, m); });
  if (!m.generated_from.empty())
    a.note("generated by robots.generate: " + m.generated_from + ", " + std::to_string(m.generated_rejections) +
           " draws rejected");
  a.required("list", "must be a list of robots");
  a.list(
      "list", m.robots, "must be a list of robots",
      [&](auto& e, RobotSpec& r, int i, int n) { describe_robot(e, r, i, n, m); },
      [&](int i, int n) { return defaults.robot(i, n); });
  a.check([&](const Reader& r, const YAML::Node&, const std::string&) {
    if (m.n() < 2) r.fail("robots.list", std::to_string(m.n()) + " robot(s)", "needs n >= 2 robots");
  });
}

// Remark 6: the heading loop and its funnel. At d = 0 it is the only law there is (G of
// (3) is singular); for any other d it is asked for with controller.heading_loop.
void resolve_heading_loop(const Reader& r, Model& m, bool asked) {
  const bool axle = m.sensor_offset == 0.0;
  if (!asked) m.heading_loop = axle;
  if (axle && !m.heading_loop)
    r.fail("controller.heading_loop", "false",
           "robots.sensor_offset: 0 needs the heading loop of Remark 6 (G of (3) is singular at d = 0)");
  if (m.heading_loop && m.variant != control::Variant::bearing)
    r.fail("controller.heading_loop", "true",
           "Remark 6 is built on the bearing law: needs controller.law: bearing, not position");
}

// ---- funnels: ----

// funnels.theta: the bound keeps cos(e_theta) > 0 in v = |u_id| / cos(e_theta) (Remark 6).
void check_heading_funnel(const Reader& r, FunnelSpec& f) {
  f.initial_lower = f.initial_upper;
  if (!(f.initial_upper > 0 && f.initial_upper <= M_PI / 2))
    r.fail("funnels.theta.initial", num_str(f.initial_upper), "must be in (0, pi/2] rad (Remark 6: cos(e_theta) > 0)");
  if (!(f.final > 0 && f.final <= f.initial_upper))
    r.fail("funnels.theta.final", num_str(f.final),
           "must be in (0, initial = " + num_str(f.initial_upper) + "] rad (funnels are non-increasing)");
  if (!(f.rate >= 0 && std::isfinite(f.rate)))
    r.fail("funnels.theta.rate", num_str(f.rate), "must be >= 0 (funnels may not grow)");
}

template <class A>
void describe_funnels(A& a, Model& m) {
  a.refuse(other_radial_key(m), not_for_law(m));
  a.group(radial_key_of(m), [&](auto& f) { describe(f, m.radial_funnel); });
  a.group("alpha", [&](auto& f) { describe(f, m.alpha_funnel); });
  if (m.heading_loop) {
    a.group("theta", [&](auto& f) {
      f.number("initial", m.heading_funnel.initial_upper);
      f.number("final", m.heading_funnel.final);
      f.number("rate", m.heading_funnel.rate);
    });
    a.check([&](const Reader& r, const YAML::Node&, const std::string&) { check_heading_funnel(r, m.heading_funnel); });
  } else {
    a.refuse("theta", "only with the heading loop (robots.sensor_offset: 0 or controller.heading_loop: true)");
  }
}

control::Funnel make_funnel(const FunnelSpec& f, const Bounds& b, bool precision) {
  if (!precision) return control::Funnel::constant(b.e_upper(), b.e_lower());
  const double up0 = std::isnan(f.initial_upper) ? b.e_upper() : f.initial_upper;
  const double lo0 = std::isnan(f.initial_lower) ? b.e_lower() : f.initial_lower;
  return control::Funnel{{up0, f.final, f.rate}, {lo0, f.final, f.rate}};
}

void check_funnel(const Reader& r, const control::Funnel& f, const Bounds& b, const std::string& robot,
                  const std::string& path, const char* what) {
  if (!(f.upper.final > 0))
    r.fail(path + ".final", num_str(f.upper.final), std::string("must be > 0 (") + what + " funnel)");
  if (!(f.upper.rate >= 0)) r.fail(path + ".rate", num_str(f.upper.rate), "must be >= 0 (funnels may not grow)");
  auto side = [&](const control::ExponentialBound& e, double safety, const char* key) {
    if (!(e.initial > 0)) r.fail(path + "." + key, num_str(e.initial), "must be > 0");
    if (e.initial > safety * (1 + 1e-12))
      r.fail(
          path + "." + key, num_str(e.initial),
          robot + ": must not exceed its safety bound " + num_str(safety) + " (funnel inside the safety constraint)");
    if (e.final > e.initial * (1 + 1e-12))
      r.fail(path + ".final", num_str(e.final),
             robot + ": must not exceed the initial width " + num_str(e.initial) + " (funnels are non-increasing)");
  };
  side(f.upper, b.e_upper(), "initial_upper");
  side(f.lower, b.e_lower(), "initial_lower");
}

// Robot i's gains and safety bounds, (7) and (11), checked where they were written.
void check_robot(const Reader& r, const YAML::Node& entry, int i, int n, const Model& m) {
  const RobotSpec& spec = m.robots[i];
  const std::string rp = robot_path(i);
  const control::Gains& g = spec.law.gains;
  // Name the key where the bad gain was written: the robot's entry or the defaults.
  auto gain_path = [&](const char* key) {
    return (entry["gains"].IsDefined() && entry["gains"][key].IsDefined() ? rp + ".gains." : "robots.defaults.gains.") +
           std::string(key);
  };
  const std::string who_g = "robot " + std::to_string(i + 1) + ": must be > 0";
  if (!(g.k1 > 0)) r.fail(gain_path("k1"), num_str(g.k1), who_g);
  if (!(g.k2 > 0)) r.fail(gain_path("k2"), num_str(g.k2), who_g);
  if (!(g.gamma > 0)) r.fail(gain_path("gamma"), num_str(g.gamma), who_g);
  if (!(g.sigma > 0)) r.fail(gain_path("sigma"), num_str(g.sigma), who_g);
  if (!(g.k3 > 0)) r.fail(gain_path("k3"), num_str(g.k3), who_g);

  const bool bearing = m.variant == control::Variant::bearing;
  const char* radial_key = radial_key_of(m);
  const Bounds& b = spec.radial;
  const std::string bp = rp + "." + radial_key;
  if (bearing) {
    if (!(b.min > 0)) r.fail(bp + ".min", num_str(b.min), "must be > 0 (0 < beta_min < beta_des < beta_max < pi/2)");
    if (!(b.max < M_PI / 2))
      r.fail(bp + ".max", num_str(b.max), "must be < pi/2 (0 < beta_min < beta_des < beta_max < pi/2)");
  } else if (!(b.min > m.target_radius)) {
    r.fail(bp + ".min", num_str(b.min), "must exceed the target radius " + num_str(m.target_radius) + " m");
  }
  if (!(b.min < b.desired && b.desired < b.max))
    r.fail(bp, "{min: " + num_str(b.min) + ", desired: " + num_str(b.desired) + ", max: " + num_str(b.max) + "}",
           std::string("must satisfy ") + radial_key + "_min < " + radial_key + "_des < " + radial_key + "_max");
  if (i < n - 1) {
    const Bounds& a = spec.alpha;
    const std::string ap = rp + ".alpha";
    if (!(a.min > 0)) r.fail(ap + ".min", num_str(a.min), "must be > 0");
    if (!(a.max < M_PI)) r.fail(ap + ".max", num_str(a.max), "must be < pi (alpha = acos(phi_i . phi_i+))");
    if (!(a.min < a.desired && a.desired < a.max))
      r.fail(ap, "{min: " + num_str(a.min) + ", desired: " + num_str(a.desired) + ", max: " + num_str(a.max) + "}",
             "must satisfy alpha_min < alpha_des < alpha_max");
  }
}

// Each robot's law, from its entry and the model's shared settings (controller, funnels,
// heading loop), and the bounds every robot's funnels must fit in.
void assemble_laws(const Reader& r, const YAML::Node& root, Model& m) {
  const int n = m.n();
  const char* radial_key = radial_key_of(m);
  for (int i = 0; i < n; ++i) {
    check_robot(r, root["robots"]["list"][i], i, n, m);
    RobotSpec& spec = m.robots[i];
    control::RobotLawConfig& law = spec.law;
    law.role = i == n - 1 ? control::Role::driver : control::Role::follower;
    law.variant = m.variant;
    law.d = m.sensor_offset;
    law.eps = m.eps;
    law.wbar = m.wbar;
    law.guard_margin = m.guard_margin;
    law.radial_des = spec.radial.desired;
    law.alpha_des = spec.alpha.desired;
    law.radial_funnel = make_funnel(m.radial_funnel, spec.radial, m.precision);
    if (i + 1 < n) law.alpha_funnel = make_funnel(m.alpha_funnel, spec.alpha, m.precision);
    law.heading_loop = m.heading_loop;
    if (m.heading_loop) {
      // Remark 8 holds the heading at its feasibility bound, as the others at their safety bounds.
      const FunnelSpec& h = m.heading_funnel;
      law.heading_funnel = m.precision
                               ? control::Funnel{{h.initial_upper, h.final, h.rate}, {h.initial_upper, h.final, h.rate}}
                               : control::Funnel::constant(h.initial_upper, h.initial_upper);
    }
    const std::string who = "robot " + std::to_string(i + 1);
    check_funnel(r, law.radial_funnel, spec.radial, who, std::string("funnels.") + radial_key, radial_key);
    if (i < n - 1) check_funnel(r, law.alpha_funnel, spec.alpha, who, "funnels.alpha", "alpha");
  }
  const Bounds closing = m.closing_alpha();
  if (!(closing.min > 0))
    r.fail("robots.list[*].alpha.max", "sum " + num_str(2 * M_PI - closing.min),
           "must be < 2 pi: the implied lower bound of alpha_{n,1} = 2 pi - sum alpha_max is " + num_str(closing.min) +
               " rad, not positive (eq. after (10))");
}

// ---- simulation: and measurement: ----

void check_simulation(const Reader& r, const Model& m) {
  const IntegratorSpec& it = m.integrator;
  if (it.heading_substeps > 1 && !m.heading_loop)
    r.fail("simulation.heading_substeps", num_str(it.heading_substeps),
           "only with the heading loop (Remark 6: sensor_offset 0 or controller.heading_loop)");
  if (it.heading_substeps > 1 && it.mode != TimeMode::sampled)
    r.fail("simulation.heading_substeps", std::to_string(it.heading_substeps),
           "needs simulation.mode: sampled (continuous time closes the heading loop at every stage)");
}

template <class A>
void describe_fault(A& a, VisionFault& f, int robots) {
  int robot = f.robot + 1;  // 1-based in the file
  const std::string robot_rule = "must be a robot number from 1 to " + std::to_string(robots);
  a.whole("robot", robot, 1, robots, robot_rule.c_str());
  f.robot = robot - 1;
  describe(a, f);
  a.check([&](const Reader& r, const YAML::Node&, const std::string& path) {
    if (std::isnan(f.to)) f.to = f.from;  // absent: the fault lasts one instant
    if (!(f.to >= f.from)) r.fail(path + ".to", num_str(f.to), "must be >= from");
  });
}

template <class A>
void describe_measurement(A& a, Model& m) {
  a.choice("source", m.measurement,
           Names<MeasurementKind>{{"ideal", MeasurementKind::ideal}, {"vision", MeasurementKind::vision}});
  VisionLoopSpec& v = m.vision.loop;
  // The link, any source's: written after the camera loop's fields, where it was when it
  // was the loop's own.
  auto describe_link = [&] {
    a.group("link", [&](auto& l) { describe(l, m.link); });
    a.check([&](const Reader& r, const YAML::Node&, const std::string&) {
      if (!(m.link.timeout > m.link.latency))
        r.fail("measurement.link.timeout", num_str(m.link.timeout), "must be > measurement.link.latency");
    });
  };
  if (m.measurement == MeasurementKind::vision) {
    describe(a, v);
    describe_link();
    const int robots = m.n();
    a.list(
        "faults", v.faults, "must be a list",
        [&](auto& f, VisionFault& fault, int, int) { describe_fault(f, fault, robots); },
        [](int, int) {
          VisionFault f;
          f.to = NAN;
          return f;
        },
        Style::flow);
    // Read so that an all-zero noise block stays accepted, never written.
    a.input_group("noise", [&](auto& g) { describe(g, m.noise); });
  } else {
    detail::KeyArchive vision_keys;
    describe(vision_keys, v);
    for (const char* k : vision_keys.keys) a.refuse(k, "only with measurement.source: vision");
    a.refuse("faults", "only with measurement.source: vision");
    describe_link();
    a.group("noise", [&](auto& g) { describe(g, m.noise); });
  }
  a.count("seed", m.seed);
}

void check_measurement(const Reader& r, const Model& m) {
  const IntegratorSpec& it = m.integrator;
  const std::string mode = it.mode == TimeMode::continuous ? "continuous" : "sampled";
  if (m.measurement == MeasurementKind::vision) {
    if (it.mode != TimeMode::sampled)
      r.fail("simulation.mode", mode,
             "measurement.source: vision needs simulation.mode: sampled (one camera frame per control tick)");
    if (m.noise.any())
      r.fail("measurement.noise", "", "is for the ideal source; vision has encoder_noise and its own images");
    if (m.variant != control::Variant::bearing)
      r.fail("controller.law", "position", "measurement.source: vision measures bearings: needs law: bearing");
  }
  if (m.link.active() && it.mode == TimeMode::continuous)
    r.fail("measurement.link", "latency " + num_str(m.link.latency) + ", loss " + num_str(m.link.loss),
           "needs simulation.mode: sampled (a message per control tick; continuous time measures at every "
           "integrator stage)");
  if (m.noise.any() && it.mode == TimeMode::continuous)
    r.fail("measurement.noise", "",
           "needs simulation.mode: sampled (noise drawn at every integrator stage breaks error control)");
}

// ---- the whole file ----

// Every section in the order it is read: a section's defaults and rules may depend on
// the ones before it (the law decides the radial key, sensor_offset the heading loop),
// and the checks between sections are the rules that span them.
template <class A>
void describe_scenario(A& a, Model& m, RobotDefaults& defaults) {
  a.text("name", m.name);
  a.optional_text("description", m.description);
  a.number("duration", m.duration, config::greater_than(0, "s"));
  a.required("direction", "missing: must be -1, +1 or auto (NOTES.md: the convention s is never assumed)");
  a.choice("direction", m.s, Names<int>{{"-1", -1}, {"1", 1}, {"+1", 1}, {"auto", 0}}, "must be -1, +1 or auto");
  if (m.s_inferred) a.note("inferred from the initial layout (direction: auto)");
  a.group(
      "target", [&](auto& t) { describe_target(t, m); }, Style::block);
  a.group(
      "controller", [&](auto& c) { describe_controller(c, m); }, Style::block);
  a.check([&](const Reader&, const YAML::Node& root, const std::string&) {
    // The defaults that depend on the law.
    defaults = RobotDefaults::for_law(m.variant);
    defaults.heading_loop_asked = root["controller"].IsMap() && root["controller"]["heading_loop"].IsDefined();
    m.radial_funnel.final = m.variant == control::Variant::bearing ? 0.005 : 0.05;
    m.alpha_funnel.final = 0.012;
  });
  a.required("robots", "missing (required)");
  a.group(
      "robots", [&](auto& r) { describe_robots(r, m, defaults); }, Style::block);
  a.group(
      "funnels", [&](auto& f) { describe_funnels(f, m); }, Style::block);
  a.check([&](const Reader& r, const YAML::Node& root, const std::string&) { assemble_laws(r, root, m); });
  a.group(
      "simulation", [&](auto& s) { describe(s, m.integrator); }, Style::block);
  a.check([&](const Reader& r, const YAML::Node&, const std::string&) { check_simulation(r, m); });
  a.group(
      "measurement", [&](auto& g) { describe_measurement(g, m); }, Style::block);
  a.check([&](const Reader& r, const YAML::Node& root, const std::string&) {
    check_measurement(r, m);
    check_initial_layout(r, root, m, resolve_direction(r, m));
  });
  // The camera as explicit intrinsics (a calibration file's path would not travel).
  a.group(
      "camera", [&](auto& c) { describe_camera(c, m.vision); }, Style::block);
  a.group(
      "scene", [&](auto& s) { describe_scene(s, m.vision); }, Style::block);
  a.check([&](const Reader& r, const YAML::Node&, const std::string&) {
    if (m.measurement != MeasurementKind::vision) return;
    try {
      check_field_of_view(m);
    } catch (const std::invalid_argument& e) { r.fail("camera", "", e.what()); }
  });
}

Model build_model(const YAML::Node& root, const Reader& r) {
  Model m;
  m.source_file = r.file();
  m.name = "scenario";
  RobotDefaults defaults;
  detail::ReadArchive::read(r, root, "", [&](auto& a) { describe_scenario(a, m, defaults); });
  return m;
}

// robots.generate: {count, layout: ring | box | random, radius: [a, b], heading: random |
// tangent, seed}: draws robot poses around the target's start until one layout meets
// Assumption 1 (and Remark 6's heading condition) at t = 0, by rejection, each draw read
// and validated exactly as a written robots.list is.
Model generate_initial_conditions(YAML::Node root, const Reader& r) {
  const std::string gp = "robots.generate";
  YAML::Node robots = root["robots"];
  const YAML::Node gen = robots["generate"];
  r.allow_only(gen, gp, {"count", "layout", "radius", "heading", "seed"});
  if (robots["list"].IsDefined() && !robots["list"].IsNull())
    r.fail("robots.list", "",
           "give either robots.list or robots.generate, not both (--set robots.list=null drops a written list)");
  const double count = r.required_number(gen, gp, "count");
  if (!(count >= 2 && count <= 1000 && count == std::floor(count)))
    r.fail(gp + ".count", num_str(count), "must be a whole number from 2 to 1000");
  const int n = static_cast<int>(count);
  const std::string layout = r.text(gen, gp, "layout", "ring");
  if (layout != "ring" && layout != "box" && layout != "random")
    r.fail(gp + ".layout", "'" + layout + "'", "must be ring, box or random");
  if (!gen["radius"].IsDefined())
    r.fail(gp + ".radius", "", "missing (required): [min, max] distance from the target [m]");
  const Eigen::Vector2d radius = r.vector(gen["radius"], gp + ".radius", 2);
  if (!(radius.x() > 0 && radius.x() <= radius.y()))
    r.fail(gp + ".radius", show(gen["radius"]), "must be [a, b] with 0 < a <= b [m]");
  const std::string heading = r.text(gen, gp, "heading", "random");
  if (heading != "random" && heading != "tangent")
    r.fail(gp + ".heading", "'" + heading + "'", "must be random or tangent");
  long long seed = 1;
  const YAML::Node meas = root["measurement"];
  const YAML::Node seed_node = gen["seed"].IsDefined() ? gen["seed"] : (meas.IsDefined() ? meas["seed"] : YAML::Node());
  if (seed_node.IsDefined() && !seed_node.IsNull()) {
    if (!seed_node.IsScalar() || !YAML::convert<long long>::decode(seed_node, seed) || seed < 0)
      r.fail(gp + ".seed", show(seed_node), "must be a non-negative integer");
  }
  // Robots are listed in order around the target: counter-clockwise for s = -1 (auto
  // picks that), clockwise for s = +1 (NOTES.md).
  const YAML::Node dir = root["direction"];
  const int s = dir.IsDefined() && dir.IsScalar() && (dir.Scalar() == "1" || dir.Scalar() == "+1") ? 1 : -1;
  const Eigen::Vector2d p0 =
      read_motion(r, root["target"].IsDefined() ? root["target"]["motion"] : YAML::Node(), "target.motion")
          .position(0.0);
  YAML::Emitter spec;
  spec << YAML::Flow << gen;
  const std::string generated_from = spec.c_str();
  robots.remove("generate");

  constexpr int kMaxDraws = 20000;
  std::mt19937_64 rng(static_cast<std::uint64_t>(seed) * 0x2545F4914F6CDD1Dull + 17);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::string last;
  std::vector<double> angle(n), range(n);
  for (int draw = 0; draw < kMaxDraws; ++draw) {
    const double start = 2 * M_PI * uni(rng);
    for (int i = 0; i < n; ++i) {
      if (layout == "ring") {
        // Evenly spaced, each jittered by up to a quarter of the spacing.
        angle[i] = start + 2 * M_PI * (i + 0.5 * (uni(rng) - 0.5)) / n;
        range[i] = radius.x() + (radius.y() - radius.x()) * uni(rng);
      } else if (layout == "random") {
        angle[i] = 2 * M_PI * uni(rng);
        range[i] = radius.x() + (radius.y() - radius.x()) * uni(rng);
      } else {  // box: uniform in the square of half-side b, outside the disk of radius a
        Eigen::Vector2d q;
        do q = radius.y() * Eigen::Vector2d(2 * uni(rng) - 1, 2 * uni(rng) - 1);
        while (q.norm() < radius.x());
        angle[i] = std::atan2(q.y(), q.x());
        range[i] = q.norm();
      }
    }
    std::vector<int> order(n);
    for (int i = 0; i < n; ++i) order[i] = i;
    std::sort(order.begin(), order.end(), [&](int a, int b) {
      const double wa = perception::wrap_pi(angle[a] - start), wb = perception::wrap_pi(angle[b] - start);
      return s < 0 ? wa < wb : wa > wb;
    });
    YAML::Node list(YAML::NodeType::Sequence);
    for (int k = 0; k < n; ++k) {
      const int i = order[k];
      const Eigen::Vector2d p = p0 + range[i] * Eigen::Vector2d(std::cos(angle[i]), std::sin(angle[i]));
      // tangent: along the formation's rotation, the driver's encircling direction (-s).
      const double th = heading == "tangent" ? angle[i] - s * M_PI / 2 : 2 * M_PI * uni(rng) - M_PI;
      YAML::Node entry(YAML::NodeType::Map);
      YAML::Node pose(YAML::NodeType::Sequence);
      pose.SetStyle(YAML::EmitterStyle::Flow);
      for (double v : {p.x(), p.y(), control::wrap_angle(th)}) pose.push_back(detail::shortest_str(v));
      entry["pose"] = pose;
      list.push_back(entry);
    }
    robots["list"] = list;
    try {
      Model m = build_model(root, r);
      m.generated_from = generated_from;
      m.generated_rejections = draw;
      return m;
    } catch (const InitialConditionError& e) { last = e.what(); }
  }
  r.fail(gp, generated_from,
         "no layout of " + std::to_string(kMaxDraws) +
             " draws met Assumption 1 at t = 0 (the last: " + last.substr(last.find(": ") + 2) + ")");
}

Model build(const YAML::Node& written, const Reader& r, const ScenarioOverrides& ov) {
  // Overrides edit a copy of the document: they are read and validated as the file is.
  YAML::Node root = YAML::Clone(written);
  r.require_map(root, "");
  apply_set_overrides(root, ov.set);
  // The command line's --duration, --mode and --rtol are written into the document too,
  // so that they meet the same field lists and rules as the file's keys.
  if (ov.duration > 0) root["duration"] = detail::shortest_str(ov.duration);
  if (!ov.mode.empty()) root["simulation"]["mode"] = ov.mode;
  if (ov.rtol > 0) root["simulation"]["rtol"] = detail::shortest_str(ov.rtol);
  if (ov.seed >= 0) {
    root["measurement"]["seed"] = ov.seed;
    if (root["robots"].IsMap() && root["robots"]["generate"].IsDefined()) root["robots"]["generate"]["seed"] = ov.seed;
  }
  Model m = root["robots"].IsMap() && root["robots"]["generate"].IsDefined() ? generate_initial_conditions(root, r)
                                                                             : build_model(root, r);
  for (const std::string& o : ov.set) m.overrides.push_back("--set " + o);
  if (ov.seed >= 0) m.overrides.push_back("--seed " + std::to_string(ov.seed));
  return m;
}

}  // namespace

void apply_set_overrides(YAML::Node& root, const std::vector<std::string>& set) {
  for (const std::string& item : set) {
    const auto fail = [&](const std::string& why) { throw ConfigError("--set " + item + ": " + why); };
    const std::size_t eq = item.find('=');
    if (eq == std::string::npos || eq == 0) fail("must be KEY.PATH=VALUE");
    std::vector<std::string> path;
    std::string part;
    for (char c : item.substr(0, eq)) {
      if (c == '.' || c == '[' || c == ']') {
        if (!part.empty()) path.push_back(part);
        part.clear();
      } else if (!std::isspace(static_cast<unsigned char>(c))) {
        part += c;
      }
    }
    if (!part.empty()) path.push_back(part);
    if (path.empty()) fail("names no key");
    YAML::Node value;
    try {
      value = YAML::Load(item.substr(eq + 1));
    } catch (const YAML::Exception& e) { fail("the value is not valid YAML (" + config::printable(e.msg) + ")"); }
    if (const auto dup = config::find_duplicate_key(value)) fail("the value gives " + dup->path + " twice");
    if (config::invalid_utf8_offset(item)) fail("not UTF-8 text");
    YAML::Node cur = root;
    std::string walked;
    for (std::size_t k = 0; k < path.size(); ++k) {
      const std::string& key = path[k];
      const bool last = k + 1 == path.size();
      walked += (walked.empty() ? "" : ".") + key;
      if (cur.IsSequence()) {
        char* end = nullptr;
        const long idx = std::strtol(key.c_str(), &end, 10);
        if (*end != '\0' || idx < 0 || idx >= static_cast<long>(cur.size()))
          fail(walked + ": not an index of this list (0 to " + std::to_string(static_cast<long>(cur.size()) - 1) + ")");
        if (last) {
          cur[idx] = value;
        } else {
          YAML::Node next = cur[idx];
          cur.reset(next);
        }
      } else if (cur.IsMap() || cur.IsNull()) {
        if (last) {
          cur[key] = value;
        } else {
          if (!cur[key].IsDefined() || cur[key].IsNull()) cur[key] = YAML::Node(YAML::NodeType::Map);
          YAML::Node next = cur[key];
          cur.reset(next);
        }
      } else {
        fail(walked.substr(0, walked.size() - key.size() - 1) + " is a value, not a mapping or a list");
      }
    }
  }
}

Model parse_scenario(const std::string& yaml_text, const std::string& name_for_messages,
                     const ScenarioOverrides& overrides, const FileReaders& readers) {
  // A message about an overridden key must not blame the file alone.
  const std::string name =
      overrides.set.empty() && overrides.seed < 0 ? name_for_messages : name_for_messages + " (with --set/--seed)";
  return detail::parse_document(
      yaml_text, name, [&](const YAML::Node& root, const Reader& r) { return build(root, r, overrides); }, &readers);
}

Model load_scenario(const std::string& path, const ScenarioOverrides& overrides, const FileReaders& readers) {
  return parse_scenario(detail::read_config_file(path, "scenario file"), path, overrides, readers);
}

std::vector<std::pair<std::string, std::string>> model_fields(const Model& model) {
  using detail::shortest_str;
  Model m = model;  // archives take mutable references (one field list reads and writes)
  std::vector<std::pair<std::string, std::string>> out;
  RobotDefaults unused;  // resolved into every robot: not a field of the model
  detail::FlattenArchive fields(out, "");
  describe_scenario(fields, m, unused);
  auto add = [&](const std::string& path, const std::string& value) { out.emplace_back(path, value); };
  auto num = [&](const std::string& path, double v) { add(path, shortest_str(v)); };
  auto funnel = [&](const std::string& path, const control::Funnel& f) {
    for (const auto& [side, b] :
         {std::pair<const char*, control::ExponentialBound>{"upper", f.upper}, {"lower", f.lower}}) {
      num(path + "." + side + ".initial", b.initial);
      num(path + "." + side + ".final", b.final);
      num(path + "." + side + ".rate", b.rate);
    }
  };
  // The law each robot runs, as derived from all of the above.
  for (int i = 0; i < m.n(); ++i) {
    const control::RobotLawConfig& law = m.robots[i].law;
    const std::string l = robot_path(i) + ".law";
    add(l + ".role", law.role == control::Role::driver ? "driver" : "follower");
    add(l + ".variant", law.variant == control::Variant::bearing ? "bearing" : "position");
    add(l + ".s", std::to_string(law.s));
    num(l + ".d", law.d);
    num(l + ".eps", law.eps);
    num(l + ".wbar", law.wbar);
    num(l + ".guard_margin", law.guard_margin);
    num(l + ".radial_des", law.radial_des);
    num(l + ".alpha_des", law.alpha_des);
    funnel(l + ".radial_funnel", law.radial_funnel);
    funnel(l + ".alpha_funnel", law.alpha_funnel);
    add(l + ".heading_loop", law.heading_loop ? "true" : "false");
    funnel(l + ".heading_funnel", law.heading_funnel);
  }
  // Renderer settings the command line gives (not keys of the file).
  add("camera.rasterizer_threads", std::to_string(m.vision.renderer.rasterizer_threads));
  add("camera.shader_regions", m.vision.renderer.shader_regions ? "true" : "false");
  return out;
}

std::string resolved_scenario_yaml(const Model& model) {
  Model m = model;
  detail::ShortestEmitter e;
  for (const std::string& o : m.overrides) e << YAML::Comment("enclose run ... " + o) << YAML::Newline;
  e << YAML::BeginMap;
  RobotDefaults unused;
  detail::WriteArchive<detail::ShortestEmitter> fields(e);
  describe_scenario(fields, m, unused);
  e << YAML::EndMap;
  return std::string(e.c_str()) + "\n";
}

}  // namespace enclose::sim
