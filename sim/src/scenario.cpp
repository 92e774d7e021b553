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
#include "config_archive.hpp"
#include "yaml_reader.hpp"

namespace enclose::sim {

double parse_scalar_expression(const std::string& text) {
  std::string s;
  for (char c : text)
    if (!std::isspace(static_cast<unsigned char>(c))) s += c;
  if (s.empty()) throw std::invalid_argument("empty");
  double scale = 1.0;
  auto ends_with = [&](const std::string& suf) {
    return s.size() >= suf.size() && s.compare(s.size() - suf.size(), suf.size(), suf) == 0;
  };
  if (ends_with("deg")) {
    scale = M_PI / 180.0;
    s.resize(s.size() - 3);
  }
  double sign = 1.0;
  std::size_t pos = 0;
  if (pos < s.size() && (s[pos] == '-' || s[pos] == '+')) {
    if (s[pos] == '-') sign = -1.0;
    ++pos;
  }
  // factor (('*' | '/') factor)*, factor = number | "pi"
  double value = 1.0;
  char op = '*';
  bool any = false;
  while (pos <= s.size()) {
    double f;
    if (s.compare(pos, 2, "pi") == 0) {
      f = M_PI;
      pos += 2;
    } else {
      const char* begin = s.c_str() + pos;
      char* end = nullptr;
      f = std::strtod(begin, &end);
      if (end == begin) throw std::invalid_argument("not a number");
      pos += static_cast<std::size_t>(end - begin);
    }
    value = op == '*' ? value * f : value / f;
    any = true;
    if (pos == s.size()) break;
    if (s[pos] != '*' && s[pos] != '/') throw std::invalid_argument("unexpected character");
    op = s[pos++];
  }
  if (!any) throw std::invalid_argument("empty");
  return sign * value * scale;
}

namespace {

void read_vision_loop(const detail::Reader& r, const YAML::Node& meas, VisionLoopSpec& v, int robots) {
  // measurement's own keys were allowed by the caller: the loop's fields sit beside them.
  detail::ReadArchive loop(r, meas, "measurement");
  describe(loop, v);
  if (!(v.link_timeout > v.link_latency))
    r.fail("measurement.link.timeout", detail::num_str(v.link_timeout), "must be > measurement.link.latency");
  if (const YAML::Node faults = meas["faults"]; faults.IsDefined()) {
    if (!faults.IsSequence()) r.fail("measurement.faults", detail::show(faults), "must be a list");
    for (std::size_t k = 0; k < faults.size(); ++k) {
      const std::string fp = "measurement.faults[" + std::to_string(k) + "]";
      VisionFault fault;
      fault.to = NAN;  // absent: the fault lasts from `from` to `from` (one instant)
      double robot = 1;
      detail::ReadArchive::read(r, faults[k], fp, [&](auto& a) {
        a.number("robot", robot);
        describe(a, fault);
      });
      if (robot != std::floor(robot) || robot < 1 || robot > robots)
        r.fail(fp + ".robot", detail::num_str(robot), "must be a robot number from 1 to " + std::to_string(robots));
      fault.robot = static_cast<int>(robot) - 1;
      if (std::isnan(fault.to)) fault.to = fault.from;
      if (!(fault.to >= fault.from)) r.fail(fp + ".to", detail::num_str(fault.to), "must be >= from");
      v.faults.push_back(fault);
    }
  }
}

}  // namespace

namespace {

using detail::num_str;
using detail::Reader;
using detail::show;

Bounds read_bounds(const Reader& r, const YAML::Node& n, const std::string& path, Bounds base) {
  detail::read_fields(r, n, path, base);
  return base;
}

control::Gains read_gains(const Reader& r, const YAML::Node& n, const std::string& path, control::Gains g) {
  detail::read_fields(r, n, path, g);
  return g;
}

FunnelSpec read_funnel(const Reader& r, const YAML::Node& n, const std::string& path, FunnelSpec f) {
  detail::read_fields(r, n, path, f);
  return f;
}

TargetMotion read_motion(const Reader& r, const YAML::Node& n, const std::string& path) {
  TargetMotion m;
  if (!n.IsDefined()) return m;
  r.require_map(n, path);
  const std::string type = r.text(n, path, "type", "stationary");
  const std::string tp = Reader::join(path, "type");
  if (type == "stationary") {
    r.allow_only(n, path, {"type", "start"});
    m.type = TargetMotion::Type::stationary;
  } else if (type == "constant_velocity") {
    r.allow_only(n, path, {"type", "start", "velocity"});
    m.type = TargetMotion::Type::constant_velocity;
  } else if (type == "sine_drift") {
    r.allow_only(n, path, {"type", "start", "velocity", "amplitude", "omega"});
    m.type = TargetMotion::Type::sine_drift;
  } else if (type == "circle") {
    r.allow_only(n, path, {"type", "center", "radius", "omega", "phase"});
    m.type = TargetMotion::Type::circle;
  } else if (type == "waypoints") {
    r.allow_only(n, path, {"type", "points", "speed"});
    m.type = TargetMotion::Type::waypoints;
  } else {
    r.fail(tp, "'" + type + "'", "must be one of stationary, constant_velocity, sine_drift, circle, waypoints");
  }
  m.start = r.vec2(n, path, "start", m.start);
  m.velocity = r.vec2(n, path, "velocity", m.velocity);
  m.amplitude = r.number(n, path, "amplitude", 0.0);
  m.omega = r.number(n, path, "omega", 0.0);
  m.center = r.vec2(n, path, "center", m.center);
  m.radius = r.number(n, path, "radius", 0.0);
  m.phase = r.number(n, path, "phase", 0.0);
  m.speed = r.number(n, path, "speed", 0.0);
  if (m.type == TargetMotion::Type::sine_drift && m.omega == 0.0)
    r.fail(Reader::join(path, "omega"), "0", "must be nonzero for sine_drift");
  if (m.type == TargetMotion::Type::circle) {
    if (!(m.radius > 0)) r.fail(Reader::join(path, "radius"), num_str(m.radius), "must be > 0");
    m.start = m.position(0.0);
  }
  if (m.type == TargetMotion::Type::waypoints) {
    const YAML::Node pts = n["points"];
    const std::string pp = Reader::join(path, "points");
    if (!pts.IsSequence() || pts.size() < 2) r.fail(pp, show(pts), "must be a list of at least 2 points [x, y]");
    for (std::size_t i = 0; i < pts.size(); ++i)
      m.points.emplace_back(r.vector(pts[i], pp + "[" + std::to_string(i) + "]", 2));
    if (!(m.speed > 0)) r.fail(Reader::join(path, "speed"), num_str(m.speed), "must be > 0");
    m.start = m.points.front();
  }
  return m;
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

std::string robot_path(int i) { return "robots.list[" + std::to_string(i) + "]"; }

int infer_direction(const Model& m, const std::vector<BearingMeasurement>& meas, bool& ok) {
  for (int s : {-1, +1}) {
    bool all = true;
    for (int i = 0; i + 1 < m.n(); ++i) all = all && control::separation_angle(meas[i].phi, meas[i + 1].phi, s) > 0;
    if (all) {
      ok = true;
      return s;
    }
  }
  ok = false;
  return -1;
}

// Remark 6 needs e_theta(0) = theta(0) - theta_des(0) inside the heading funnel, as
// Assumption 1 does for the angles: the law at t = 0 on the true geometry says where
// each robot should be heading.
void check_initial_heading(const Reader& r, const Model& m, const std::vector<BearingMeasurement>& meas0,
                           const YAML::Node& list) {
  for (int i = 0; i < m.n(); ++i) {
    const RobotSpec& rs = m.robots[i];
    control::LawInput in;
    in.phi = meas0[i].phi;
    in.beta = meas0[i].beta;
    in.heading = rs.initial_pose.z();
    in.vhat = rs.vhat0;
    if (i + 1 < m.n()) in.phi_next = meas0[i + 1].phi;
    const control::LawOutput out = control::enclosing_law(rs.law, in);
    const double e = out.heading_terms.e_theta, bound = out.heading_funnel.upper;
    if (!(std::abs(e) < bound))
      r.fail_initial(robot_path(i) + ".pose", show(list[i]["pose"]),
                     "robot " + std::to_string(i + 1) + ": e_theta(0) = " + num_str(e) + " rad is outside (-" +
                         num_str(bound) + ", " + num_str(bound) +
                         "); theta_des(0) = " + num_str(out.heading_terms.theta_des) +
                         " rad (Remark 6: the heading starts inside its funnel)");
  }
}

// Remark 6: the heading loop and its funnel. At d = 0 it is the only law there is (G of
// (3) is singular); for any other d it is asked for with controller.heading_loop.
void read_heading_loop(const Reader& r, const YAML::Node& root, Model& m, const std::string& law) {
  const YAML::Node ctl = root["controller"];
  const bool axle = m.sensor_offset == 0.0;
  const bool asked = ctl.IsDefined() && ctl["heading_loop"].IsDefined();
  m.heading_loop = asked ? r.boolean(ctl, "controller", "heading_loop", false) : axle;
  if (axle && !m.heading_loop)
    r.fail("controller.heading_loop", "false",
           "robots.sensor_offset: 0 needs the heading loop of Remark 6 (G of (3) is singular at d = 0)");
  if (m.heading_loop && m.variant != control::Variant::bearing)
    r.fail("controller.heading_loop", "true",
           "Remark 6 is built on the bearing law: needs controller.law: bearing, not " + law);
  const YAML::Node fun = root["funnels"];
  if (!fun.IsDefined() || !fun["theta"].IsDefined()) return;
  const YAML::Node th = fun["theta"];
  if (!m.heading_loop)
    r.fail("funnels.theta", "",
           "only with the heading loop (robots.sensor_offset: 0 or controller.heading_loop: true)");
  r.allow_only(th, "funnels.theta", {"initial", "final", "rate"});
  FunnelSpec& f = m.heading_funnel;
  f.initial_upper = r.number(th, "funnels.theta", "initial", f.initial_upper);
  f.initial_lower = f.initial_upper;
  f.final = r.number(th, "funnels.theta", "final", f.final);
  f.rate = r.number(th, "funnels.theta", "rate", f.rate);
  // The bound keeps cos(e_theta) > 0 in v = |u_id| / cos(e_theta) (Remark 6: <= pi/2).
  if (!(f.initial_upper > 0 && f.initial_upper <= M_PI / 2))
    r.fail("funnels.theta.initial", num_str(f.initial_upper), "must be in (0, pi/2] rad (Remark 6: cos(e_theta) > 0)");
  if (!(f.final > 0 && f.final <= f.initial_upper))
    r.fail("funnels.theta.final", num_str(f.final),
           "must be in (0, initial = " + num_str(f.initial_upper) + "] rad (funnels are non-increasing)");
  if (!(f.rate >= 0 && std::isfinite(f.rate)))
    r.fail("funnels.theta.rate", num_str(f.rate), "must be >= 0 (funnels may not grow)");
}

// `target:` (radius, motion).
void read_target(const Reader& r, const YAML::Node& root, Model& m) {
  const YAML::Node target = root["target"];
  if (target.IsDefined()) r.allow_only(target, "target", {"radius", "motion"});
  m.target_radius = target.IsDefined() ? r.number(target, "target", "radius", 1.0) : 1.0;
  if (!(m.target_radius > 0)) r.fail("target.radius", num_str(m.target_radius), "must be > 0 m");
  if (target.IsDefined()) m.target = read_motion(r, target["motion"], "target.motion");
}

// `controller:`; returns the law's name as written (the messages quote it).
std::string read_controller(const Reader& r, const YAML::Node& root, Model& m) {
  const YAML::Node ctl = root["controller"];
  std::string law = "bearing";
  if (ctl.IsDefined()) {
    r.allow_only(ctl, "controller", {"law", "precision", "eps", "wbar", "guard_margin", "heading_loop"});
    law = r.text(ctl, "controller", "law", law);
    m.precision = r.boolean(ctl, "controller", "precision", true);
    m.eps = r.number(ctl, "controller", "eps", m.eps);
    m.wbar = r.number(ctl, "controller", "wbar", m.wbar);
    m.guard_margin = r.number(ctl, "controller", "guard_margin", m.guard_margin);
  }
  if (law == "bearing") {
    m.variant = control::Variant::bearing;
  } else if (law == "position") {
    m.variant = control::Variant::position;
  } else {
    r.fail("controller.law", "'" + law + "'", "must be bearing (laws 18-21) or position (Remark 7)");
  }
  if (!(m.eps > 0)) r.fail("controller.eps", num_str(m.eps), "must be > 0");
  if (!(m.wbar > 0)) r.fail("controller.wbar", num_str(m.wbar), "must be > 0");
  if (!(m.guard_margin > 0 && m.guard_margin < 0.5))
    r.fail("controller.guard_margin", num_str(m.guard_margin), "must be in (0, 0.5), a fraction of a funnel side");
  return law;
}

const char* radial_key_of(const Model& m) { return m.variant == control::Variant::bearing ? "beta" : "rho"; }

// `funnels:` beta (or rho) and alpha; theta is the heading loop's (read_heading_loop).
void read_funnels(const Reader& r, const YAML::Node& root, Model& m, const std::string& law) {
  const bool bearing = m.variant == control::Variant::bearing;
  const char* radial_key = radial_key_of(m);
  const YAML::Node fun = root["funnels"];
  m.radial_funnel.final = bearing ? 0.005 : 0.05;
  m.alpha_funnel.final = 0.012;
  if (fun.IsDefined()) {
    r.allow_only(fun, "funnels", {"beta", "alpha", "rho", "theta"});
    if (fun[bearing ? "rho" : "beta"].IsDefined())
      r.fail(std::string("funnels.") + (bearing ? "rho" : "beta"), "",
             std::string("does not apply to the ") + law + " law");
    m.radial_funnel = read_funnel(r, fun[radial_key], std::string("funnels.") + radial_key, m.radial_funnel);
    m.alpha_funnel = read_funnel(r, fun["alpha"], "funnels.alpha", m.alpha_funnel);
  }
}

// `robots:`: the shared settings, the defaults, each robot's bounds, gains and law, and the
// bounds every robot's funnels must fit in.
// What robots.defaults gives a robot that does not say.
struct RobotDefaults {
  Bounds radial;
  Bounds alpha{M_PI / 6, 2 * M_PI / 5, 11 * M_PI / 24};
  control::Gains gains{2.0, 5.0, 15.0, 0.01};
  double vhat0 = 0.0;
};

// robots.list[i]: its pose, estimate, bounds and gains, checked, and the law they make
// with the model's shared settings (controller, funnels, heading loop).
RobotSpec read_robot(const Reader& r, const YAML::Node& e, int i, int n, const Model& m, const std::string& law,
                     const RobotDefaults& defaults) {
  const bool bearing = m.variant == control::Variant::bearing;
  const char* radial_key = radial_key_of(m);
  const std::string rp = robot_path(i);
  r.allow_only(e, rp, {"pose", "vhat0", "beta", "alpha", "rho", "gains"});
  RobotSpec spec;
  if (!e["pose"].IsDefined()) r.fail(rp + ".pose", "", "missing (required): [x, y, theta]");
  spec.initial_pose = r.vector(e["pose"], rp + ".pose", 3);
  spec.vhat0 = r.number(e, rp, "vhat0", defaults.vhat0);
  if (!(spec.vhat0 >= 0)) r.fail(rp + ".vhat0", num_str(spec.vhat0), "must be >= 0 (an estimate of a speed bound)");
  if (e[bearing ? "rho" : "beta"].IsDefined())
    r.fail(rp + "." + (bearing ? "rho" : "beta"), "", std::string("does not apply to the ") + law + " law");
  spec.radial = read_bounds(r, e[radial_key], rp + "." + radial_key, defaults.radial);
  if (i == n - 1 && e["alpha"].IsDefined())
    r.fail(rp + ".alpha", "", "robot n (the driver) has no controlled pair; alpha_{n,1} is implied by (10)");
  // The driver has no controlled pair: its alpha bounds stay unset (zero), whatever the
  // defaults say, so that a model and its resolved config agree field by field.
  if (i + 1 < n) spec.alpha = read_bounds(r, e["alpha"], rp + ".alpha", defaults.alpha);
  spec.law.gains = read_gains(r, e["gains"], rp + ".gains", defaults.gains);
  const control::Gains& g = spec.law.gains;
  // Name the key where the bad gain was written: the robot's entry or the defaults.
  auto gain_path = [&](const char* key) {
    return (e["gains"].IsDefined() && e["gains"][key].IsDefined() ? rp + ".gains." : "robots.defaults.gains.") +
           std::string(key);
  };
  const std::string who_g = "robot " + std::to_string(i + 1) + ": must be > 0";
  if (!(g.k1 > 0)) r.fail(gain_path("k1"), num_str(g.k1), who_g);
  if (!(g.k2 > 0)) r.fail(gain_path("k2"), num_str(g.k2), who_g);
  if (!(g.gamma > 0)) r.fail(gain_path("gamma"), num_str(g.gamma), who_g);
  if (!(g.sigma > 0)) r.fail(gain_path("sigma"), num_str(g.sigma), who_g);
  if (!(g.k3 > 0)) r.fail(gain_path("k3"), num_str(g.k3), who_g);

  // Safety bounds: (7) and (11)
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
  spec.law.role = i == n - 1 ? control::Role::driver : control::Role::follower;
  spec.law.variant = m.variant;
  spec.law.d = m.sensor_offset;
  spec.law.eps = m.eps;
  spec.law.wbar = m.wbar;
  spec.law.guard_margin = m.guard_margin;
  spec.law.radial_des = spec.radial.desired;
  spec.law.alpha_des = spec.alpha.desired;
  spec.law.radial_funnel = make_funnel(m.radial_funnel, spec.radial, m.precision);
  if (i + 1 < n) spec.law.alpha_funnel = make_funnel(m.alpha_funnel, spec.alpha, m.precision);
  spec.law.heading_loop = m.heading_loop;
  if (m.heading_loop) {
    // Remark 8 holds the heading at its feasibility bound, as the others at their safety bounds.
    const double h0 = m.heading_funnel.initial_upper;
    spec.law.heading_funnel = m.precision ? control::Funnel{{h0, m.heading_funnel.final, m.heading_funnel.rate},
                                                            {h0, m.heading_funnel.final, m.heading_funnel.rate}}
                                          : control::Funnel::constant(h0, h0);
  }
  const std::string who = "robot " + std::to_string(i + 1);
  check_funnel(r, spec.law.radial_funnel, spec.radial, who, std::string("funnels.") + radial_key, radial_key);
  if (i < n - 1) check_funnel(r, spec.law.alpha_funnel, spec.alpha, who, "funnels.alpha", "alpha");
  return spec;
}

void read_robots(const Reader& r, const YAML::Node& root, Model& m, const std::string& law) {
  const bool bearing = m.variant == control::Variant::bearing;
  const char* radial_key = radial_key_of(m);
  const YAML::Node robots = root["robots"];
  if (!robots.IsDefined()) r.fail("robots", "", "missing (required)");
  r.allow_only(robots, "robots", {"sensor_offset", "safety_radius", "max_speed", "max_turn_rate", "defaults", "list"});
  m.sensor_offset = r.number(robots, "robots", "sensor_offset", 0.2);
  if (!std::isfinite(m.sensor_offset))
    r.fail("robots.sensor_offset", num_str(m.sensor_offset), "must be a finite distance [m]");
  read_heading_loop(r, root, m, law);
  m.robot_radius = r.number(robots, "robots", "safety_radius", 0.5);
  if (!(m.robot_radius >= 0)) r.fail("robots.safety_radius", num_str(m.robot_radius), "must be >= 0 m");
  if (robots["max_speed"].IsDefined()) {
    m.max_speed = r.number(robots, "robots", "max_speed", 0.0);
    if (!(m.max_speed > 0)) r.fail("robots.max_speed", num_str(m.max_speed), "must be > 0 m/s");
  }
  if (robots["max_turn_rate"].IsDefined()) {
    m.max_turn_rate = r.number(robots, "robots", "max_turn_rate", 0.0);
    if (!(m.max_turn_rate > 0)) r.fail("robots.max_turn_rate", num_str(m.max_turn_rate), "must be > 0 rad/s");
  }

  RobotDefaults defaults;
  defaults.radial = bearing ? Bounds{7 * M_PI / 180, M_PI / 9, M_PI / 6} : Bounds{2.0, 3.0, 6.0};
  const YAML::Node defs = robots["defaults"];
  if (defs.IsDefined()) {
    r.allow_only(defs, "robots.defaults", {"beta", "alpha", "rho", "gains", "vhat0"});
    if (defs[bearing ? "rho" : "beta"].IsDefined())
      r.fail(std::string("robots.defaults.") + (bearing ? "rho" : "beta"), "",
             std::string("does not apply to the ") + law + " law");
    defaults.radial = read_bounds(r, defs[radial_key], std::string("robots.defaults.") + radial_key, defaults.radial);
    defaults.alpha = read_bounds(r, defs["alpha"], "robots.defaults.alpha", defaults.alpha);
    defaults.gains = read_gains(r, defs["gains"], "robots.defaults.gains", defaults.gains);
    defaults.vhat0 = r.number(defs, "robots.defaults", "vhat0", defaults.vhat0);
  }
  const YAML::Node list = robots["list"];
  if (!list.IsSequence()) r.fail("robots.list", show(list), "must be a list of robots");
  const int n = static_cast<int>(list.size());
  if (n < 2) r.fail("robots.list", std::to_string(n) + " robot(s)", "needs n >= 2 robots");
  for (int i = 0; i < n; ++i) m.robots.push_back(read_robot(r, list[i], i, n, m, law, defaults));
  const Bounds closing = m.closing_alpha();
  if (!(closing.min > 0))
    r.fail("robots.list[*].alpha.max", "sum " + num_str(2 * M_PI - closing.min),
           "must be < 2 pi: the implied lower bound of alpha_{n,1} = 2 pi - sum alpha_max is " + num_str(closing.min) +
               " rad, not positive (eq. after (10))");
}

// `simulation:` and the command line's --mode and --rtol.
void read_simulation(const Reader& r, const YAML::Node& root, Model& m, const ScenarioOverrides& ov) {
  const YAML::Node sim = root["simulation"];
  IntegratorSpec& it = m.integrator;
  detail::read_fields(r, sim, "simulation", it);
  if (it.heading_substeps > 1 && !m.heading_loop)
    r.fail("simulation.heading_substeps", num_str(it.heading_substeps),
           "only with the heading loop (Remark 6: sensor_offset 0 or controller.heading_loop)");
  if (!ov.mode.empty()) {
    // --mode goes through the same field list (names and message) as the file's key.
    YAML::Node mode_override;
    mode_override["mode"] = ov.mode;
    detail::read_fields(r, mode_override, "simulation", it);
  }
  if (ov.rtol > 0) it.rtol = ov.rtol;
  if (it.heading_substeps > 1 && it.mode != TimeMode::sampled)
    r.fail("simulation.heading_substeps", std::to_string(it.heading_substeps),
           "needs simulation.mode: sampled (continuous time closes the heading loop at every stage)");
  if (!(it.rtol > 0 && it.rtol < 1)) r.fail("simulation.rtol", num_str(it.rtol), "must be in (0, 1)");
}

// `measurement:`: the source (ideal with its noise, or the camera loop), the seed.
void read_measurement(const Reader& r, const YAML::Node& root, Model& m) {
  const IntegratorSpec& it = m.integrator;
  const std::string mode = it.mode == TimeMode::continuous ? "continuous" : "sampled";
  const YAML::Node meas = root["measurement"];
  if (meas.IsDefined()) {
    detail::KeyArchive vision_keys;
    describe(vision_keys, m.vision.loop);
    vision_keys.keys.push_back("faults");
    std::vector<const char*> keys{"source", "noise", "seed"};
    keys.insert(keys.end(), vision_keys.keys.begin(), vision_keys.keys.end());
    r.allow_only(meas, "measurement", keys);
    const std::string src = r.text(meas, "measurement", "source", "ideal");
    if (src == "vision")
      m.measurement = MeasurementKind::vision;
    else if (src != "ideal")
      r.fail("measurement.source", "'" + src + "'", "must be ideal or vision");
    if (m.measurement == MeasurementKind::vision) {
      read_vision_loop(r, meas, m.vision.loop, m.n());
    } else {
      for (const char* k : vision_keys.keys)
        if (meas[k].IsDefined()) r.fail(std::string("measurement.") + k, "", "only with measurement.source: vision");
    }
    detail::read_fields(r, meas["noise"], "measurement.noise", m.noise);
    const YAML::Node seed = meas["seed"];
    if (seed.IsDefined()) {
      long long sv;
      if (!seed.IsScalar() || !YAML::convert<long long>::decode(seed, sv) || sv < 0)
        r.fail("measurement.seed", show(seed), "must be a non-negative integer");
      m.seed = static_cast<std::uint64_t>(sv);
    }
  }
  if (m.measurement == MeasurementKind::vision) {
    if (it.mode != TimeMode::sampled)
      r.fail("simulation.mode", mode,
             "measurement.source: vision needs simulation.mode: sampled (one camera frame per control tick)");
    if (m.noise.any())
      r.fail("measurement.noise", "", "is for the ideal source; vision has encoder_noise and its own images");
    if (m.variant != control::Variant::bearing)
      r.fail("controller.law", "position", "measurement.source: vision measures bearings: needs law: bearing");
  }
  if (m.noise.any() && it.mode == TimeMode::continuous)
    r.fail("measurement.noise", "",
           "needs simulation.mode: sampled (noise drawn at every integrator stage breaks error control)");
}

// `direction:` (-1, +1 or auto, inferred from the layout); returns the true
// measurements at t = 0 it was judged on.
std::vector<BearingMeasurement> resolve_direction(const Reader& r, const YAML::Node& root, Model& m) {
  const Eigen::Vector2d p0 = m.target.position(0.0);
  std::vector<BearingMeasurement> meas0;
  for (const RobotSpec& rs : m.robots) meas0.push_back(true_measurement(m, rs.initial_pose, p0));
  const YAML::Node dir = root["direction"];
  const std::string dir_text = dir.IsDefined() && dir.IsScalar() ? dir.Scalar() : "";
  if (!dir.IsDefined())
    r.fail("direction", "", "missing: must be -1, +1 or auto (NOTES.md: the convention s is never assumed)");
  if (dir_text == "auto") {
    bool ok;
    m.s = infer_direction(m, meas0, ok);
    m.s_inferred = true;
    if (!ok)
      r.fail(
          "direction", "auto",
          "no s in {-1, +1} makes every initial alpha_{i,i+} positive; relabel the robots in order around the target");
  } else if (dir_text == "-1" || dir_text == "1" || dir_text == "+1") {
    m.s = dir_text == "-1" ? -1 : 1;
  } else {
    r.fail("direction", show(dir), "must be -1, +1 or auto");
  }
  for (RobotSpec& rs : m.robots) rs.law.s = m.s;
  return meas0;
}

// Assumption 1 at t = 0, on the funnel at t = 0 (which lies inside the safety bounds).
void check_initial_layout(const Reader& r, const YAML::Node& root, const Model& m,
                          const std::vector<BearingMeasurement>& meas0) {
  const bool bearing = m.variant == control::Variant::bearing;
  const char* radial_key = radial_key_of(m);
  const YAML::Node list = root["robots"]["list"];
  const int n = m.n();
  const Bounds closing = m.closing_alpha();
  for (int i = 0; i < n; ++i) {
    const RobotSpec& rs = m.robots[i];
    const BearingMeasurement& me = meas0[i];
    const std::string who = "robot " + std::to_string(i + 1);
    if (!me.valid)
      r.fail_initial(robot_path(i) + ".pose", show(list[i]["pose"]),
                     who + ": its sensor is inside the target disk at t = 0");
    const double value = bearing ? me.beta : me.rho;
    const control::FunnelValue f = rs.law.radial_funnel.evaluate(0.0);
    const double lo = rs.radial.desired - f.lower, hi = rs.radial.desired + f.upper;
    if (!(value > lo && value < hi)) {
      const double by = value <= lo ? lo - value : value - hi;
      r.fail_initial(robot_path(i) + ".pose", show(list[i]["pose"]),
                     who + ": " + radial_key + "(0) = " + num_str(value) + " is outside (" + num_str(lo) + ", " +
                         num_str(hi) + ") by " + num_str(by) + " (Assumption 1)");
    }
  }
  double sum_alpha = 0.0;
  for (int i = 0; i + 1 < n; ++i) {
    const RobotSpec& rs = m.robots[i];
    const double a = control::separation_angle(meas0[i].phi, meas0[i + 1].phi, m.s);
    sum_alpha += a;
    const control::FunnelValue f = rs.law.alpha_funnel.evaluate(0.0);
    const double lo = rs.alpha.desired - f.lower, hi = rs.alpha.desired + f.upper;
    if (!(a > lo && a < hi)) {
      const double by = a <= lo ? lo - a : a - hi;
      r.fail_initial(robot_path(i) + ".pose", show(list[i]["pose"]),
                     "pair (" + std::to_string(i + 1) + "," + std::to_string(i + 2) + "): alpha(0) = " + num_str(a) +
                         " rad is outside (" + num_str(lo) + ", " + num_str(hi) + ") by " + num_str(by) +
                         " rad (Assumption 1, s = " + std::to_string(m.s) + ")");
    }
  }
  if (m.heading_loop) check_initial_heading(r, m, meas0, list);
  const double a_closing = 2 * M_PI - sum_alpha;
  if (!(a_closing > closing.min && a_closing < closing.max))
    r.fail_initial(robot_path(n - 1) + ".pose", show(list[n - 1]["pose"]),
                   "pair (" + std::to_string(n) + ",1): alpha(0) = " + num_str(a_closing) +
                       " rad is outside its implied bounds (" + num_str(closing.min) + ", " + num_str(closing.max) +
                       ") (Assumption 1, eq. (10))");
}

Model build_model(const YAML::Node& root, const Reader& r, const ScenarioOverrides& ov) {
  r.allow_only(root, "",
               {"name", "description", "duration", "direction", "target", "robots", "controller", "funnels",
                "simulation", "measurement", "camera", "scene"});
  Model m;
  m.source_file = r.file();
  m.name = r.text(root, "", "name", "scenario");
  m.description = r.text(root, "", "description", "");
  m.duration = ov.duration > 0 ? ov.duration : r.number(root, "", "duration", 60.0);
  if (!(m.duration > 0)) r.fail("duration", num_str(m.duration), "must be > 0 s");

  read_target(r, root, m);
  const std::string law = read_controller(r, root, m);
  read_funnels(r, root, m, law);
  read_robots(r, root, m, law);
  read_simulation(r, root, m, ov);
  read_measurement(r, root, m);
  const std::vector<BearingMeasurement> meas0 = resolve_direction(r, root, m);
  check_initial_layout(r, root, m, meas0);
  const VisionLoopSpec loop = m.vision.loop;
  m.vision = detail::read_vision(r, root, std::filesystem::path(r.file()).parent_path().string());
  m.vision.loop = loop;
  if (m.measurement == MeasurementKind::vision) {
    try {
      check_field_of_view(m);
    } catch (const std::invalid_argument& e) { r.fail("camera", "", e.what()); }
  }
  if (root["scene"].IsDefined()) {
    YAML::Emitter scene;
    scene << root["scene"];
    m.scene_yaml = scene.c_str();
  }
  return m;
}

// robots.generate: {count, layout: ring | box | random, radius: [a, b], heading: random |
// tangent, seed}: draws robot poses around the target's start until one layout meets
// Assumption 1 (and Remark 6's heading condition) at t = 0, by rejection, each draw read
// and validated exactly as a written robots.list is.
Model generate_initial_conditions(YAML::Node root, const Reader& r, const ScenarioOverrides& ov) {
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
      Model m = build_model(root, r, ov);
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
  if (ov.seed >= 0) {
    root["measurement"]["seed"] = ov.seed;
    if (root["robots"].IsMap() && root["robots"]["generate"].IsDefined()) root["robots"]["generate"]["seed"] = ov.seed;
  }
  Model m = root["robots"].IsMap() && root["robots"]["generate"].IsDefined() ? generate_initial_conditions(root, r, ov)
                                                                             : build_model(root, r, ov);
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
    } catch (const YAML::Exception& e) { fail("the value is not valid YAML (" + perception::printable(e.msg) + ")"); }
    if (const auto dup = perception::find_duplicate_key(value)) fail("the value gives " + dup->path + " twice");
    if (perception::invalid_utf8_offset(item)) fail("not UTF-8 text");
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
                     const ScenarioOverrides& overrides) {
  // A message about an overridden key must not blame the file alone.
  const std::string name =
      overrides.set.empty() && overrides.seed < 0 ? name_for_messages : name_for_messages + " (with --set/--seed)";
  return detail::parse_document(yaml_text, name,
                                [&](const YAML::Node& root, const Reader& r) { return build(root, r, overrides); });
}

Model load_scenario(const std::string& path, const ScenarioOverrides& overrides) {
  return parse_scenario(detail::read_config_file(path, "scenario file"), path, overrides);
}

namespace {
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
    e_.Write(detail::shortest_str(x));
    return *this;
  }
  const char* c_str() const { return e_.c_str(); }

