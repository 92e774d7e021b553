#pragma once
// The scenario's layout at t = 0: the direction s inferred where the file says auto, and
// Assumption 1 (with Remark 6's heading condition) checked on the true geometry.
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "enclose/sim/measurement.hpp"
#include "enclose/sim/model.hpp"
#include "enclose/sim/yaml_reader.hpp"

namespace enclose::sim::detail {

/// The radial key of the model's law (beta for the bearing law, rho for the position one).
inline const char* radial_key_of(const Model& m) { return m.variant == control::Variant::bearing ? "beta" : "rho"; }
/// A robot's path in messages.
inline std::string robot_path(int i) { return "robots.list[" + std::to_string(i) + "]"; }

/// direction: auto (read as 0) is inferred from the layout; returns the true measurements
/// at t = 0 it was judged on.
std::vector<BearingMeasurement> resolve_direction(const Reader& r, Model& m);

/// Assumption 1 at t = 0, on the funnel at t = 0 (which lies inside the safety bounds);
/// InitialConditionError naming the robot or pair.
void check_initial_layout(const Reader& r, const YAML::Node& root, const Model& m,
                          const std::vector<BearingMeasurement>& meas0);

}  // namespace enclose::sim::detail
