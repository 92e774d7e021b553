#pragma once
/// @file
/// What a robot's sensor reports of the target (the controllers' input), and the exact
/// geometry it is measured against.

#include <Eigen/Core>

namespace enclose::sim {

struct Model;  // model.hpp (which holds the link, whose messages are these)

/// The bearing-angle measurement a law consumes (perception::Measurement is the image-side
/// result it is made from).
struct BearingMeasurement {
  double phi = 0.0;    ///< bearing to the target centre [rad]
  double beta = 0.0;   ///< half the subtended angle [rad]
  double rho = 0.0;    ///< range to the target centre [m]
  bool valid = false;  ///< false: the law must not use it (e.g. the sensor is inside the disk)
};

/// Exact phi, beta = asin(r0 / rho) and rho (5) of the robot at `pose`.
BearingMeasurement true_measurement(const Model& model, const Eigen::Vector3d& pose, const Eigen::Vector2d& target);

/// Where a measurement puts the target centre: the sensor point plus rho along phi,
/// rho = r0 / sin(beta) for the bearing law (the inverse of true_measurement).
Eigen::Vector2d measured_target_position(const Model& model, const Eigen::Vector3d& pose, const BearingMeasurement& m);

}  // namespace enclose::sim
