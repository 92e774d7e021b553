#pragma once
/// @file
/// Every robot's law evaluated from the measurements, and the actuator limits.

#include <Eigen/Core>
#include <vector>

#include "enclose/control/enclosing_law.hpp"
#include "enclose/sim/measurement.hpp"
#include "enclose/sim/model.hpp"

namespace enclose::sim {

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
                   const std::vector<Eigen::Vector3d>& pose, const std::vector<BearingMeasurement>& meas,
                   std::vector<control::LawOutput>& out,
                   const std::vector<BearingMeasurement>* neighbour_meas = nullptr);

}  // namespace enclose::sim
