// Remark 6's heading law: the exact partials of u_id against central differences, the
// degenerate u_id = 0, and a heading error outside its funnel. Its Lyapunov argument is
// checked in lyapunov_test.cpp (the *HeadingLoop cases).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "enclose/control/enclosing_law.hpp"

namespace enclose::control {
namespace {

RobotLawConfig heading_config(Role role, int s) {
  RobotLawConfig cfg;
  cfg.role = role;
  cfg.s = s;
  cfg.d = 0.0;
  cfg.heading_loop = true;
  cfg.gains = Gains{2.0, 5.0, 15.0, 0.1, 2.0};
  cfg.radial_des = M_PI / 9;
  cfg.radial_funnel = Funnel{{M_PI / 6 - M_PI / 9, 0.005, 0.3}, {M_PI / 9 - 7 * M_PI / 180, 0.005, 0.3}};
  cfg.alpha_des = 2 * M_PI / 5;
  cfg.alpha_funnel = Funnel{{11 * M_PI / 24 - 2 * M_PI / 5, 0.012, 0.3}, {2 * M_PI / 5 - M_PI / 6, 0.012, 0.3}};
  cfg.heading_funnel = Funnel{{1.4, 0.1, 0.3}, {1.4, 0.1, 0.3}};
  return cfg;
}

struct PartialCase {
  Role role;
  int s;
};

class DesiredVelocityPartials : public ::testing::TestWithParam<PartialCase> {};

// Every partial of u_id (forward-mode AD in the law) against a central difference of u_id
// itself, at random admissible inputs. d/dphi holds alpha fixed, so phi_next moves with phi.
TEST_P(DesiredVelocityPartials, MatchCentralDifferences) {
  const PartialCase pc = GetParam();
  const RobotLawConfig cfg = heading_config(pc.role, pc.s);
  std::mt19937 rng(99 + pc.s + 7 * static_cast<int>(pc.role));
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const bool follower = pc.role == Role::follower;
  for (int k = 0; k < 2000; ++k) {
    LawInput in;
    in.t = 20.0 * u01(rng) * u01(rng);
    const FunnelValue fr = cfg.radial_funnel.evaluate(in.t), fa = cfg.alpha_funnel.evaluate(in.t);
    in.beta = cfg.radial_des - fr.lower + (fr.upper + fr.lower) * (0.05 + 0.9 * u01(rng));
    in.phi = 2 * M_PI * u01(rng) - M_PI;
    const double e_alpha = -fa.lower + (fa.upper + fa.lower) * (0.05 + 0.9 * u01(rng));
    in.phi_next = in.phi - pc.s * (cfg.alpha_des + e_alpha);
    in.vhat = 2.0 * u01(rng);
    in.heading = 2 * M_PI * u01(rng) - M_PI;
    const DesiredVelocity d = desired_velocity(cfg, in);
    ASSERT_TRUE(d.u.allFinite());

    // Each variable moved by +-h; fourth-order central difference.
    auto diff = [&](auto&& set, double h) {
      auto u_at = [&](double x) {
        LawInput m = in;
        set(m, x);
        return desired_velocity(cfg, m).u;
      };
      return Eigen::Vector2d((8 * (u_at(h) - u_at(-h)) - (u_at(2 * h) - u_at(-2 * h))) / (12 * h));
    };
    const double h = 1e-6;
    const Eigen::Vector2d fd_beta = diff([](LawInput& m, double x) { m.beta += x; }, h);
    const Eigen::Vector2d fd_alpha = diff([&](LawInput& m, double x) { m.phi_next -= pc.s * x; }, h);
    const Eigen::Vector2d fd_phi = diff(
        [](LawInput& m, double x) {
          m.phi += x;
          m.phi_next += x;
        },
        h);
    const Eigen::Vector2d fd_t = diff([](LawInput& m, double x) { m.t += x; }, h);
    const Eigen::Vector2d fd_vhat = diff([](LawInput& m, double x) { m.vhat += x; }, h);
    auto near = [&](const Eigen::Vector2d& exact, const Eigen::Vector2d& fd, const char* what) {
      const double tol = 1e-6 * (1.0 + exact.norm() + d.u.norm());
      EXPECT_LT((exact - fd).norm(), tol)
          << what << " case " << k << ": exact " << exact.transpose() << " fd " << fd.transpose();
    };
    near(d.du_dbeta, fd_beta, "du/dbeta");
    near(d.du_dalpha, fd_alpha, "du/dalpha");
    near(d.du_dphi, fd_phi, "du/dphi");
    near(d.du_dt, fd_t, "du/dt");
    near(d.du_dvhat, fd_vhat, "du/dvhat");
    if (!follower) { EXPECT_EQ(d.du_dalpha.norm(), 0.0); }
    if (HasFailure()) return;
  }
}

INSTANTIATE_TEST_SUITE_P(Roles, DesiredVelocityPartials,
                         ::testing::Values(PartialCase{Role::follower, -1}, PartialCase{Role::follower, +1},
                                           PartialCase{Role::driver, -1}, PartialCase{Role::driver, +1}),
                         [](const ::testing::TestParamInfo<PartialCase>& p) {
                           return std::string(p.param.role == Role::driver ? "Driver" : "Follower") +
                                  (p.param.s > 0 ? "SPlus" : "SMinus");
                         });

// The law's theta_des is the direction of u_id, and the command moves the robot along
// its heading at v = |u_id| / cos(e_theta): its projection on theta_des is u_id's speed.
TEST(HeadingLaw, DesiredHeadingAndSpeedFollowUDes) {
  const RobotLawConfig cfg = heading_config(Role::follower, -1);
  LawInput in;
  in.t = 2.0;
  in.beta = 0.33;
  in.phi = 0.4;
  in.phi_next = 0.4 + 2 * M_PI / 5 + 0.05;
  in.vhat = 0.2;
  const double theta_des = enclosing_law(cfg, in).heading_terms.theta_des;
  in.heading = theta_des + 0.3;
  const LawOutput out = enclosing_law(cfg, in);
  const Eigen::Vector2d u = out.heading_terms.u_des;
  EXPECT_NEAR(wrap_angle(out.heading_terms.theta_des - std::atan2(u.y(), u.x())), 0.0, 1e-12);
  EXPECT_NEAR(out.heading_terms.e_theta, 0.3, 1e-12);
  EXPECT_NEAR(out.v * std::cos(0.3), u.norm(), 1e-12);
  EXPECT_FALSE(out.heading_guarded);
  // u_id equals the G^-1 law's commanded sensor velocity phi (u1 - u1_hat) + phibar (u2 - u2_hat).
  RobotLawConfig plain = cfg;
  plain.heading_loop = false;
  plain.d = 0.2;
  const LawOutput ref = enclosing_law(plain, in);
  EXPECT_NEAR((ref.ps_dot - u).norm(), 0.0, 1e-12 * (1.0 + u.norm()));
  EXPECT_NEAR(ref.vhat_dot, out.vhat_dot, 1e-12 * (1.0 + std::abs(ref.vhat_dot)));
}

// The inner loop: closing the heading part again at the evaluation's own time and heading
// gives the law's command exactly; later, theta_des has moved on at its known rate u_F.
TEST(HeadingLaw, InnerLoopReproducesTheLawAndTracksTheMovingDesiredHeading) {
  for (Role role : {Role::follower, Role::driver}) {
    const RobotLawConfig cfg = heading_config(role, +1);
    LawInput in;
    in.t = 1.5;
    in.beta = 0.31;
    in.phi = -0.8;
    in.phi_next = -0.8 - 2 * M_PI / 5 + 0.1;
    in.vhat = 0.4;
    in.heading = enclosing_law(cfg, in).heading_terms.theta_des + 0.2;
    const LawOutput out = enclosing_law(cfg, in);
    const LawOutput same = heading_command(cfg, out, in.t, in.heading);
    EXPECT_EQ(same.v, out.v);
    EXPECT_EQ(same.w, out.w);
    const double dt = 0.01;
    const double moved = out.heading_terms.theta_des + out.heading_terms.u_F * dt;
    const LawOutput later = heading_command(cfg, out, in.t + dt, moved);
    EXPECT_NEAR(later.heading_terms.e_theta, 0.0, 1e-12);
    EXPECT_NEAR(later.v, out.heading_terms.speed, 1e-12);  // aligned: v = |u_id|
    EXPECT_TRUE(std::isfinite(later.w));
    // Past the edge of the funnel the inner loop guards like the law.
    EXPECT_TRUE(heading_command(cfg, out, in.t + dt, moved + 1.5).heading_guarded);
  }
}

// At e_beta = e_alpha = 0 and vhat = 0 a follower's u_id vanishes: no desired heading.
// The robot stops and holds its heading; nothing is NaN.
TEST(HeadingLaw, ZeroDesiredVelocityHoldsHeadingWithoutNaN) {
  const RobotLawConfig cfg = heading_config(Role::follower, -1);
  LawInput in;
  in.t = 5.0;
  in.beta = cfg.radial_des;
  in.phi = -1.1;
  in.phi_next = in.phi - cfg.s * cfg.alpha_des;
  in.vhat = 0.0;
  in.heading = 2.5;
  const LawOutput out = enclosing_law(cfg, in);
  EXPECT_EQ(out.heading_terms.u_des.norm(), 0.0);
  EXPECT_EQ(out.v, 0.0);
  EXPECT_TRUE(std::isfinite(out.w));
  EXPECT_NEAR(out.w, 0.0, 1e-12);
  EXPECT_EQ(out.heading_terms.theta_des, in.heading);
  EXPECT_EQ(out.heading_terms.e_theta, 0.0);
  EXPECT_FALSE(out.heading_guarded);
  const DesiredVelocity d = desired_velocity(cfg, in);
  EXPECT_TRUE(d.du_dbeta.allFinite() && d.du_dalpha.allFinite() && d.du_dt.allFinite());
}

// A heading error at or beyond its funnel (a bad start, a turn-rate limit) is held inside
// by the guard: v stays finite (cos e_theta > 0) and the event is flagged.
TEST(HeadingLaw, HeadingErrorOutsideFunnelIsGuardedAndFinite) {
  for (Role role : {Role::follower, Role::driver}) {
    const RobotLawConfig cfg = heading_config(role, -1);
    LawInput in;
    in.t = 30.0;  // the funnel is at its final 0.1 rad
    in.beta = 0.36;
    in.phi = 0.7;
    in.phi_next = 0.7 + 2 * M_PI / 5;
    in.vhat = 0.3;
    const double theta_des = enclosing_law(cfg, in).heading_terms.theta_des;
    for (double off : {0.11, -0.11, 0.5, M_PI / 2, 3.0, -3.0}) {
      in.heading = theta_des + off;
      const LawOutput out = enclosing_law(cfg, in);
      EXPECT_TRUE(out.heading_guarded) << off;
      EXPECT_TRUE(std::isfinite(out.v) && std::isfinite(out.w)) << off;
      EXPECT_GT(out.v, 0.0);
      // The guard pushes back: the turn reduces |e_theta|.
      EXPECT_LT(out.w * out.heading_terms.e_theta, 0.0) << off;
    }
    in.heading = NAN;
    EXPECT_TRUE(enclosing_law(cfg, in).invalid_input);
  }
}

}  // namespace
}  // namespace enclose::control