 private:
  YAML::Emitter e_;
};

/// `key: {fields}` on one line, from the struct's field list.
template <class T>
void emit_flow(ShortestEmitter& e, const char* key, const T& s) {
  T copy = s;
  detail::WriteArchive<ShortestEmitter> w(e);
  w.group(key, [&](auto& a) { describe(a, copy); });
}
void emit_vec(ShortestEmitter& e, const Eigen::VectorXd& v) {
  e << YAML::Flow << YAML::BeginSeq;
  for (Eigen::Index i = 0; i < v.size(); ++i) e << v[i];
  e << YAML::EndSeq;
}
const char* motion_name(TargetMotion::Type t) {
  switch (t) {
    case TargetMotion::Type::stationary:
      return "stationary";
    case TargetMotion::Type::constant_velocity:
      return "constant_velocity";
    case TargetMotion::Type::sine_drift:
      return "sine_drift";
    case TargetMotion::Type::circle:
      return "circle";
    case TargetMotion::Type::waypoints:
      return "waypoints";
  }
  return "stationary";
}
}  // namespace

std::vector<std::pair<std::string, std::string>> model_fields(const Model& m) {
  using detail::flatten_fields;
  using detail::shortest_str;
  std::vector<std::pair<std::string, std::string>> out;
  auto add = [&](const std::string& path, const std::string& value) { out.emplace_back(path, value); };
  auto num = [&](const std::string& path, double v) { add(path, shortest_str(v)); };
  auto vec = [&](const std::string& path, const auto& v) {
    for (Eigen::Index k = 0; k < v.size(); ++k) num(path + "[" + std::to_string(k) + "]", v[k]);
  };
  auto funnel = [&](const std::string& path, const control::Funnel& f) {
    for (const auto& [side, b] :
         {std::pair<const char*, control::ExponentialBound>{"upper", f.upper}, {"lower", f.lower}}) {
      num(path + "." + side + ".initial", b.initial);
      num(path + "." + side + ".final", b.final);
      num(path + "." + side + ".rate", b.rate);
    }
  };
  add("name", m.name);
  add("description", m.description);
  num("duration", m.duration);
  add("direction", std::to_string(m.s));
  num("target.radius", m.target_radius);
  const TargetMotion& t = m.target;
  add("target.motion.type", motion_name(t.type));
  vec("target.motion.start", t.start);
  vec("target.motion.velocity", t.velocity);
  num("target.motion.amplitude", t.amplitude);
  num("target.motion.omega", t.omega);
  vec("target.motion.center", t.center);
  num("target.motion.radius", t.radius);
  num("target.motion.phase", t.phase);
  num("target.motion.speed", t.speed);
  for (std::size_t k = 0; k < t.points.size(); ++k) vec("target.motion.points[" + std::to_string(k) + "]", t.points[k]);
  add("controller.law", m.variant == control::Variant::bearing ? "bearing" : "position");
  add("controller.precision", m.precision ? "true" : "false");
  num("controller.eps", m.eps);
  num("controller.wbar", m.wbar);
  num("controller.guard_margin", m.guard_margin);
  add("controller.heading_loop", m.heading_loop ? "true" : "false");
  flatten_fields(out, "funnels.radial", m.radial_funnel);
  flatten_fields(out, "funnels.alpha", m.alpha_funnel);
  flatten_fields(out, "funnels.theta", m.heading_funnel);
  num("robots.sensor_offset", m.sensor_offset);
  num("robots.safety_radius", m.robot_radius);
  num("robots.max_speed", m.max_speed);
  num("robots.max_turn_rate", m.max_turn_rate);
  for (int i = 0; i < m.n(); ++i) {
    const RobotSpec& r = m.robots[i];
    const std::string p = "robots.list[" + std::to_string(i) + "]";
    vec(p + ".pose", r.initial_pose);
    num(p + ".vhat0", r.vhat0);
    flatten_fields(out, p + ".radial", r.radial);
    flatten_fields(out, p + ".alpha", r.alpha);
    // The law each robot runs, as derived from all of the above.
    const control::RobotLawConfig& law = r.law;
    const std::string l = p + ".law";
    add(l + ".role", law.role == control::Role::driver ? "driver" : "follower");
    add(l + ".variant", law.variant == control::Variant::bearing ? "bearing" : "position");
    add(l + ".s", std::to_string(law.s));
    num(l + ".d", law.d);
    num(l + ".eps", law.eps);
    num(l + ".wbar", law.wbar);
    num(l + ".guard_margin", law.guard_margin);
    flatten_fields(out, l + ".gains", law.gains);
    num(l + ".radial_des", law.radial_des);
    num(l + ".alpha_des", law.alpha_des);
    funnel(l + ".radial_funnel", law.radial_funnel);
    funnel(l + ".alpha_funnel", law.alpha_funnel);
    add(l + ".heading_loop", law.heading_loop ? "true" : "false");
    funnel(l + ".heading_funnel", law.heading_funnel);
  }
  flatten_fields(out, "simulation", m.integrator);
  add("measurement.source", m.measurement == MeasurementKind::vision ? "vision" : "ideal");
  flatten_fields(out, "measurement.noise", m.noise);
  add("measurement.seed", std::to_string(m.seed));
  const VisionSpec& v = m.vision;
  flatten_fields(out, "measurement", v.loop);
  for (std::size_t k = 0; k < v.loop.faults.size(); ++k) {
    const std::string p = "measurement.faults[" + std::to_string(k) + "]";
    add(p + ".robot", std::to_string(v.loop.faults[k].robot + 1));
    flatten_fields(out, p, v.loop.faults[k]);
  }
  const perception::CameraModel& cam = v.mount.model;
  add("camera.width", std::to_string(cam.intrinsics.width));
  add("camera.height", std::to_string(cam.intrinsics.height));
  num("camera.fx", cam.intrinsics.fx);
  num("camera.fy", cam.intrinsics.fy);
  num("camera.cx", cam.intrinsics.cx);
  num("camera.cy", cam.intrinsics.cy);
  const perception::Distortion& d = cam.distortion;
  vec("camera.distortion", Eigen::Matrix<double, 5, 1>(d.k1, d.k2, d.p1, d.p2, d.k3));
  num("camera.mount_height", v.mount.height);
  num("camera.tilt", v.mount.tilt);
  num("camera.near", v.mount.near_m);
  num("camera.far", v.mount.far_m);
  add("camera.antialiasing", render::antialiasing_name(v.renderer.antialiasing));
  add("camera.backend", render::backend_name(v.renderer.backend));
  add("camera.rasterizer_threads", std::to_string(v.renderer.rasterizer_threads));
  add("camera.shader_regions", v.renderer.shader_regions ? "true" : "false");
  flatten_fields(out, "scene.degradations", v.degradations);
  num("scene.target.height", v.target.height);
  vec("scene.target.color", v.target.color);
  vec("scene.target.top_color", v.target.top_color);
  for (std::size_t k = 0; k < v.target.tags.ids.size(); ++k)
    add("scene.target.tags.ids[" + std::to_string(k) + "]", std::to_string(v.target.tags.ids[k]));
  num("scene.target.tags.size", v.target.tags.size);
  num("scene.target.tags.center_height", v.target.tags.center_height);
  num("scene.target.tags.phase", v.target.tags.phase);
  const render::RobotAppearance& ra = v.robot;
  num("scene.robots.radius", ra.radius);
  num("scene.robots.height", ra.height);
  vec("scene.robots.color", ra.color);
  vec("scene.robots.top_color", ra.top_color);
  add("scene.robots.first_tag_id", std::to_string(ra.first_tag_id));
  add("scene.robots.tags_per_robot", std::to_string(ra.tags_per_robot));
  num("scene.robots.tag_size", ra.tag_size);
  num("scene.robots.tag_center_height", ra.tag_center_height);
  vec("scene.lighting.sun_direction", v.lighting.sun_direction_W);
  num("scene.lighting.sun", v.lighting.sun);
  num("scene.lighting.ambient", v.lighting.ambient);
  vec("scene.lighting.background", v.lighting.background);
  add("scene.ground.visible", v.ground.visible ? "true" : "false");
  num("scene.ground.tile_size", v.ground.tile_size);
  vec("scene.ground.color_a", v.ground.color_a);
  vec("scene.ground.color_b", v.ground.color_b);
  for (std::size_t k = 0; k < v.clutter.size(); ++k) {
    const std::string p = "scene.clutter[" + std::to_string(k) + "]";
    vec(p + ".center", v.clutter[k].center_W);
    vec(p + ".size", v.clutter[k].size);
    num(p + ".yaw", v.clutter[k].yaw);
    vec(p + ".color", v.clutter[k].color);
  }
  return out;
}

