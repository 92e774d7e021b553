#include "enclose/sim/dynamics.hpp"

#include <cmath>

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
  return {pose.x() + r * (std::sin(th + dth) - std::sin(th)), pose.y() - r * (std::cos(th + dth) - std::cos(th)),
          th + dth};
}

}  // namespace enclose::sim
