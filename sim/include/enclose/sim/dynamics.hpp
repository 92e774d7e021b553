#pragma once
/// @file
/// Unicycle kinematics (1) with the sensor offset d.

#include <Eigen/Core>

namespace enclose::sim {

/// p_s = p + d [cos th, sin th] (Section II).
Eigen::Vector2d sensor_point(const Eigen::Vector3d& pose, double d);

/// Integrates (1) exactly over dt with v, w held: a circular arc (a line when w = 0).
Eigen::Vector3d advance_unicycle(const Eigen::Vector3d& pose, double v, double w, double dt);

}  // namespace enclose::sim
