#include "enclose/sim/bearing_estimator.hpp"

#include <algorithm>
#include <cmath>

#include "enclose/perception/angles.hpp"

namespace enclose::sim {

using perception::wrap_pi;

namespace {
/// After this many frames without a used measurement the last target estimate is
/// stale enough that the outlier test would lock perception out: accept again.
constexpr int kReacquireAfterFrames = 5;
}  // namespace

EstimatorState::EstimatorState(int robots)
    : has_anchor(robots, false), anchor(robots, Eigen::Vector2d::Zero()), held_frames(robots, 0) {}

Estimate estimate_bearing(const Model& model, const VisionLoopSpec& loop, int robot, const Eigen::Vector3d& pose,
                          bool valid, double phi, double beta, EstimatorState& state) {
  const std::size_t i = static_cast<std::size_t>(robot);
  Estimate e;
  BearingMeasurement predicted;
  if (state.has_anchor[i]) predicted = true_measurement(model, pose, state.anchor[i]);
  if (valid)
    e.outlier = state.has_anchor[i] && state.held_frames[i] < kReacquireAfterFrames && predicted.valid &&
                (std::abs(wrap_pi(phi - predicted.phi)) > loop.outlier_rad ||
                 std::abs(beta - predicted.beta) > loop.outlier_rad);
  if (valid && !e.outlier) {
    e.m.phi = phi;
    e.m.beta = beta;
    e.m.rho = model.target_radius / std::sin(beta);
    e.m.valid = true;
    e.used = true;
    state.anchor[i] = measured_target_position(model, pose, e.m);
    state.has_anchor[i] = true;
    state.held_frames[i] = 0;
  } else if (state.has_anchor[i] && state.held_frames[i] < loop.hold_frames && predicted.valid) {
    // Hold: the last target estimate, seen from where odometry says the robot is now.
    e.m = predicted;
    e.held = true;
    ++state.held_frames[i];
  } else {
    ++state.held_frames[i];
  }
  return e;
}

double servo_pan(const VisionLoopSpec& loop, double pan, double heading, double target_phi, double dt) {
  const double error = wrap_pi(target_phi - (heading + pan));
  const double step = std::clamp(loop.pan_gain * error * dt, -loop.pan_max_rate * dt, loop.pan_max_rate * dt);
  return std::clamp(wrap_pi(pan + step), -loop.pan_max_angle, loop.pan_max_angle);
}

}  // namespace enclose::sim
