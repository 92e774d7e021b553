#pragma once
/// @file
/// The adaptive angle-constrained enclosing laws (18)-(21), the Remark 8
/// variant (constant funnels) and the Remark 7 position-based variant, as pure
/// functions of the measurement, the time and the adaptive estimate.
///
/// Notation (see shared/paper/NOTES.md): phi is the bearing from the sensor
/// point p_s to the target centre, beta half the angle the disk subtends,
/// phibar = s [sin phi, -cos phi], alpha_{i,i+} = s wrap(phi_i - phi_{i+}).

#include <Eigen/Core>

#include "enclose/control/barrier.hpp"

namespace enclose::control {

/// Robot n drives the formation around the target (law (19), adaptive law (21));
/// robots 1..n-1 follow their next neighbour (law (18), adaptive law (20)).
enum class Role { follower, driver };

/// Which radial quantity the law constrains.
enum class Variant {
  bearing,   ///< subtended angle beta (the paper's main laws)
  position,  ///< range rho = |p0 - p_s| (Remark 7), needs a range measurement
};

/// Wraps an angle to (-pi, pi].
double wrap_angle(double a);

/// Signed separation angle alpha_{i,i+} = s wrap(phi_i - phi_{i+}) (NOTES.md, eq. after (9)).
double separation_angle(double phi_i, double phi_next, int s);

/// Unit bearing phi = [cos phi, sin phi] and its orthogonal phibar = s [sin phi, -cos phi].
Eigen::Vector2d bearing_vector(double phi);
Eigen::Vector2d orthogonal_bearing(double phi, int s);

/// G^-1 of (3): maps the commanded sensor-point velocity to (v, w).
Eigen::Vector2d sensor_velocity_to_input(const Eigen::Vector2d& ps_dot, double heading, double d);

/// Gains of one robot: k1 (radial), k2 (separation), gamma and sigma of the
/// adaptive law, k3 of the heading loop (Remark 6). All positive.
struct Gains {
  double k1 = 1.0;
  double k2 = 1.0;
  double gamma = 1.0;
  double sigma = 0.01;
  double k3 = 1.0;
};

/// Everything static about one robot's law.
struct RobotLawConfig {
  Role role = Role::follower;
  Variant variant = Variant::bearing;
  int s = -1;                  ///< direction convention, +1 or -1
  double d = 0.2;              ///< sensor offset [m], nonzero
  double eps = 0.01;           ///< epsilon of u_hat and H (Lemma 1)
  double wbar = 0.5;           ///< encircling speed parameter of the driver (19)
  double guard_margin = 1e-3;  ///< barrier guard margin, fraction of a funnel side
  Gains gains;
  double radial_des = 0.0;  ///< beta_des [rad] (bearing) or r_des [m] (position)
  Funnel radial_funnel;     ///< funnel on e_beta (or e_rho)
  double alpha_des = 0.0;   ///< alpha_des,i,i+ [rad]; followers only
  Funnel alpha_funnel;      ///< funnel on e_alpha; followers only
  /// Remark 6: u of (18)/(19) is the desired velocity u_id of the robot, which turns
  /// its heading towards u_id inside `heading_funnel` instead of inverting G (needed
  /// at d = 0, where G is singular). Bearing variant only.
  bool heading_loop = false;
  Funnel heading_funnel;  ///< funnel on e_theta = theta - theta_des, both sides <= pi/2
};

/// The measured and estimated quantities one evaluation of the law consumes.
struct LawInput {
  double t = 0.0;         ///< time [s], selects the funnel values
  double phi = 0.0;       ///< own bearing [rad]
  double beta = 0.0;      ///< own subtended half angle [rad], in (0, pi/2)
  double rho = 0.0;       ///< range [m]; used by Variant::position only
  double phi_next = 0.0;  ///< neighbour i+'s bearing [rad]; followers only
  double heading = 0.0;   ///< theta [rad]
  double vhat = 0.0;      ///< adaptive estimate of the target speed bound
};

/// The terms of Remark 6's heading law (notation of the Remark; control/README.md
/// derives them). Zero unless RobotLawConfig::heading_loop.
struct HeadingTerms {
  Eigen::Vector2d u_des = Eigen::Vector2d::Zero();  ///< u_id = phi a + phibar b [m/s]
  double a = 0.0;                                   ///< radial part u1 - u1_hat
  double b = 0.0;                                   ///< tangential part u2 - u2_hat (driver: wbar / sin beta)
  double theta_des = 0.0;                           ///< theta_id = atan2(u_idy, u_idx) [rad]; the heading when u_id = 0
  double e_theta = 0.0;                             ///< wrap(theta - theta_id), before the guard [rad]
  double u_theta = 0.0;                             ///< -k3 OU OL eta_theta - (funnel motion) / (deta/de)
  double u_F = 0.0;                                 ///< theta_id's known rate (funnels, vhat)
  double cross = 0.0;    ///< the tan(e_theta) term of ubar_theta cancelling the heading error's
                         ///< effect on the beta / alpha barriers
  double damping = 0.0;  ///< uhat_theta, dominating the unknown rates (r0, v0, phi_{i+}')
  double L_beta = 0.0, L_alpha = 0.0, L_phi = 0.0;  ///< d theta_id / d (beta, alpha, phi)
  double L1 = 0.0, L2 = 0.0, L1v = 0.0, L2v = 0.0;
  double cross_bracket = 0.0;           ///< s (H2 a - H1 b) (driver: -s H1 b): cross = tan(e)/X times it
  double speed = 0.0;                   ///< |u_id| [m/s]
  double t = 0.0;                       ///< when the outer terms were evaluated [s]
  double cos_phi = 1.0, sin_phi = 0.0;  ///< the bearing they were evaluated at
};

/// The law's command and every intermediate a log or a proof check may want.
struct LawOutput {
  double v = 0.0;                                    ///< linear velocity command [m/s]
  double w = 0.0;                                    ///< angular velocity command [rad/s]
  double vhat_dot = 0.0;                             ///< adaptive law (20) or (21)
  Eigen::Vector2d ps_dot = Eigen::Vector2d::Zero();  ///< commanded p_s' = G u
  double e_radial = 0.0;                             ///< measured e_beta (or e_rho), before the guard
  double e_alpha = 0.0;                              ///< measured e_alpha, before the guard; 0 for the driver
  FunnelValue radial_funnel;
  FunnelValue alpha_funnel;
  BarrierValue radial;  ///< barrier at the (guarded) radial error
  BarrierValue alpha;   ///< barrier at the (guarded) separation error
  double u1 = 0.0, u2 = 0.0, u1_hat = 0.0, u2_hat = 0.0, H1 = 0.0, H2 = 0.0;
  bool radial_guarded = false;   ///< the barrier guard altered e_radial
  bool alpha_guarded = false;    ///< the barrier guard altered e_alpha
  FunnelValue heading_funnel;    ///< Remark 6 only
  BarrierValue heading;          ///< barrier at the (guarded) heading error; Remark 6 only
  bool heading_guarded = false;  ///< the barrier guard altered e_theta
  HeadingTerms heading_terms;    ///< Remark 6 only
  bool saturated = false;        ///< set by the caller: (v, w) scaled down to the robot's limits
  bool invalid_input = false;    ///< phi, phi_next, heading or vhat not finite: zero command
};

/// Evaluates the enclosing law of one robot. Pure: no state, no allocation.
/// The measured errors pass through guard_error() first, so a measurement
/// outside its funnel yields a finite command and a flag, never NaN or inf.
/// With config.heading_loop it is Remark 6's law (heading_law below).
LawOutput enclosing_law(const RobotLawConfig& config, const LawInput& in);

/// Remark 6's desired velocity u_id and its exact partial derivatives (forward-mode
/// automatic differentiation), at the guarded errors. alpha is an argument of its own:
/// d/dphi holds alpha fixed, as the Remark's chain rule does.
struct DesiredVelocity {
  Eigen::Vector2d u = Eigen::Vector2d::Zero();  ///< u_id [m/s]
  Eigen::Vector2d du_dbeta = Eigen::Vector2d::Zero();
  Eigen::Vector2d du_dalpha = Eigen::Vector2d::Zero();  ///< zero for the driver
  Eigen::Vector2d du_dphi = Eigen::Vector2d::Zero();
  Eigen::Vector2d du_dt = Eigen::Vector2d::Zero();  ///< through the funnels
  Eigen::Vector2d du_dvhat = Eigen::Vector2d::Zero();
};
DesiredVelocity desired_velocity(const RobotLawConfig& config, const LawInput& in);

/// Remark 6: v = |u_id| / cos(e_theta), w = u_theta + ubar_theta + uhat_theta, for any d
/// (the Remark's argument is for d = 0; with d != 0 the camera's lateral motion d w is
/// not compensated). Called by enclosing_law when config.heading_loop.
LawOutput heading_law(const RobotLawConfig& config, const LawInput& in);

/// Remark 6's inner loop: the heading part of heading_law (R6.4-R6.7 of control/README.md)
/// closed again at time t >= held.heading_terms.t on the robot's current heading, with the
/// outer terms (u_id, its partials, the barriers of beta and alpha) held from `held` and
/// theta_des advanced at its known rate u_F. A robot's wheel controller runs this on its
/// odometry heading between camera frames. `held` without the heading loop is returned as is.
LawOutput heading_command(const RobotLawConfig& config, const LawOutput& held, double t, double heading);

}  // namespace enclose::control
