#include <cmath>

#include "enclose/sim/model.hpp"

namespace enclose::sim {

namespace {
// Leg index and distance along it for the waypoint motion at time t.
struct LegPoint {
  std::size_t leg;
  double along;
  bool finished;
};
LegPoint locate(const TargetMotion& m, double t) {
  double remaining = std::max(0.0, t) * m.speed;
  for (std::size_t k = 0; k + 1 < m.points.size(); ++k) {
    const double len = (m.points[k + 1] - m.points[k]).norm();
    if (remaining < len) return {k, remaining, false};
    remaining -= len;
  }
  return {m.points.size() - 1, 0.0, true};
}
}  // namespace

Eigen::Vector2d TargetMotion::position(double t) const {
  switch (type) {
    case Type::stationary:
      return start;
    case Type::constant_velocity:
      return start + velocity * t;
    case Type::sine_drift:
      // integral of vy + a sin(w t) is vy t + (a / w)(1 - cos(w t))
      return start +
             Eigen::Vector2d(velocity.x() * t, velocity.y() * t + amplitude / omega * (1.0 - std::cos(omega * t)));
    case Type::circle:
      return center + radius * Eigen::Vector2d(std::cos(phase + omega * t), std::sin(phase + omega * t));
    case Type::waypoints: {
      const LegPoint p = locate(*this, t);
      if (p.finished) return points.back();
      const Eigen::Vector2d dir = (points[p.leg + 1] - points[p.leg]).normalized();
      return points[p.leg] + dir * p.along;
    }
  }
  return start;
}

Eigen::Vector2d TargetMotion::velocity_at(double t) const {
  switch (type) {
    case Type::stationary:
      return Eigen::Vector2d::Zero();
    case Type::constant_velocity:
      return velocity;
    case Type::sine_drift:
      return {velocity.x(), velocity.y() + amplitude * std::sin(omega * t)};
    case Type::circle:
      return radius * omega * Eigen::Vector2d(-std::sin(phase + omega * t), std::cos(phase + omega * t));
    case Type::waypoints: {
      const LegPoint p = locate(*this, t);
      if (p.finished) return Eigen::Vector2d::Zero();
      return (points[p.leg + 1] - points[p.leg]).normalized() * speed;
    }
  }
  return Eigen::Vector2d::Zero();
}

double TargetMotion::speed_bound() const {
  switch (type) {
    case Type::stationary:
      return 0.0;
    case Type::constant_velocity:
      return velocity.norm();
    case Type::sine_drift:
      return std::hypot(std::abs(velocity.x()), std::abs(velocity.y()) + std::abs(amplitude));
    case Type::circle:
      return std::abs(radius * omega);
    case Type::waypoints:
      return speed;
  }
  return 0.0;
}

Bounds Model::closing_alpha() const {
  Bounds b{2 * M_PI, 2 * M_PI, 2 * M_PI};
  for (int i = 0; i + 1 < n(); ++i) {
    b.min -= robots[i].alpha.max;
    b.desired -= robots[i].alpha.desired;
    b.max -= robots[i].alpha.min;
  }
  return b;
}

}  // namespace enclose::sim
