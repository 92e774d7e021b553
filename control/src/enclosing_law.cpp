#include "enclose/control/enclosing_law.hpp"

#include <cmath>

#include "law_terms.hpp"

namespace enclose::control {

double wrap_angle(double a) {
  constexpr double kTwoPi = 2.0 * M_PI;
  a = std::fmod(a + M_PI, kTwoPi);
  if (a <= 0.0) a += kTwoPi;
  return a - M_PI;
}

double separation_angle(double phi_i, double phi_next, int s) { return s * wrap_angle(phi_i - phi_next); }

Eigen::Vector2d bearing_vector(double phi) { return {std::cos(phi), std::sin(phi)}; }

Eigen::Vector2d orthogonal_bearing(double phi, int s) { return {s * std::sin(phi), -s * std::cos(phi)}; }

Eigen::Vector2d sensor_velocity_to_input(const Eigen::Vector2d& ps_dot, double heading, double d) {
  const double c = std::cos(heading), sn = std::sin(heading);
  // G^-1 of (3)
  return {c * ps_dot.x() + sn * ps_dot.y(), (-sn * ps_dot.x() + c * ps_dot.y()) / d};
}

namespace {

struct Channel {
  FunnelValue funnel;
  BarrierValue barrier;
  double e = 0.0;  ///< the guarded error the barrier was evaluated at
  bool guarded = false;
  /// -k OU OL eta - eta/(deta/de) [ (deta/dOU OU')^2 + (deta/dOL OL')^2 ]: the
  /// bracket shared by u1 and u2 in (18)-(19).
  double core = 0.0;
};

Channel evaluate_channel(double e, const Funnel& funnel, double t, double k, double margin) {
  Channel c;
  c.funnel = funnel.evaluate(t);
  const GuardedError g = guard_error(e, c.funnel.upper, c.funnel.lower, margin);
  c.guarded = g.clamped;
  c.e = g.e;
  c.barrier = universal_barrier(g.e, c.funnel.upper, c.funnel.lower);
  const BarrierValue& b = c.barrier;
  const detail::BarrierTerms<double> terms{b.eta, b.deta_de, b.deta_dOU, b.deta_dOL};
  c.core = detail::barrier_core(terms, c.funnel.upper, c.funnel.lower, c.funnel.d_upper, c.funnel.d_lower, k);
  return c;
}

}  // namespace

LawOutput enclosing_law(const RobotLawConfig& cfg, const LawInput& in) {
  if (cfg.heading_loop) return heading_law(cfg, in);
  LawOutput out;
  const bool bearing = cfg.variant == Variant::bearing;
  const bool follower = cfg.role == Role::follower;
  if (!std::isfinite(in.phi) || !std::isfinite(in.heading) || !std::isfinite(in.vhat) ||
      (follower && !std::isfinite(in.phi_next))) {
    // Without a direction there is nothing to steer along: stand still and say so.
    out.invalid_input = true;
    return out;
  }
  const Eigen::Vector2d phi_v = bearing_vector(in.phi);
  const Eigen::Vector2d phibar_v = orthogonal_bearing(in.phi, cfg.s);

  out.e_radial = (bearing ? in.beta : in.rho) - cfg.radial_des;
  const Channel radial = evaluate_channel(out.e_radial, cfg.radial_funnel, in.t, cfg.gains.k1, cfg.guard_margin);
  out.radial_funnel = radial.funnel;
  out.radial = radial.barrier;
  out.radial_guarded = radial.guarded;
  // The geometric factors use the guarded value too, so a wild beta (or rho)
  // cannot reach sin/cos and blow up the command.
  const double radial_used = cfg.radial_des + radial.e;
  const double sb = std::sin(radial_used), cb = std::cos(radial_used);

  const double eta_r = radial.barrier.eta * radial.barrier.deta_de;
  if (bearing) {
    // u1 and H1 of (18)-(19)
    out.u1 = cb / (sb * sb) * radial.core;
    out.H1 = eta_r * sb * sb / cb;
  } else {
    // Remark 7: rho' = u1 - u1_hat + phi^T v0 when p_s' = -phi (u1 - u1_hat) + ...
    out.u1 = radial.core;
    out.H1 = eta_r;
  }
  out.u1_hat = in.vhat * detail::smooth_sign(out.H1, cfg.eps);
  const double r1 = out.H1 * out.H1 / std::sqrt(out.H1 * out.H1 + cfg.eps * cfg.eps);
  // Remark 7 steers along the target-to-sensor direction, i.e. -phi.
  const Eigen::Vector2d radial_dir = bearing ? phi_v : Eigen::Vector2d(-phi_v);
  const double range = bearing ? 0.0 : radial_used;

  if (!follower) {
    // (19) and (21): the driver circles at the encircling speed, no alpha loop.
    const double tangential = bearing ? cfg.wbar / sb : cfg.wbar * range;
    out.ps_dot = radial_dir * (out.u1 - out.u1_hat) + phibar_v * tangential;
    out.vhat_dot = cfg.gains.gamma * (-cfg.gains.sigma * in.vhat + r1);
  } else {
    out.e_alpha = separation_angle(in.phi, in.phi_next, cfg.s) - cfg.alpha_des;
    const Channel alpha = evaluate_channel(out.e_alpha, cfg.alpha_funnel, in.t, cfg.gains.k2, cfg.guard_margin);
    out.alpha_funnel = alpha.funnel;
    out.alpha = alpha.barrier;
    out.alpha_guarded = alpha.guarded;
    const double eta_a = alpha.barrier.eta * alpha.barrier.deta_de;
    const double core2 = alpha.core - eta_a;
    if (bearing) {
      // u2 and H2 of (18)
      out.u2 = core2 / sb;
      out.H2 = eta_a * sb;
    } else {
      out.u2 = core2;
      out.H2 = eta_a / range;
    }
    out.u2_hat = in.vhat * detail::smooth_sign(out.H2, cfg.eps);
    const double tangential = bearing ? out.u2 - out.u2_hat : range * out.u2 - out.u2_hat;
    // (18)
    out.ps_dot = radial_dir * (out.u1 - out.u1_hat) + phibar_v * tangential;
    // (20)
    const double r2 = out.H2 * out.H2 / std::sqrt(out.H2 * out.H2 + cfg.eps * cfg.eps);
    out.vhat_dot = cfg.gains.gamma * (-cfg.gains.sigma * in.vhat + r1 + r2);
  }
  const Eigen::Vector2d u = sensor_velocity_to_input(out.ps_dot, in.heading, cfg.d);
  out.v = u.x();
  out.w = u.y();
  return out;
}

}  // namespace enclose::control