std::string resolved_scenario_yaml(const Model& m) {
  const bool bearing = m.variant == control::Variant::bearing;
  ShortestEmitter e;
  for (const std::string& o : m.overrides) e << YAML::Comment("enclose run ... " + o) << YAML::Newline;
  e << YAML::BeginMap;
  e << YAML::Key << "name" << YAML::Value << m.name;
  if (!m.description.empty()) e << YAML::Key << "description" << YAML::Value << m.description;
  e << YAML::Key << "duration" << YAML::Value << m.duration;
  e << YAML::Key << "direction" << YAML::Value << m.s;
  if (m.s_inferred) e << YAML::Comment("inferred from the initial layout (direction: auto)");
  e << YAML::Key << "target" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "radius" << YAML::Value << m.target_radius;
  e << YAML::Key << "motion" << YAML::Value << YAML::BeginMap;
  const TargetMotion& t = m.target;
  e << YAML::Key << "type" << YAML::Value << motion_name(t.type);
  switch (t.type) {
    case TargetMotion::Type::stationary:
      e << YAML::Key << "start" << YAML::Value;
      emit_vec(e, t.start);
      break;
    case TargetMotion::Type::constant_velocity:
    case TargetMotion::Type::sine_drift:
      e << YAML::Key << "start" << YAML::Value;
      emit_vec(e, t.start);
      e << YAML::Key << "velocity" << YAML::Value;
      emit_vec(e, t.velocity);
      if (t.type == TargetMotion::Type::sine_drift)
        e << YAML::Key << "amplitude" << YAML::Value << t.amplitude << YAML::Key << "omega" << YAML::Value << t.omega;
      break;
    case TargetMotion::Type::circle:
      e << YAML::Key << "center" << YAML::Value;
      emit_vec(e, t.center);
      e << YAML::Key << "radius" << YAML::Value << t.radius << YAML::Key << "omega" << YAML::Value << t.omega
        << YAML::Key << "phase" << YAML::Value << t.phase;
      break;
    case TargetMotion::Type::waypoints:
      e << YAML::Key << "points" << YAML::Value << YAML::BeginSeq;
      for (const auto& p : t.points) emit_vec(e, p);
      e << YAML::EndSeq << YAML::Key << "speed" << YAML::Value << t.speed;
      break;
  }
  e << YAML::EndMap << YAML::EndMap;
  e << YAML::Key << "controller" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "law" << YAML::Value << (bearing ? "bearing" : "position");
  e << YAML::Key << "precision" << YAML::Value << m.precision;
  e << YAML::Key << "eps" << YAML::Value << m.eps << YAML::Key << "wbar" << YAML::Value << m.wbar;
  e << YAML::Key << "guard_margin" << YAML::Value << m.guard_margin;
  e << YAML::Key << "heading_loop" << YAML::Value << m.heading_loop << YAML::EndMap;
  e << YAML::Key << "funnels" << YAML::Value << YAML::BeginMap;
  emit_flow(e, bearing ? "beta" : "rho", m.radial_funnel);
  emit_flow(e, "alpha", m.alpha_funnel);
  if (m.heading_loop) {
    const FunnelSpec& h = m.heading_funnel;
    e << YAML::Key << "theta" << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "initial" << YAML::Value
      << h.initial_upper << YAML::Key << "final" << YAML::Value << h.final << YAML::Key << "rate" << YAML::Value
      << h.rate << YAML::EndMap;
  }
  e << YAML::EndMap;
  e << YAML::Key << "robots" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "sensor_offset" << YAML::Value << m.sensor_offset;
  e << YAML::Key << "safety_radius" << YAML::Value << m.robot_radius;
  if (std::isfinite(m.max_speed)) e << YAML::Key << "max_speed" << YAML::Value << m.max_speed;
  if (std::isfinite(m.max_turn_rate)) e << YAML::Key << "max_turn_rate" << YAML::Value << m.max_turn_rate;
  if (!m.generated_from.empty())
    e << YAML::Comment("generated by robots.generate: " + m.generated_from + ", " +
                       std::to_string(m.generated_rejections) + " draws rejected");
  e << YAML::Key << "list" << YAML::Value << YAML::BeginSeq;
  for (int i = 0; i < m.n(); ++i) {
    const RobotSpec& r = m.robots[i];
    e << YAML::BeginMap << YAML::Key << "pose" << YAML::Value;
    emit_vec(e, r.initial_pose);
    e << YAML::Key << "vhat0" << YAML::Value << r.vhat0;
    emit_flow(e, bearing ? "beta" : "rho", r.radial);
    if (i + 1 < m.n()) emit_flow(e, "alpha", r.alpha);
    emit_flow(e, "gains", r.law.gains);
    e << YAML::EndMap;
  }
  e << YAML::EndSeq << YAML::EndMap;
  e << YAML::Key << "simulation" << YAML::Value << YAML::BeginMap;
  IntegratorSpec it = m.integrator;
  detail::WriteArchive<ShortestEmitter> fields(e);
  describe(fields, it);
  e << YAML::EndMap;
  e << YAML::Key << "measurement" << YAML::Value << YAML::BeginMap;
  if (m.measurement == MeasurementKind::vision) {
    VisionLoopSpec v = m.vision.loop;
    e << YAML::Key << "source" << YAML::Value << "vision";
    describe(fields, v);
    if (!v.faults.empty()) {
      e << YAML::Key << "faults" << YAML::Value << YAML::BeginSeq;
      for (VisionFault f : v.faults) {
        e << YAML::Flow << YAML::BeginMap << YAML::Key << "robot" << YAML::Value << f.robot + 1;
        describe(fields, f);
        e << YAML::EndMap;
      }
      e << YAML::EndSeq;
    }
  } else {
    e << YAML::Key << "source" << YAML::Value << "ideal";
    emit_flow(e, "noise", m.noise);
  }
  e << YAML::Key << "seed" << YAML::Value << m.seed << YAML::EndMap;
  // The camera as explicit intrinsics (a calibration file's path would not travel).
  const perception::CameraModel& cam = m.vision.mount.model;
  const perception::Distortion& d = cam.distortion;
  e << YAML::Key << "camera" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "width" << YAML::Value << cam.intrinsics.width << YAML::Key << "height" << YAML::Value
    << cam.intrinsics.height;
  e << YAML::Key << "fx" << YAML::Value << cam.intrinsics.fx << YAML::Key << "fy" << YAML::Value << cam.intrinsics.fy;
  e << YAML::Key << "cx" << YAML::Value << cam.intrinsics.cx << YAML::Key << "cy" << YAML::Value << cam.intrinsics.cy;
  e << YAML::Key << "distortion" << YAML::Value << YAML::Flow << YAML::BeginSeq << d.k1 << d.k2 << d.p1 << d.p2 << d.k3
    << YAML::EndSeq;
  e << YAML::Key << "mount_height" << YAML::Value << m.vision.mount.height;
  e << YAML::Key << "tilt" << YAML::Value << m.vision.mount.tilt;
  e << YAML::Key << "near" << YAML::Value << m.vision.mount.near_m << YAML::Key << "far" << YAML::Value
    << m.vision.mount.far_m;
  e << YAML::Key << "antialiasing" << YAML::Value << render::antialiasing_name(m.vision.renderer.antialiasing);
  e << YAML::Key << "backend" << YAML::Value << render::backend_name(m.vision.renderer.backend) << YAML::EndMap;
  if (!m.scene_yaml.empty()) e << YAML::Key << "scene" << YAML::Value << YAML::Load(m.scene_yaml);
  e << YAML::EndMap;
  return std::string(e.c_str()) + "\n";
}

}  // namespace enclose::sim
