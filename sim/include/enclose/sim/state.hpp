#pragma once
/// @file
/// The dynamic state of a run (MuJoCo's mjData) and the closed-loop events it
/// counts instead of failing.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "enclose/sim/model.hpp"

namespace enclose::sim {

/// Anomalies of the closed loop, counted (never fatal).
struct EventCounts {
  std::int64_t guard_radial = 0;      ///< the barrier guard held e_beta (e_rho) inside its funnel
  std::int64_t guard_alpha = 0;       ///< ... held e_alpha inside its funnel
  std::int64_t guard_heading = 0;     ///< ... held e_theta inside its funnel (Remark 6)
  std::int64_t invalid_measurement = 0;  ///< a measurement the law could not use
  std::int64_t saturated = 0;  ///< commands scaled down to max_speed / max_turn_rate
};

struct State {
  double t = 0.0;
  std::vector<Eigen::Vector3d> pose;  ///< per robot x, y, theta
  std::vector<double> vhat;           ///< per robot adaptive estimate
  std::vector<EventCounts> events;    ///< per robot
  std::int64_t steps = 0;             ///< accepted integrator steps (or control ticks)
  std::int64_t rejected_steps = 0;
  std::int64_t rhs_evaluations = 0;   ///< law evaluations for all robots together

  static State initial(const Model& model);
};

}  // namespace enclose::sim
