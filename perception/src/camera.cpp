#include "enclose/perception/camera.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace enclose::perception {

Intrinsics Intrinsics::from_horizontal_fov(int width, int height, double hfov_rad) {
  Intrinsics k;
  k.width = width;
  k.height = height;
  k.fx = k.fy = 0.5 * width / std::tan(0.5 * hfov_rad);
  k.cx = 0.5 * width - 0.5;
  k.cy = 0.5 * height - 0.5;
  return k;
}

double Intrinsics::horizontal_fov() const {
  // The outer edges of the first and last pixel columns.
  return std::atan((cx + 0.5) / fx) + std::atan((width - 0.5 - cx) / fx);
}

Eigen::Vector2d CameraModel::distort(const Eigen::Vector2d& xy) const {
  const Distortion& d = distortion;
  const double x = xy.x(), y = xy.y();
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
  return {x * radial + 2 * d.p1 * x * y + d.p2 * (r2 + 2 * x * x),
          y * radial + d.p1 * (r2 + 2 * y * y) + 2 * d.p2 * x * y};
}

Eigen::Vector2d CameraModel::undistort(const Eigen::Vector2d& target) const {
  if (!distortion.any()) return target;
  Eigen::Vector2d xy = target;
  for (int it = 0; it < 30; ++it) {
    const Eigen::Vector2d r = distort(xy) - target;
    if (r.norm() < 1e-14) break;
    // Jacobian by central differences: distort() is a low-order polynomial.
    const double h = 1e-7;
    Eigen::Matrix2d J;
    J.col(0) = (distort(xy + Eigen::Vector2d(h, 0)) - distort(xy - Eigen::Vector2d(h, 0))) / (2 * h);
    J.col(1) = (distort(xy + Eigen::Vector2d(0, h)) - distort(xy - Eigen::Vector2d(0, h))) / (2 * h);
    xy -= J.partialPivLu().solve(r);
  }
  return xy;
}

Eigen::Vector2d CameraModel::project(const Eigen::Vector3d& p_C) const {
  const Eigen::Vector2d xd = distort(Eigen::Vector2d(p_C.x() / p_C.z(), p_C.y() / p_C.z()));
  return {intrinsics.fx * xd.x() + intrinsics.cx, intrinsics.fy * xd.y() + intrinsics.cy};
}

Eigen::Vector3d CameraModel::back_project(const Eigen::Vector2d& px) const {
  const Eigen::Vector2d xd((px.x() - intrinsics.cx) / intrinsics.fx, (px.y() - intrinsics.cy) / intrinsics.fy);
  const Eigen::Vector2d xy = undistort(xd);
  return Eigen::Vector3d(xy.x(), xy.y(), 1.0).normalized();
}

std::string camera_model_problem(const CameraModel& camera) {
  const Intrinsics& k = camera.intrinsics;
  const Distortion& d = camera.distortion;
  auto problem = [](const char* field, double value, const std::string& rule) {
    std::ostringstream o;
    o << field << " = " << value << ": " << rule;
    return o.str();
  };
  const std::string side = "must be 1.." + std::to_string(kMaxImageSide) + " pixels";
  if (k.width < 1 || k.width > kMaxImageSide) return problem("width", k.width, side);
  if (k.height < 1 || k.height > kMaxImageSide) return problem("height", k.height, side);
  if (!(std::isfinite(k.fx) && k.fx > 0 && k.fx < 1e7)) return problem("fx", k.fx, "must be finite, > 0 and < 1e7");
  if (!(std::isfinite(k.fy) && k.fy > 0 && k.fy < 1e7)) return problem("fy", k.fy, "must be finite, > 0 and < 1e7");
  if (!(k.cx >= -0.5 && k.cx <= k.width - 0.5))
    return problem("cx", k.cx, "the principal point must lie in the image (-0.5 .. width - 0.5)");
  if (!(k.cy >= -0.5 && k.cy <= k.height - 0.5))
    return problem("cy", k.cy, "the principal point must lie in the image (-0.5 .. height - 0.5)");
  const double coefficients[] = {d.k1, d.k2, d.p1, d.p2, d.k3};
  for (double c : coefficients)
    if (!(std::isfinite(c) && std::abs(c) < 1e6))
      return problem("distortion", c, "coefficients must be finite (|c| < 1e6)");
  return "";
}

Eigen::Isometry3d camera_to_world(const Eigen::Vector2d& p_WS, double height, double yaw, double tilt) {
  const Eigen::Vector3d forward(std::cos(yaw) * std::cos(tilt), std::sin(yaw) * std::cos(tilt), -std::sin(tilt));
  const Eigen::Vector3d right(std::sin(yaw), -std::cos(yaw), 0.0);
  const Eigen::Vector3d down = forward.cross(right);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = right;
  T.linear().col(1) = down;
  T.linear().col(2) = forward;
  T.translation() = Eigen::Vector3d(p_WS.x(), p_WS.y(), height);
  return T;
}

}  // namespace enclose::perception
