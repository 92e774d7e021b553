#pragma once
/// @file
/// Two stages of the camera loop between perception and the laws, each with its dynamic
/// state in the run's State: the bearing estimator (the outlier gate against the last
/// target estimate; hold and predict from odometry while no measurement is usable) and
/// the pan servo (each camera turned towards the target). Plain geometry: they know the
/// measurement only as a valid flag, phi and beta.

#include <Eigen/Core>
#include <vector>

#include "enclose/sim/measurement.hpp"
#include "enclose/sim/model.hpp"

namespace enclose::sim {

/// The estimator's state, per robot.
struct EstimatorState {
  std::vector<bool> has_anchor;
  std::vector<Eigen::Vector2d> anchor;  ///< the last target position each robot measured
  std::vector<int> held_frames;         ///< frames since its last used measurement

  explicit EstimatorState(int robots = 0);
};

/// What the estimator made of one robot's frame.
struct Estimate {
  BearingMeasurement m;  ///< what the law gets (valid false: nothing)
  bool used = false;     ///< the measurement itself
  bool outlier = false;  ///< the measurement was rejected against the prediction
  bool held = false;     ///< the prediction instead of a measurement
};

/// Robot `robot`'s frame at `pose`: perception's `valid`, `phi`, `beta`. A measurement
/// farther than loop.outlier_rad from the prediction (the last target estimate seen from
/// where odometry says the robot is) is rejected, unless the estimate has gone stale (5
/// frames without a used one: the estimate, not the camera, is then wrong). Without a
/// usable measurement the prediction is held for up to loop.hold_frames; then nothing.
Estimate estimate_bearing(const Model& model, const VisionLoopSpec& loop, int robot, const Eigen::Vector3d& pose,
                          bool valid, double phi, double beta, EstimatorState& state);

/// The pan servo's next pan angle: proportional on the target's offset from the optical
/// axis (`target_phi` against heading + pan), rate and angle limited.
double servo_pan(const VisionLoopSpec& loop, double pan, double heading, double target_phi, double dt);

}  // namespace enclose::sim
