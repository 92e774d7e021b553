#include "enclose/sim/measurement_source.hpp"

#include <cmath>
#include <limits>

#include "enclose/sim/dynamics.hpp"

namespace enclose::sim {

BearingMeasurement true_measurement(const Model& model, const Eigen::Vector3d& pose, const Eigen::Vector2d& target) {
  const Eigen::Vector2d r = target - sensor_point(pose, model.sensor_offset);
  BearingMeasurement m;
  m.rho = r.norm();
  m.phi = std::atan2(r.y(), r.x());
  // Inside the disk there is no tangent: beta is undefined, the measurement invalid.
  m.valid = m.rho > model.target_radius;
  m.beta = m.valid ? std::asin(model.target_radius / m.rho) : std::numeric_limits<double>::quiet_NaN();
  return m;
}

Eigen::Vector2d measured_target_position(const Model& model, const Eigen::Vector3d& pose, const BearingMeasurement& m) {
  const double rho = model.variant == control::Variant::bearing ? model.target_radius / std::sin(m.beta) : m.rho;
  return sensor_point(pose, model.sensor_offset) + rho * control::bearing_vector(m.phi);
}

IdealMeasurementSource::IdealMeasurementSource(const Model& model) : noise_(model.noise), link_(model.link) {}

std::unique_ptr<SourceState> IdealMeasurementSource::initial_state(const Model& model) const {
  return std::make_unique<IdealSourceState>(model.seed, model.n());
}

void IdealMeasurementSource::measure(const Model& model, double t, const std::vector<Eigen::Vector3d>& pose,
                                     SourceState* state, std::vector<BearingMeasurement>& out) {
  const Eigen::Vector2d p0 = model.target.position(t);
  out.resize(pose.size());
  for (std::size_t i = 0; i < pose.size(); ++i) out[i] = true_measurement(model, pose[i], p0);
  if (!noise_.any() && !link_.active()) return;
  IdealSourceState& s = source_state<IdealSourceState>(state, "IdealMeasurementSource");
  if (noise_.any()) {
    std::normal_distribution<double> gauss(0.0, 1.0);
    for (std::size_t i = 0; i < pose.size(); ++i) {
      // Draw all three every time so one robot's stream does not depend on another's validity.
      const double n_phi = gauss(s.rng), n_beta = gauss(s.rng), n_rho = gauss(s.rng);
      out[i].phi += noise_.phi_std * n_phi;
      out[i].beta += noise_.beta_std * n_beta;
      out[i].rho += noise_.rho_std * n_rho;
    }
  }
  if (link_.active()) {
    // Sampled mode only (the scenario checks it): one call per measurement tick.
    const bool first = s.last_t < 0;
    const double dt = first ? 1.0 / model.integrator.control_rate : t - s.last_t;
    s.last_t = t;
    transmit_bearings(link_, t, dt, first, out, {}, s.rng, s.link);
  }
}

const std::vector<BearingMeasurement>* IdealMeasurementSource::communicated(double t, const SourceState* state) {
  if (!link_.active()) return nullptr;
  received_bearings(link_, t, source_state<const IdealSourceState>(state, "IdealMeasurementSource").link, received_);
  return &received_;
}

// Beside the source, whose initial state it takes (state.cpp holds the other overload).
State State::initial(const Model& model, const MeasurementSource& source) {
  State s = initial(model);
  s.source = SourceStateCopy(source.initial_state(model));
  return s;
}

}  // namespace enclose::sim
