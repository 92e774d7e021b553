#include "enclose/render/geometry.hpp"

#include <cassert>
#include <cmath>

namespace enclose::render {

Tangents tangent_points(const Eigen::Vector2d& center, double radius, const Eigen::Vector2d& eye_xy) {
  const Eigen::Vector2d delta = center - eye_xy;
  Tangents t;
  t.distance = delta.norm();
  assert(t.distance > radius);
  t.phi = std::atan2(delta.y(), delta.x());
  t.beta = std::asin(radius / t.distance);
  const double length = std::sqrt(t.distance * t.distance - radius * radius);
  t.left = eye_xy + length * Eigen::Vector2d(std::cos(t.phi + t.beta), std::sin(t.phi + t.beta));
  t.right = eye_xy + length * Eigen::Vector2d(std::cos(t.phi - t.beta), std::sin(t.phi - t.beta));
  return t;
}

Eigen::Vector3d project_homogeneous(const perception::Intrinsics& K, const Eigen::Isometry3d& T_CW,
                                    const Eigen::Vector3d& p_W) {
  const Eigen::Vector3d p = T_CW * p_W;
  return {K.fx * p.x() + K.cx * p.z(), K.fy * p.y() + K.cy * p.z(), p.z()};
}

Eigen::Vector3d vertical_line_in_image(const perception::Intrinsics& K, const Eigen::Isometry3d& T_CW,
                                       const Eigen::Vector2d& xy, const Eigen::Vector3d& inside_W) {
  // Two points of the vertical line, 1 m apart; their homogeneous images span the line.
  const Eigen::Vector3d a = project_homogeneous(K, T_CW, Eigen::Vector3d(xy.x(), xy.y(), 0.0));
  const Eigen::Vector3d b = project_homogeneous(K, T_CW, Eigen::Vector3d(xy.x(), xy.y(), 1.0));
  Eigen::Vector3d line = a.cross(b);
  line /= line.head<2>().norm();
  // A homogeneous point x~ = (u w, v w, w) is on the positive side when (l . x~) / w > 0.
  const Eigen::Vector3d in = project_homogeneous(K, T_CW, inside_W);
  if (line.dot(in) * in.z() < 0) line = -line;
  return line;
}

}  // namespace enclose::render
