#pragma once
/// @file
/// The static, validated description of a simulation (MuJoCo's mjModel): set
/// once by the scenario loader, never changed by a run. The dynamic part lives
/// in sim::State.

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <string>

#include <vector>

#include "enclose/config/field_rules.hpp"
#include "enclose/control/enclosing_law.hpp"
#include "enclose/sim/neighbour_link.hpp"
#include "enclose/sim/vision_config.hpp"

namespace enclose::sim {

/// How the target moves; every type is an analytic function of time.
struct TargetMotion {
  enum class Type {
    stationary,         ///< p0(t) = start
    constant_velocity,  ///< p0(t) = start + velocity t
    sine_drift,         ///< v0 = [vx, vy + amplitude sin(omega t)] (paper IV-A)
    circle,             ///< p0 = center + radius [cos(phase + omega t), sin(phase + omega t)] (IV-B)
    waypoints,          ///< straight legs between points at constant speed, then stop
  };
  Type type = Type::stationary;
  Eigen::Vector2d start = Eigen::Vector2d::Zero();
  Eigen::Vector2d velocity = Eigen::Vector2d::Zero();
  double amplitude = 0.0;  ///< sine_drift: [m/s]
  double omega = 0.0;      ///< sine_drift, circle: [rad/s]
  Eigen::Vector2d center = Eigen::Vector2d::Zero();
  double radius = 0.0;
  double phase = 0.0;                   ///< circle: [rad]
  std::vector<Eigen::Vector2d> points;  ///< waypoints, the first is the start
  double speed = 0.0;                   ///< waypoints: [m/s]

