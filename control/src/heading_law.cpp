// Remark 6: the enclosing laws through a heading loop, for a robot whose camera sits on
// the wheel axle (d = 0, G of (3) singular). The derivation, with every sign, is in
// control/README.md ("Remark 6"); the comments here name its equations (R6.n).
#include <cmath>

#include "enclose/control/enclosing_law.hpp"
#include "jet.hpp"
#include "law_terms.hpp"

namespace enclose::control {

namespace {

// Forward-mode jet in (e_beta, e_alpha, t): u_id's exact partials without finite differences.
using Jet = detail::Jet<3>;
enum Direction { kBeta = 0, kAlpha = 1, kTime = 2 };

// Below this |u_id| the desired heading is undefined; the robot holds its heading.
constexpr double kNoDesiredVelocity = 1e-12;  // [m/s]

// The scalar parts of u_id = phi a + phibar b, as jets, and the double intermediates
// LawOutput reports (the same values the G^-1 law computes).
struct DesiredParts {
  Jet a, b;
  double H1 = 0.0, H2 = 0.0;
  double u1 = 0.0, u2 = 0.0, u1_hat = 0.0, u2_hat = 0.0;
  BarrierValue radial, alpha;
  double vhat_dot = 0.0;
  double sin_beta = 0.0, cos_beta = 0.0;  ///< at the guarded beta
  double sign_H1 = 0.0, sign_H2 = 0.0;    ///< H / sqrt(H^2 + eps^2): -d a/d vhat, -d b/d vhat
};

// The values of jets, for LawOutput.
FunnelValue values(const detail::FunnelTerms<Jet>& f) {
  return {f.upper.value(), f.lower.value(), f.d_upper.value(), f.d_lower.value()};
}
BarrierValue values(const detail::BarrierTerms<Jet>& b) {
  return {b.eta.value(), b.deta_de.value(), b.deta_dOU.value(), b.deta_dOL.value()};
}

// One constrained error as jets: its funnel at t, the error held inside it by the guard
// (as the G^-1 law does), the barrier there, and the core bracket of (18)-(19) with gain k.
// Fills the error's funnel and guard flag of LawOutput.
struct JetChannel {
  Jet e;
  detail::BarrierTerms<Jet> barrier;
  Jet core;
};

JetChannel jet_channel(const Funnel& funnel, const Jet& t, double e_measured, int direction, double k, double margin,
                       FunnelValue& funnel_out, bool& guarded) {
  const detail::FunnelTerms<Jet> f = detail::funnel_terms(funnel, t);
  funnel_out = values(f);
  const GuardedError g = guard_error(e_measured, funnel_out.upper, funnel_out.lower, margin);
  guarded = g.clamped;
  JetChannel c;
  c.e = Jet::variable(g.e, direction);
  c.barrier = detail::barrier_terms(c.e, f.upper, f.lower);
  c.core = detail::barrier_core(c.barrier, f.upper, f.lower, f.d_upper, f.d_lower, k);
  return c;
}

// Guards e_beta and e_alpha as the G^-1 law does (filling their part of `out`) and
// evaluates a and b as jets at the guarded errors.
DesiredParts desired_parts(const RobotLawConfig& cfg, const LawInput& in, LawOutput& out) {
  DesiredParts p;
  const Jet t = Jet::variable(in.t, kTime);
  out.e_radial = in.beta - cfg.radial_des;
  const JetChannel r = jet_channel(cfg.radial_funnel, t, out.e_radial, kBeta, cfg.gains.k1, cfg.guard_margin,
                                   out.radial_funnel, out.radial_guarded);
  const detail::BarrierTerms<Jet>& br = r.barrier;
  const Jet beta = r.e + cfg.radial_des;
  const double sin_b = std::sin(beta.v), cos_b = std::cos(beta.v);
  const Jet sb = detail::chain(beta, sin_b, cos_b), cb = detail::chain(beta, cos_b, -sin_b);
  p.sin_beta = sin_b;
  p.cos_beta = cos_b;
  // u1, H1 of (18)-(19)
  const Jet u1 = cb / (sb * sb) * r.core;
  const Jet H1 = br.eta * br.deta_de * sb * sb / cb;
  const Jet sH1 = detail::smooth_sign(H1, cfg.eps);
  const Jet u1_hat = in.vhat * sH1;
  p.a = u1 - u1_hat;
  p.sign_H1 = sH1.value();
  p.radial = values(br);
  p.u1 = u1.value();
  p.u1_hat = u1_hat.value();
  p.H1 = H1.value();
  const double r1 = p.H1 * p.sign_H1;  // H1^2 / sqrt(H1^2 + eps^2)
  if (cfg.role == Role::driver) {
    // (19): the encircling speed; (21)
    p.b = cfg.wbar / sb;
    p.vhat_dot = cfg.gains.gamma * (-cfg.gains.sigma * in.vhat + r1);
    return p;
  }
  out.e_alpha = separation_angle(in.phi, in.phi_next, cfg.s) - cfg.alpha_des;
  const JetChannel a = jet_channel(cfg.alpha_funnel, t, out.e_alpha, kAlpha, cfg.gains.k2, cfg.guard_margin,
                                   out.alpha_funnel, out.alpha_guarded);
  const detail::BarrierTerms<Jet>& ba = a.barrier;
  const Jet eta_a = ba.eta * ba.deta_de;
  // u2, H2 of (18)
  const Jet u2 = (a.core - eta_a) / sb;
  const Jet H2 = eta_a * sb;
  const Jet sH2 = detail::smooth_sign(H2, cfg.eps);
  const Jet u2_hat = in.vhat * sH2;
  p.b = u2 - u2_hat;
  p.sign_H2 = sH2.value();
  p.alpha = values(ba);
  p.u2 = u2.value();
  p.u2_hat = u2_hat.value();
  p.H2 = H2.value();
  // (20)
  p.vhat_dot = cfg.gains.gamma * (-cfg.gains.sigma * in.vhat + r1 + p.H2 * p.sign_H2);
  return p;
}

// tan(e) / e, continuous through e = 0 (the Remark's "sin x / x" note).
double tan_over(double e) { return std::abs(e) < 1e-4 ? 1.0 + e * e / 3.0 : std::tan(e) / e; }

bool inputs_finite(const RobotLawConfig& cfg, const LawInput& in) {
  return std::isfinite(in.phi) && std::isfinite(in.heading) && std::isfinite(in.vhat) &&
         (cfg.role == Role::driver || std::isfinite(in.phi_next));
}

// (R6.4)-(R6.7) at heading `heading` and time t, on the outer terms in out.heading_terms:
// everything of the heading loop that depends on the heading itself.
void close_heading_loop(const RobotLawConfig& cfg, double t, double heading, LawOutput& out) {
  HeadingTerms& h = out.heading_terms;
  const bool follower = cfg.role == Role::follower;
  h.e_theta = wrap_angle(heading - h.theta_des);
  out.heading_funnel = cfg.heading_funnel.evaluate(t);
  const FunnelValue& fh = out.heading_funnel;
  const GuardedError gh = guard_error(h.e_theta, fh.upper, fh.lower, cfg.guard_margin);
  out.heading_guarded = gh.clamped;
  const double e = gh.e;
  out.heading = universal_barrier(e, fh.upper, fh.lower);
  const BarrierValue& bt = out.heading;
  const double X = bt.eta * bt.deta_de;

  // (R6.4) v = |u_id| / cos e_theta
  out.v = h.speed / std::cos(e);
  // (R6.5) u_theta: decay towards 0 and exact compensation of the funnel's motion
  h.u_theta =
      -cfg.gains.k3 * fh.upper * fh.lower * bt.eta - (bt.deta_dOU * fh.d_upper + bt.deta_dOL * fh.d_lower) / bt.deta_de;
  // (R6.6) tan(e)/X, finite at e = 0: X = eta deta/de and eta = OU OL e / ((OU - e)(e + OL)).
  const double tan_X = tan_over(e) * (fh.upper - e) * (e + fh.lower) / (fh.upper * fh.lower) / bt.deta_de;
  h.cross = tan_X * h.cross_bracket;
  // (R6.7) uhat_theta: Young's inequality against the terms carrying 1/r0, v0 and phi_{i+}'
  const double c = std::cos(heading), sn = std::sin(heading);
  // cos and sin of phi - theta
  h.L1v = h.L1 * (h.cos_phi * c + h.sin_phi * sn) * out.v;
  h.L2v = h.L2 * (h.sin_phi * c - h.cos_phi * sn) * out.v;
  const double sum =
      h.L1v * h.L1v + h.L2v * h.L2v + h.L1 * h.L1 + h.L2 * h.L2 + (follower ? h.L_alpha * h.L_alpha : 0.0);
  h.damping = -X * sum;
  out.w = h.u_theta + h.u_F + h.cross + h.damping;
  // The camera's velocity this command gives: p' = v h(theta), plus d w across it.
  out.ps_dot = {out.v * c - cfg.d * out.w * sn, out.v * sn + cfg.d * out.w * c};
}

}  // namespace

LawOutput heading_command(const RobotLawConfig& cfg, const LawOutput& held, double t, double heading) {
  LawOutput out = held;
  if (held.invalid_input || !cfg.heading_loop) return out;
  HeadingTerms& h = out.heading_terms;
  // theta_id moves on at its known rate u_F (R6.3); without u_id the heading is held.
  h.theta_des = h.speed > kNoDesiredVelocity ? held.heading_terms.theta_des + h.u_F * (t - h.t) : heading;
  close_heading_loop(cfg, t, heading, out);
  return out;
}

DesiredVelocity desired_velocity(const RobotLawConfig& cfg, const LawInput& in) {
  DesiredVelocity d;
  if (!inputs_finite(cfg, in)) return d;
  LawOutput scratch;
  const DesiredParts p = desired_parts(cfg, in, scratch);
  const Eigen::Vector2d phi_v = bearing_vector(in.phi), phibar_v = orthogonal_bearing(in.phi, cfg.s);
  const double a = p.a.value(), b = p.b.value();
  d.u = phi_v * a + phibar_v * b;
  d.du_dbeta = phi_v * p.a.d[kBeta] + phibar_v * p.b.d[kBeta];
  d.du_dalpha = phibar_v * p.b.d[kAlpha];
  d.du_dt = phi_v * p.a.d[kTime] + phibar_v * p.b.d[kTime];
  // d phi/d phi = -s phibar, d phibar/d phi = s phi: u_id turns with the bearing.
  d.du_dphi = -cfg.s * phibar_v * a + cfg.s * phi_v * b;
  d.du_dvhat = -phi_v * p.sign_H1 - phibar_v * p.sign_H2;
  return d;
}

LawOutput heading_law(const RobotLawConfig& cfg, const LawInput& in) {
  LawOutput out;
  if (!inputs_finite(cfg, in)) {
    out.invalid_input = true;
    return out;
  }
  const bool follower = cfg.role == Role::follower;
  const DesiredParts p = desired_parts(cfg, in, out);
  out.radial = p.radial;
  out.alpha = p.alpha;
  out.u1 = p.u1;
  out.u2 = p.u2;
  out.u1_hat = p.u1_hat;
  out.u2_hat = p.u2_hat;
  out.H1 = p.H1;
  out.H2 = p.H2;
  out.vhat_dot = p.vhat_dot;

  HeadingTerms& h = out.heading_terms;
  const int s = cfg.s;
  const double a = p.a.value(), b = p.b.value();
  h.cos_phi = std::cos(in.phi);
  h.sin_phi = std::sin(in.phi);
  const Eigen::Vector2d phi_v(h.cos_phi, h.sin_phi), phibar_v(s * h.sin_phi, -s * h.cos_phi);
  h.a = a;
  h.b = b;
  h.u_des = phi_v * a + phibar_v * b;
  const double u2n = a * a + b * b;  // |u_id|^2
  const double speed = std::sqrt(u2n);
  const double sb = p.sin_beta, cb = p.cos_beta;
  if (speed > kNoDesiredVelocity) {
    // (R6.2) theta_id = phi + atan2(-s b, a); its partials L_j = -s (a b_j - b a_j) / |u_id|^2
    h.theta_des = in.phi + std::atan2(-s * b, a);
    auto L = [&](double a_j, double b_j) { return -s * (a * b_j - b * a_j) / u2n; };
    const auto& da = p.a.d;
    const auto& db = p.b.d;
    h.L_beta = L(da[kBeta], db[kBeta]);
    h.L_alpha = L(0.0, db[kAlpha]);
    h.L_phi = 1.0;
    // (R6.3) u_F: theta_id's rate through the funnels and the adaptive estimate
    h.u_F = L(da[kTime] - p.sign_H1 * p.vhat_dot, db[kTime] - p.sign_H2 * p.vhat_dot);
  } else {
    // No desired direction: hold the heading (e_theta = 0, v = 0). The Remark's
    // theta_id = 0 would put e_theta anywhere, outside its funnel.
    h.theta_des = in.heading;
  }
  h.L1 = h.L_beta * sb * sb / cb;
  h.L2 = (h.L_phi + (follower ? s * h.L_alpha : 0.0)) * sb;
  h.cross_bracket = follower ? s * (p.H2 * a - p.H1 * b) : -s * p.H1 * b;
  h.t = in.t;
  h.speed = speed;
  close_heading_loop(cfg, in.t, in.heading, out);
  return out;
}

}  // namespace enclose::control
