#pragma once
/// @file
/// Unicycle kinematics (1) with the sensor offset d, exact bearing geometry,
/// measurement sources, and the evaluation of every robot's law.

#include <Eigen/Core>
#include <random>
#include <vector>

#include "enclose/control/enclosing_law.hpp"
#include "enclose/sim/model.hpp"
#include "enclose/sim/state.hpp"

namespace enclose::sim {

/// p_s = p + d [cos th, sin th] (Section II).
Eigen::Vector2d sensor_point(const Eigen::Vector3d& pose, double d);

/// Integrates (1) exactly over dt with v, w held: a circular arc (a line when w = 0).
Eigen::Vector3d advance_unicycle(const Eigen::Vector3d& pose, double v, double w, double dt);

/// What a robot's sensor reports, or the true geometry.
struct Measurement {
  double phi = 0.0;   ///< bearing to the target centre [rad]
  double beta = 0.0;  ///< half the subtended angle [rad]
  double rho = 0.0;   ///< range to the target centre [m]
  bool valid = false; ///< false: the law must not use it (e.g. the sensor is inside the disk)
};

/// Exact phi, beta = asin(r0 / rho) and rho (5) of the robot at `pose`.
Measurement true_measurement(const Model& model, const Eigen::Vector3d& pose,
                             const Eigen::Vector2d& target);

/// Where a measurement puts the target centre: the sensor point plus rho along phi,
/// rho = r0 / sin(beta) for the bearing law (the inverse of true_measurement).
Eigen::Vector2d measured_target_position(const Model& model, const Eigen::Vector3d& pose, const Measurement& m);

/// Where the controllers' measurements come from. The ideal source reads the
/// geometry; the vision source (render -> perception) plugs in here.
class MeasurementSource {
 public:
  virtual ~MeasurementSource() = default;
  /// Fills one measurement per robot for the state at time state.t.
  virtual void measure(const Model& model, const State& state, std::vector<Measurement>& out) = 0;
  /// What the neighbours hold of each robot's measurement at time t (a link with
  /// latency and loss, possibly extrapolated between messages); null: the
  /// measurements themselves.
  virtual const std::vector<Measurement>* communicated(double /*t*/) { return nullptr; }
};

/// Exact geometry plus optional zero-mean Gaussian noise from a seeded generator.
class IdealMeasurementSource final : public MeasurementSource {
 public:
  explicit IdealMeasurementSource(const Model& model);
  void measure(const Model& model, const State& state, std::vector<Measurement>& out) override;

 private:
  MeasurementNoise noise_;
  std::mt19937_64 rng_;
};

/// Applies the robots' actuator limits: a command beyond max_speed or max_turn_rate is
/// scaled down, (v, w) together, and flagged `saturated`.
void limit_command(const Model& model, control::LawOutput& command);

/// Evaluates every robot's law from the measurements; robot i uses phi of robot
/// i+1 as its neighbour's bearing (communicated). An invalid measurement gives a
/// zero command for that robot (and for the follower that needs its bearing as
/// phi_next) and is counted by the caller through LawOutput::invalid_input.
/// `neighbour_meas` (optional) is what the neighbours communicated, when it differs
/// from what each robot uses for itself (e.g. its own odometry-predicted bearing).
void evaluate_laws(const Model& model, double t, const std::vector<double>& vhat,
                   const std::vector<Eigen::Vector3d>& pose, const std::vector<Measurement>& meas,
                   std::vector<control::LawOutput>& out,
                   const std::vector<Measurement>* neighbour_meas = nullptr);

}  // namespace enclose::sim
