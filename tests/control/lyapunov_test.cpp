// Tests taken from the proof of Theorem 1: along the closed loop, at random
// admissible states and any target velocity |v0| <= v0_bar, the derivative of the
// Lyapunov functions (24)/(34) equals the expressions (25)/(35) and obeys the
// bounds (31)/(37). The derivative is measured by moving the real geometry
// (unicycle, sensor offset, target) forward and back in time, so a sign or a
// factor error anywhere in the law shows up here even where a convergence test
// would still converge.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "enclose/control/enclosing_law.hpp"

namespace enclose::control {
namespace {

struct Case {
  Variant variant = Variant::bearing;
  Role role = Role::follower;
  int s = -1;
  bool precision = true;
  bool heading = false;  ///< Remark 6: the heading loop, camera on the axle (d = 0)
};

struct World {
  double t = 0.0;
  Eigen::Vector2d p0 = Eigen::Vector2d::Zero();    // target centre
  Eigen::Vector3d pose = Eigen::Vector3d::Zero();  // x, y, theta of the robot
  double phi_next = 0.0;                           // neighbour's bearing
  double vhat = 0.0;
};

constexpr double kR0 = 1.0;     // target radius
constexpr double kVbar = 0.35;  // true target speed bound v0_bar

RobotLawConfig make_config(const Case& c) {
  RobotLawConfig cfg;
  cfg.role = c.role;
  cfg.variant = c.variant;
  cfg.s = c.s;
  cfg.d = 0.2;
  cfg.eps = 0.01;
  cfg.wbar = 0.5;
  cfg.gains = Gains{2.0, 5.0, 15.0, 0.1};
  double eU, eL, fin;
  if (c.variant == Variant::bearing) {
    cfg.radial_des = M_PI / 9;
    eU = M_PI / 6 - M_PI / 9;
    eL = M_PI / 9 - 7 * M_PI / 180;
    fin = 0.005;
  } else {
    cfg.radial_des = 3.0;
    eU = 6.0 - 3.0;
    eL = 3.0 - 2.0;
    fin = 0.05;
  }
  cfg.radial_funnel = c.precision ? Funnel{{eU, fin, 0.3}, {eL, fin, 0.3}} : Funnel::constant(eU, eL);
  cfg.alpha_des = 2 * M_PI / 5;
  const double aU = 11 * M_PI / 24 - 2 * M_PI / 5, aL = 2 * M_PI / 5 - M_PI / 6;
  cfg.alpha_funnel = c.precision ? Funnel{{aU, 0.012, 0.3}, {aL, 0.012, 0.3}} : Funnel::constant(aU, aL);
  if (c.heading) {
    cfg.d = 0.0;
    cfg.heading_loop = true;
    cfg.gains.k3 = 2.0;
    cfg.heading_funnel = c.precision ? Funnel{{1.4, 0.1, 0.3}, {1.4, 0.1, 0.3}} : Funnel::constant(1.4, 1.4);
  }
  return cfg;
}

struct Measured {
  double phi, beta, rho;
};

Measured measure(const World& w, double d) {
  const Eigen::Vector2d ps(w.pose.x() + d * std::cos(w.pose.z()), w.pose.y() + d * std::sin(w.pose.z()));
  const Eigen::Vector2d r = w.p0 - ps;
  const double rho = r.norm();
  return {std::atan2(r.y(), r.x()), std::asin(kR0 / rho), rho};
}

LawInput law_input(const World& w, const RobotLawConfig& cfg) {
  const Measured m = measure(w, cfg.d);
  LawInput in;
  in.t = w.t;
  in.phi = m.phi;
  in.beta = m.beta;
  in.rho = m.rho;
  in.phi_next = w.phi_next;
  in.heading = w.pose.z();
  in.vhat = w.vhat;
  return in;
}

// (24) / (34); the position variant weighs its barriers by 1 instead of r0. Remark 6
// adds 1/2 eta_theta^2 with weight 1 (control/README.md: the weight that keeps r0 out
// of the law).
double lyapunov(const World& w, const RobotLawConfig& cfg, bool with_heading = true) {
  const Measured m = measure(w, cfg.d);
  const double c = cfg.variant == Variant::bearing ? kR0 : 1.0;
  const double e = (cfg.variant == Variant::bearing ? m.beta : m.rho) - cfg.radial_des;
  const FunnelValue fr = cfg.radial_funnel.evaluate(w.t);
  const double eta_r = universal_barrier(e, fr.upper, fr.lower).eta;
  double V = 0.5 * c * eta_r * eta_r;
  if (cfg.role == Role::follower) {
    const FunnelValue fa = cfg.alpha_funnel.evaluate(w.t);
    const double ea = separation_angle(m.phi, w.phi_next, cfg.s) - cfg.alpha_des;
    const double eta_a = universal_barrier(ea, fa.upper, fa.lower).eta;
    V += 0.5 * c * eta_a * eta_a;
  }
  if (cfg.heading_loop && with_heading) {
    const LawOutput out = enclosing_law(cfg, law_input(w, cfg));
    const FunnelValue fh = cfg.heading_funnel.evaluate(w.t);
    const double eta_h = universal_barrier(out.heading_terms.e_theta, fh.upper, fh.lower).eta;
    V += 0.5 * eta_h * eta_h;
  }
  const double vt = w.vhat - kVbar;
  return V + vt * vt / (2 * cfg.gains.gamma);
}

// One channel's part of (25)/(35): -k OU OL deta/de eta^2 and the funnel-motion terms.
double channel_terms(const BarrierValue& b, const FunnelValue& f, double k, double c) {
  const double a_u = b.eta * b.deta_dOU * f.d_upper;
  const double a_l = b.eta * b.deta_dOL * f.d_lower;
  return -k * f.upper * f.lower * b.deta_de * b.eta * b.eta + c * a_u - a_u * a_u + c * a_l - a_l * a_l;
}

double smooth_abs(double H, double eps) { return H * H / std::sqrt(H * H + eps * eps); }

// What the proof of Theorem 1 says V' is, and its bound, for the law's output `out` at
// bearing phi: (25) and (31) for the driver, (35) and (37) for a follower (with the H2
// term on phibar^T v0). It assumes the sensor moves as commanded, p_s' = phi (u1 - u1_hat)
// + phibar (u2 - u2_hat); the heading-loop test adds what Remark 6 changes.
struct Proof {
  double Vdot = 0.0;
  double bound = 0.0;
};

Proof proof_terms(const Case& c, const RobotLawConfig& cfg, const LawOutput& out, double phi, double vhat,
                  const Eigen::Vector2d& v0, double next_rate) {
  const bool bearing = c.variant == Variant::bearing;
  const double cw = bearing ? kR0 : 1.0;
  const Eigen::Vector2d phi_v = bearing_vector(phi), phibar_v = orthogonal_bearing(phi, c.s);
  const double radial_v0 = bearing ? -out.H1 * phi_v.dot(v0) : out.H1 * phi_v.dot(v0);
  const double vt = vhat - kVbar;
  Proof p;
  p.Vdot = channel_terms(out.radial, out.radial_funnel, cfg.gains.k1, cw) + radial_v0 -
           kVbar * smooth_abs(out.H1, cfg.eps) - cfg.gains.sigma * vt * vhat;
  const double eta_r = out.radial.eta;
  if (c.role == Role::driver) {
    // (31)
    p.bound = -cfg.gains.k1 * std::pow(eta_r, 4) - cfg.gains.sigma / 2 * vt * vt + cfg.gains.sigma / 2 * kVbar * kVbar +
              cfg.eps * kVbar + cw * cw;
  } else {
    const double ha = out.alpha.eta * out.alpha.deta_de;
    p.Vdot += channel_terms(out.alpha, out.alpha_funnel, cfg.gains.k2, cw) - out.H2 * phibar_v.dot(v0) -
              kVbar * smooth_abs(out.H2, cfg.eps) - cw * ha * next_rate - ha * ha;
    // (37)
    const double eta_a = out.alpha.eta;
    const double Cstar = 2 * cfg.eps * kVbar + 2 * cw * cw + cfg.gains.sigma / 2 * kVbar * kVbar + 2;
    p.bound = -2 * std::sqrt(cfg.gains.k1) * eta_r * eta_r - 2 * std::sqrt(cfg.gains.k2) * eta_a * eta_a -
              cfg.gains.sigma / 2 * vt * vt + 0.5 * std::pow(cw * next_rate, 2) + Cstar;
  }
  return p;
}

// The world moved by dt under the command `out`, the target at v0 and the neighbour's
// bearing at `next_rate` (signed: (s phi_{i+})'). Euler steps are second-order accurate in
// a central difference.
World moved(const World& w, const Case& c, const LawOutput& out, const Eigen::Vector2d& v0, double next_rate,
            double dt) {
  World m = w;
  m.t += dt;
  m.p0 += v0 * dt;
  m.pose += dt * Eigen::Vector3d(out.v * std::cos(w.pose.z()), out.v * std::sin(w.pose.z()), out.w);
  m.phi_next += dt * c.s * next_rate;
  m.vhat += dt * out.vhat_dot;
  return m;
}

// Remark 6 (control/README.md), in three parts that each catch their own mistakes:
// (a) theta_des' measured on the moving world equals u_F + L_beta beta' + L_alpha alpha'
//     + L_phi phi' on the true rates: the exact partials and u_F;
// (b) the robot moves along its heading, p' = u_id + tan(e_theta) J u_id; what the tan term
//     adds to the beta / alpha barriers' V' is exactly -X cross, X = eta_theta deta/de:
//     that part of V' plus X cross is the proof of Theorem 1 as if p' = u_id;
// (c) the whole V' (heading barrier included) obeys the bound of Theorem 1 plus
//     -k3 OU OL deta/de eta_theta^2 and Young's inequality's constants for the five unknown
//     terms that uhat_theta dominates.
// Commands above this [m/s] come from states at a funnel's very edge; their rates are
// beyond what differences of a double-precision world resolve.
constexpr double kResolvableSpeed = 1e3;

// Returns false, checking nothing, where u_id is so large that double-precision finite
// differences of the world cannot resolve its rates (the caller counts those).
bool check_heading_loop(const Case& c, const RobotLawConfig& cfg, const World& w, const LawOutput& out, double phi,
                        const Eigen::Vector2d& v0, double next_rate) {
  const HeadingTerms& h = out.heading_terms;
  if (h.u_des.norm() > kResolvableSpeed) return false;
  const double sb = std::sin(cfg.radial_des + out.e_radial), cb = std::cos(cfg.radial_des + out.e_radial);
  const Eigen::Vector2d p_dot = out.v * Eigen::Vector2d(std::cos(w.pose.z()), std::sin(w.pose.z()));
  const double beta_rate = sb * sb / (kR0 * cb) * bearing_vector(phi).dot(p_dot - v0);    // (6)
  const double phi_rate = c.s * orthogonal_bearing(phi, c.s).dot(p_dot - v0) * sb / kR0;  // (23)
  const double alpha_rate = c.role == Role::follower ? c.s * phi_rate - next_rate : 0.0;  // (22)

  // The heading loop's rates are fast where u_id is large: central differences at h and
  // h/2, Richardson-extrapolated (error O(h^4)).
  auto rate = [&](const auto& f, double step, const LawOutput& command = LawOutput()) {
    const LawOutput& cmd = command.v == 0.0 ? out : command;
    auto at = [&](double dt) { return moved(w, c, cmd, v0, next_rate, dt); };
    const double d1 = (f(at(step)) - f(at(-step))) / (2 * step);
    const double d2 = (f(at(step / 2)) - f(at(-step / 2))) / step;
    return (4 * d2 - d1) / 3;
  };
  // (a) and (b) do not depend on the heading: the step need not resolve w.
  const double hp = 1e-7 / (1.0 + std::abs(out.v));
  const double theta0 = out.heading_terms.theta_des;
  auto theta_des = [&](const World& m) {
    return theta0 + wrap_angle(enclosing_law(cfg, law_input(m, cfg)).heading_terms.theta_des - theta0);
  };
  const double thd_measured = rate(theta_des, hp);
  const double thd_terms = h.u_F + h.L_beta * beta_rate + h.L_alpha * alpha_rate + h.L_phi * phi_rate;
  EXPECT_NEAR(thd_measured, thd_terms, 1e-5 * (1.0 + std::abs(thd_terms))) << "theta_des' at t=" << w.t;

  const double X = out.heading.eta * out.heading.deta_de;
  const double formation_measured = rate([&](const World& m) { return lyapunov(m, cfg, false); }, hp);
  const Proof proof = proof_terms(c, cfg, out, phi, w.vhat, v0, next_rate);
  const double scale = 1.0 + std::abs(proof.Vdot) + std::pow(out.radial.eta, 4) + std::abs(X * h.cross);
  EXPECT_NEAR(formation_measured + X * h.cross, proof.Vdot, 1e-4 * scale) << "cross term at t=" << w.t;

  // (c): the whole V', heading barrier included. w can be far too fast for a time step
  // to resolve (t + h == t), so the heading's own motion enters by the chain rule:
  // dV/dtheta = eta_theta deta/de = X, and the rest is measured with the heading held.
  LawOutput held = out;
  held.w = 0.0;
  // A finer step: the heading barrier is sharply curved near its funnel's edge.
  const double total_measured = rate([&](const World& m) { return lyapunov(m, cfg); }, hp / 10, held) + X * out.w;
  const FunnelValue& fh = out.heading_funnel;
  const BarrierValue& bh = out.heading;
  const double heading_part = X * (h.u_theta + h.damping + h.u_F + h.cross - thd_terms) +
                              bh.eta * (bh.deta_dOU * fh.d_upper + bh.deta_dOL * fh.d_lower);
  const double total_proof = proof.Vdot - X * h.cross + heading_part;
  // Relative to the terms that cancel in it (X w against X theta_des'), not to their remainder.
  const double total_scale =
      1.0 + std::abs(proof.Vdot) + std::abs(X * out.w) + std::abs(X * thd_terms) + std::pow(out.radial.eta, 4);
  EXPECT_NEAR(total_measured, total_proof, 1e-4 * total_scale) << "V' at t=" << w.t;
  const double bound = proof.bound - cfg.gains.k3 * fh.upper * fh.lower * bh.deta_de * bh.eta * bh.eta +
                       0.5 / (kR0 * kR0) + 0.5 * kVbar * kVbar / (kR0 * kR0) +
                       (c.role == Role::follower ? 0.25 * next_rate * next_rate : 0.0);
  EXPECT_LT(total_proof, bound + 1e-9 * total_scale) << "bound at t=" << w.t;
  return true;
}

class LyapunovTest : public ::testing::TestWithParam<Case> {};

TEST_P(LyapunovTest, DerivativeMatchesProofAndObeysBound) {
  const Case c = GetParam();
  const RobotLawConfig cfg = make_config(c);
  const bool bearing = c.variant == Variant::bearing;
  std::mt19937 rng(1234 + 17 * static_cast<int>(c.role) + 5 * static_cast<int>(c.variant) + c.s + 3 * c.precision +
                   11 * c.heading);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  auto inside = [&](const FunnelValue& f) {
    const double r = u01(rng);
    if (r < 0.1) return f.upper * (1.0 - 0.02 * u01(rng) - 2e-3);
    if (r < 0.2) return -f.lower * (1.0 - 0.02 * u01(rng) - 2e-3);
    return -f.lower + (f.upper + f.lower) * (0.01 + 0.98 * u01(rng));
  };

  int heading_checked = 0;
  for (int k = 0; k < 3000; ++k) {
    World w;
    w.t = 30.0 * u01(rng) * u01(rng);  // more weight on early times, where funnels move fastest
    w.p0 = Eigen::Vector2d(20 * u01(rng) - 10, 20 * u01(rng) - 10);
    const FunnelValue fr = cfg.radial_funnel.evaluate(w.t);
    const double e_r = inside(fr);
    const double rho = bearing ? kR0 / std::sin(cfg.radial_des + e_r) : cfg.radial_des + e_r;
    const double phi = 2 * M_PI * u01(rng) - M_PI;
    const double th = 2 * M_PI * u01(rng) - M_PI;
    const Eigen::Vector2d ps = w.p0 - rho * Eigen::Vector2d(std::cos(phi), std::sin(phi));
    w.pose = Eigen::Vector3d(ps.x() - cfg.d * std::cos(th), ps.y() - cfg.d * std::sin(th), th);
    const FunnelValue fa = cfg.alpha_funnel.evaluate(w.t);
    const double e_a = inside(fa);
    w.phi_next = phi - c.s * (cfg.alpha_des + e_a);
    w.vhat = 2.0 * u01(rng);
    const double v0_dir = 2 * M_PI * u01(rng);
    const Eigen::Vector2d v0 = kVbar * u01(rng) * Eigen::Vector2d(std::cos(v0_dir), std::sin(v0_dir));
    const double next_rate = 1.5 * (2 * u01(rng) - 1);  // signed rate (s phi_{i+})'
    if (c.heading) {
      // Remark 6's heading error starts inside its funnel: turn the robot to theta_des + e_theta.
      const double theta_des = enclosing_law(cfg, law_input(w, cfg)).heading_terms.theta_des;
      w.pose.z() = theta_des + inside(cfg.heading_funnel.evaluate(w.t));
    }

    const LawOutput out = enclosing_law(cfg, law_input(w, cfg));
    ASSERT_FALSE(out.radial_guarded);
    ASSERT_FALSE(out.alpha_guarded);
    ASSERT_FALSE(out.heading_guarded);
    ASSERT_TRUE(std::isfinite(out.v) && std::isfinite(out.w) && std::isfinite(out.vhat_dot));

    // Move the true world forward and back; Euler steps are second-order accurate
    // in a central difference (V is quadratic in vhat, so its rate needs no small step).
    const double h = 1e-7 / (1.0 + std::abs(out.v) + std::abs(out.w));
    const double Vdot_measured =
        (lyapunov(moved(w, c, out, v0, next_rate, h), cfg) - lyapunov(moved(w, c, out, v0, next_rate, -h), cfg)) /
        (2 * h);

    if (c.heading) {
      heading_checked += check_heading_loop(c, cfg, w, out, phi, v0, next_rate);
      if (HasFailure()) return;
      continue;
    }
    const Proof proof = proof_terms(c, cfg, out, phi, w.vhat, v0, next_rate);
    const double Vdot_proof = proof.Vdot, bound = proof.bound;
    const double eta_r = out.radial.eta;
    const double scale = 1.0 + std::abs(Vdot_proof) + std::pow(eta_r, 4);
    ASSERT_NEAR(Vdot_measured, Vdot_proof, 1e-4 * scale)
        << "case " << k << " t=" << w.t << " e_r=" << e_r << " e_a=" << e_a;
    ASSERT_LT(Vdot_measured, bound + 1e-4 * scale) << "case " << k;
  }
  // Most sampled states are checked; the rest sit at a funnel's very edge (|u_id| > 1 km/s).
  if (c.heading) { EXPECT_GT(heading_checked, 2000); }
}

INSTANTIATE_TEST_SUITE_P(
    AllLaws, LyapunovTest,
    ::testing::Values(
        Case{Variant::bearing, Role::follower, -1, true}, Case{Variant::bearing, Role::follower, +1, true},
        Case{Variant::bearing, Role::driver, -1, true}, Case{Variant::bearing, Role::driver, +1, true},
        Case{Variant::bearing, Role::follower, -1, false}, Case{Variant::bearing, Role::driver, -1, false},
        Case{Variant::position, Role::follower, -1, true}, Case{Variant::position, Role::driver, +1, true},
        Case{Variant::bearing, Role::follower, -1, true, true}, Case{Variant::bearing, Role::follower, +1, true, true},
        Case{Variant::bearing, Role::driver, -1, true, true}, Case{Variant::bearing, Role::driver, +1, true, true},
        Case{Variant::bearing, Role::follower, -1, false, true}, Case{Variant::bearing, Role::driver, +1, false, true}),
    [](const ::testing::TestParamInfo<Case>& param_info) {
      const Case& c = param_info.param;
      std::string n = c.variant == Variant::bearing ? "Bearing" : "Position";
      n += c.role == Role::driver ? "Driver" : "Follower";
      n += c.s > 0 ? "SPlus" : "SMinus";
      n += c.precision ? "Funnel" : "Remark8";
      if (c.heading) n += "HeadingLoop";
      return n;
    });

TEST(EnclosingLaw, MeasurementOutsideFunnelGivesFiniteCommandAndFlag) {
  RobotLawConfig cfg = make_config(Case{});
  LawInput in;
  in.t = 10.0;
  in.beta = 0.7;  // far above beta_max: e_beta outside every funnel
  in.phi = 0.3;
  in.phi_next = 0.3 + 3.0;  // separation far outside its funnel
  in.vhat = 0.5;
  const LawOutput out = enclosing_law(cfg, in);
  EXPECT_TRUE(out.radial_guarded);
  EXPECT_TRUE(out.alpha_guarded);
  EXPECT_TRUE(std::isfinite(out.v));
  EXPECT_TRUE(std::isfinite(out.w));
  EXPECT_TRUE(std::isfinite(out.vhat_dot));
  in.beta = NAN;
  const LawOutput nan_out = enclosing_law(cfg, in);
  EXPECT_TRUE(nan_out.radial_guarded);
}

TEST(Angles, WrapAndSeparation) {
  EXPECT_NEAR(wrap_angle(3 * M_PI), M_PI, 1e-12);
  EXPECT_NEAR(wrap_angle(-M_PI), M_PI, 1e-12);
  EXPECT_NEAR(wrap_angle(0.5 - 4 * M_PI), 0.5, 1e-12);
  EXPECT_NEAR(separation_angle(0.1, -0.2, +1), 0.3, 1e-12);
  EXPECT_NEAR(separation_angle(0.1, -0.2, -1), -0.3, 1e-12);
  EXPECT_NEAR(separation_angle(3.0, -3.0, -1), 2 * M_PI - 6.0, 1e-12);
}

}  // namespace
}  // namespace enclose::control
