#include "enclose/sim/model.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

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

render::World world_at(const Model& model, const VisionSpec& vision, const std::vector<Eigen::Vector3d>& poses,
                       const Eigen::Vector2d& target_W, double target_yaw) {
  render::World w;
  w.target_center_W = target_W;
  w.target_radius = model.target_radius;
  w.target_yaw = target_yaw;
  w.target = vision.target;
  w.robot_poses = poses;
  w.sensor_offset = model.sensor_offset;
  w.robot = vision.robot;
  w.clutter = vision.clutter;
  w.lighting = vision.lighting;
  w.ground = vision.ground;
  return w;
}

void check_field_of_view(const Model& model) {
  const double hfov = model.vision.mount.model.intrinsics.horizontal_fov();
  double beta_max = 0;
  for (const RobotSpec& r : model.robots) beta_max = std::max(beta_max, r.radial.max);
  // The whole target at beta_max plus 0.1 rad for the pan servo's lag.
  const double need = 2 * beta_max + 0.1;
  if (!(hfov >= need)) {
    std::ostringstream os;
    os << "horizontal field of view = " << hfov << " rad: must be >= 2 beta_max + 0.1 = " << need
       << " rad (Remark 1: the whole target in view at beta_max, with room for the pan servo)";
    throw std::invalid_argument(os.str());
  }
}

}  // namespace enclose::sim
