#include "enclose/sim/dynamics.hpp"

#include <cmath>
#include <algorithm>
#include <limits>

namespace enclose::sim {

Eigen::Vector2d sensor_point(const Eigen::Vector3d& pose, double d) {
  return {pose.x() + d * std::cos(pose.z()), pose.y() + d * std::sin(pose.z())};
}

Eigen::Vector3d advance_unicycle(const Eigen::Vector3d& pose, double v, double w, double dt) {
  const double th = pose.z();
  const double dth = w * dt;
  // Below this turn the arc formula loses digits to cancellation; the series is exact to O(dth^3).
  if (std::abs(dth) < 1e-6) {
    const double mid = th + 0.5 * dth;
    return {pose.x() + v * dt * std::cos(mid), pose.y() + v * dt * std::sin(mid), th + dth};
  }
  const double r = v / w;
  return {pose.x() + r * (std::sin(th + dth) - std::sin(th)),
          pose.y() - r * (std::cos(th + dth) - std::cos(th)), th + dth};
}

Measurement true_measurement(const Model& model, const Eigen::Vector3d& pose,
                             const Eigen::Vector2d& target) {
  const Eigen::Vector2d r = target - sensor_point(pose, model.sensor_offset);
  Measurement m;
  m.rho = r.norm();
  m.phi = std::atan2(r.y(), r.x());
  // Inside the disk there is no tangent: beta is undefined, the measurement invalid.
  m.valid = m.rho > model.target_radius;
  m.beta = m.valid ? std::asin(model.target_radius / m.rho) : std::numeric_limits<double>::quiet_NaN();
  return m;
}

Eigen::Vector2d measured_target_position(const Model& model, const Eigen::Vector3d& pose, const Measurement& m) {
  const double rho = model.variant == control::Variant::bearing ? model.target_radius / std::sin(m.beta) : m.rho;
  return sensor_point(pose, model.sensor_offset) + rho * control::bearing_vector(m.phi);
}

IdealMeasurementSource::IdealMeasurementSource(const Model& model)
    : noise_(model.noise), rng_(model.seed) {}

void IdealMeasurementSource::measure(const Model& model, const State& state,
                                     std::vector<Measurement>& out) {
  const Eigen::Vector2d p0 = model.target.position(state.t);
  out.resize(state.pose.size());
  std::normal_distribution<double> gauss(0.0, 1.0);
  for (std::size_t i = 0; i < state.pose.size(); ++i) {
    out[i] = true_measurement(model, state.pose[i], p0);
    if (!noise_.any()) continue;
    // Draw all three every time so one robot's stream does not depend on another's validity.
    const double n_phi = gauss(rng_), n_beta = gauss(rng_), n_rho = gauss(rng_);
    out[i].phi += noise_.phi_std * n_phi;
    out[i].beta += noise_.beta_std * n_beta;
    out[i].rho += noise_.rho_std * n_rho;
  }
}

void evaluate_laws(const Model& model, double t, const std::vector<double>& vhat,
                   const std::vector<Eigen::Vector3d>& pose, const std::vector<Measurement>& meas,
                   std::vector<control::LawOutput>& out, const std::vector<Measurement>* neighbour_meas) {
  const std::vector<Measurement>& sent = neighbour_meas ? *neighbour_meas : meas;
  const int n = model.n();
  out.resize(n);
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  for (int i = 0; i < n; ++i) {
    const RobotSpec& r = model.robots[i];
    control::LawInput in;
    in.t = t;
    in.phi = meas[i].valid ? meas[i].phi : kNaN;
    in.beta = meas[i].beta;
    in.rho = meas[i].rho;
    in.heading = pose[i].z();
    in.vhat = vhat[i];
    if (r.law.role == control::Role::follower) in.phi_next = sent[i + 1].valid ? sent[i + 1].phi : kNaN;
    out[i] = control::enclosing_law(r.law, in);
    limit_command(model, out[i]);
  }
}

void limit_command(const Model& model, control::LawOutput& o) {
  const double scale = std::min({1.0, model.max_speed / std::abs(o.v), model.max_turn_rate / std::abs(o.w)});
  if (scale < 1.0) {
    o.v *= scale;
    o.w *= scale;
    o.ps_dot *= scale;
    o.saturated = true;
  }
}

}  // namespace enclose::sim