  Eigen::Vector2d position(double t) const;
  Eigen::Vector2d velocity_at(double t) const;
  /// v0_bar of Assumption 2: the largest speed over all time.
  double speed_bound() const;
};

/// Lower and upper safety bound of one constrained quantity, and its desired value.
struct Bounds {
  double min = 0.0;
  double desired = 0.0;
  double max = 0.0;
  double e_lower() const { return desired - min; }  ///< eL of (9)/(13)
  double e_upper() const { return max - desired; }  ///< eU of (9)/(13)
};

/// The scenario's funnel for one kind of error, as written: each robot's funnel
/// starts at its own safety bounds unless initial_* is given (NaN: not given).
struct FunnelSpec {
  double final = 0.0;  ///< O_inf
  double rate = 0.3;   ///< l [1/s]
  double initial_upper = std::numeric_limits<double>::quiet_NaN();
  double initial_lower = std::numeric_limits<double>::quiet_NaN();
};

struct RobotSpec {
  Eigen::Vector3d initial_pose = Eigen::Vector3d::Zero();  ///< x, y [m], theta [rad]
  double vhat0 = 0.0;
  Bounds radial;                ///< beta [rad] (bearing law) or rho [m] (position law)
  Bounds alpha;                 ///< alpha_{i,i+} [rad]; unused for the driver (robot n)
  control::RobotLawConfig law;  ///< role, funnels, gains, desired values: all derived
};

enum class TimeMode {
  continuous,  ///< adaptive Dormand-Prince 5(4); the law at every stage
  sampled,     ///< measurements and commands at control_rate, held in between
};

struct IntegratorSpec {
  TimeMode mode = TimeMode::continuous;
  double rtol = 1e-7;
  double atol = 1e-10;
  double max_step = 0.5;     ///< [s], continuous mode
  double control_rate = 30;  ///< [Hz], sampled mode: measurement (camera frame) rate
  /// Sampled mode: law evaluations per measurement. 1 is a plain zero-order hold;
  /// N > 1 re-evaluates the law N times per frame on the robot's own bearing and
  /// subtended angle predicted from odometry against the last measured target position.
  int prediction_substeps = 1;
  /// Sampled mode, Remark 6 only: the heading loop closed this many times per law
  /// evaluation on the robot's own heading (heading_command: the outer terms held), as a
  /// wheel controller does between frames. 1: (v, w) held like any other law.
  int heading_substeps = 1;
  double output_rate = 20;  ///< [Hz], rows of trajectory.csv
};

enum class MeasurementKind {
  ideal,   ///< exact geometry (+ optional noise)
  vision,  ///< render -> perception, every robot's camera at control_rate
};

struct MeasurementNoise {
  double phi_std = 0.0;   ///< [rad]
  double beta_std = 0.0;  ///< [rad]
  double rho_std = 0.0;   ///< [m], position law only
  bool any() const { return phi_std > 0 || beta_std > 0 || rho_std > 0; }
};

// ---- The field lists of the structs above (enclose/sim/archive.hpp walks them). ----

template <class A>
void describe(A& a, IntegratorSpec& s) {
  a.choice("mode", s.mode,
           config::Names<TimeMode>{{"continuous", TimeMode::continuous}, {"sampled", TimeMode::sampled}});
  a.number("rtol", s.rtol, config::in_open(0, 1));
  a.number("atol", s.atol, config::greater_than(0));
  a.number("max_step", s.max_step, config::greater_than(0, "s"));
  // Beyond any camera's or logger's rate; unbounded, a sampled run of 1e12 Hz took a step
  // per picosecond and never ended (the fault corpus's control_rate-2).
  a.number("control_rate", s.control_rate, config::in_open(0, 1e5, "Hz"));
  a.number("output_rate", s.output_rate, config::in_open(0, 1e5, "Hz"));
  a.whole("prediction_substeps", s.prediction_substeps, 1, 1000);
  a.whole("heading_substeps", s.heading_substeps, 1, 1000);
}

template <class A>
void describe(A& a, MeasurementNoise& n) {
  a.number("phi_std", n.phi_std, config::at_least(0));
  a.number("beta_std", n.beta_std, config::at_least(0));
  a.number("rho_std", n.rho_std, config::at_least(0));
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

struct Model {
  std::string name;
  std::string source_file;  ///< where it was loaded from, for messages
  double duration = 60.0;
  int s = -1;                  ///< direction convention (NOTES.md)
  bool s_inferred = false;     ///< chosen from the initial layout ("direction: auto")
  double sensor_offset = 0.2;  ///< d [m]
  double target_radius = 1.0;  ///< r0 [m]
  double robot_radius = 0.5;   ///< safety radius r_i [m]
  /// The robots' actuator limits: a command beyond either is scaled down, (v, w)
  /// together, which keeps the direction of p_s' (infinite: the paper's unbounded law).
  double max_speed = std::numeric_limits<double>::infinity();      ///< |v| [m/s]
  double max_turn_rate = std::numeric_limits<double>::infinity();  ///< |w| [rad/s]
  control::Variant variant = control::Variant::bearing;
  bool precision = true;  ///< false: Remark 8 (constant funnels)
  double eps = 0.01;      ///< shared by every robot's law
  double wbar = 0.5;
  double guard_margin = 1e-3;
  FunnelSpec radial_funnel;  ///< beta (or rho) funnels
  FunnelSpec alpha_funnel;
  /// Remark 6: each robot steers its heading towards the desired velocity u_id
  /// instead of inverting G of (3): required at d = 0, `controller.heading_loop` for any d.
  bool heading_loop = false;
  /// The heading funnel |e_theta| < O_theta(t) <= pi/2 (symmetric: initial_upper is
  /// `initial`, initial_lower equals it).
  FunnelSpec heading_funnel{0.1, 0.3, 1.4, 1.4};
  std::string description;
  std::vector<RobotSpec> robots;
  TargetMotion target;
  IntegratorSpec integrator;
  MeasurementKind measurement = MeasurementKind::ideal;
  MeasurementNoise noise;
  /// `measurement.link`: how each robot's bearing reaches its neighbours, whatever
  /// measures it (the cameras or the ideal source).
  LinkSpec link;
  VisionSpec vision;  ///< the `camera:` and `scene:` sections (renderer, images)
  std::uint64_t seed = 1;
  /// The command-line overrides this model was loaded with ("--set KEY=VALUE", "--seed N"),
  /// recorded as comments of the resolved config.
  std::vector<std::string> overrides;
  /// robots.generate: the generator as written (flow YAML; empty: robots.list was
  /// written) and how many draws it rejected before one met Assumption 1.
  std::string generated_from;
  long long generated_rejections = 0;

  int n() const { return static_cast<int>(robots.size()); }
  /// Bounds of the closing pair alpha_{n,1} = 2 pi - sum alpha_{i,i+} (10), implied by the others.
  Bounds closing_alpha() const;
};

/// The world the cameras see at a simulation snapshot (robot poses, target position).
render::World world_at(const Model& model, const VisionSpec& vision, const std::vector<Eigen::Vector3d>& poses,
                       const Eigen::Vector2d& target_W, double target_yaw);

struct Model;
/// Remark 1 at load time: the camera must see the whole target at beta_max, with
/// room for the pan servo's lag. Throws std::invalid_argument naming the numbers.
void check_field_of_view(const Model& model);

}  // namespace enclose::sim
