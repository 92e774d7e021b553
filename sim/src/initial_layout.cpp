#include "initial_layout.hpp"

#include <cmath>

#include "enclose/control/enclosing_law.hpp"

namespace enclose::sim::detail {

namespace {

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

}  // namespace

// direction: auto (read as 0) is inferred from the layout; returns the true measurements
// at t = 0 it was judged on.
std::vector<BearingMeasurement> resolve_direction(const Reader& r, Model& m) {
  const Eigen::Vector2d p0 = m.target.position(0.0);
  std::vector<BearingMeasurement> meas0;
  for (const RobotSpec& rs : m.robots) meas0.push_back(true_measurement(m, rs.initial_pose, p0));
  if (m.s == 0) {
    bool ok;
    m.s = infer_direction(m, meas0, ok);
    m.s_inferred = true;
    if (!ok)
      r.fail(
          "direction", "auto",
          "no s in {-1, +1} makes every initial alpha_{i,i+} positive; relabel the robots in order around the target");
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

}  // namespace enclose::sim::detail
