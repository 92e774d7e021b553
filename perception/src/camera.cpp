#include "enclose/perception/camera.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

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

const char* to_string(DistortionModel model) {
  switch (model) {
    case DistortionModel::plumb_bob:
      return "plumb_bob";
    case DistortionModel::rational_polynomial:
      return "rational_polynomial";
    case DistortionModel::equidistant:
      return "equidistant";
  }
  return "?";
}

std::vector<double> Distortion::coefficients() const {
  switch (model) {
    case DistortionModel::plumb_bob:
      return {k1, k2, p1, p2, k3};
    case DistortionModel::rational_polynomial:
      return {k1, k2, p1, p2, k3, k4, k5, k6};
    case DistortionModel::equidistant:
      return {k1, k2, k3, k4};
  }
  return {};
}

Distortion make_distortion(const std::string& model, const std::vector<double>& c) {
  Distortion d;
  const std::size_t n = c.size();
  auto at = [&](std::size_t i) { return i < n ? c[i] : 0.0; };
  if (model.empty() || model == "plumb_bob") {
    // OpenCV writes 4, 5, 8 or more; zeros past the fifth are plumb_bob exactly.
    if (n != 0 && n != 4 && n != 5 && n != 8 && n != 12 && n != 14)
      throw std::invalid_argument("plumb_bob takes 5 coefficients k1, k2, p1, p2, k3 (or 4), not " + std::to_string(n));
    bool higher = false;
    for (std::size_t i = 5; i < n; ++i) higher |= c[i] != 0;
    if (higher && (n != 8 || !model.empty()))
      throw std::invalid_argument(
          std::to_string(n) + " coefficients with nonzero ones past k3: thin-prism and tilt terms are not supported");
    d = {at(0), at(1), at(2), at(3), at(4), at(5), at(6), at(7)};
    d.model = higher ? DistortionModel::rational_polynomial : DistortionModel::plumb_bob;
  } else if (model == "rational_polynomial") {
    if (n != 8)
      throw std::invalid_argument("rational_polynomial takes 8 coefficients k1, k2, p1, p2, k3, k4, k5, k6, not " +
                                  std::to_string(n));
    d = {c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]};
    d.model = DistortionModel::rational_polynomial;
  } else if (model == "equidistant" || model == "fisheye") {
    if (n != 4) throw std::invalid_argument(model + " takes 4 coefficients k1, k2, k3, k4, not " + std::to_string(n));
    d.k1 = c[0], d.k2 = c[1], d.k3 = c[2], d.k4 = c[3];
    d.model = DistortionModel::equidistant;
  } else {
    throw std::invalid_argument("'" + model +
                                "' is not a distortion model this reads (plumb_bob, rational_polynomial, equidistant)");
  }
  return d;
}

Eigen::Vector2d CameraModel::distort(const Eigen::Vector2d& xy) const {
  const Distortion& d = distortion;
  const double x = xy.x(), y = xy.y();
  const double r2 = x * x + y * y;
  if (d.model == DistortionModel::equidistant) {
    // cv::fisheye: the angle from the axis, polynomial in it, back to a radius.
    const double r = std::sqrt(r2);
    if (r < 1e-15) return xy;
    const double theta = std::atan(r), t2 = theta * theta;
    const double theta_d = theta * (1 + t2 * (d.k1 + t2 * (d.k2 + t2 * (d.k3 + t2 * d.k4))));
    return xy * (theta_d / r);
  }
  double radial = 1 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
  if (d.model == DistortionModel::rational_polynomial) radial /= 1 + r2 * (d.k4 + r2 * (d.k5 + r2 * d.k6));
  return {x * radial + 2 * d.p1 * x * y + d.p2 * (r2 + 2 * x * x),
          y * radial + d.p1 * (r2 + 2 * y * y) + 2 * d.p2 * x * y};
}

Eigen::Vector2d CameraModel::undistort(const Eigen::Vector2d& target) const {
  if (!distortion.any()) return target;
  if (distortion.model == DistortionModel::equidistant) {
    // Radial only: theta from theta_d by Newton on the polynomial, then r = tan(theta).
    const Distortion& d = distortion;
    const double theta_d = target.norm();
    if (theta_d < 1e-15) return target;
    double theta = theta_d;
    for (int it = 0; it < 50; ++it) {
      const double t2 = theta * theta;
      const double f = theta * (1 + t2 * (d.k1 + t2 * (d.k2 + t2 * (d.k3 + t2 * d.k4)))) - theta_d;
      const double df = 1 + t2 * (3 * d.k1 + t2 * (5 * d.k2 + t2 * (7 * d.k3 + t2 * 9 * d.k4)));
      const double step = f / df;
      theta -= step;
      if (std::abs(step) < 1e-16) break;
    }
    return target * (std::tan(theta) / theta_d);
  }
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

Eigen::Vector2d CameraModel::distorted_pixel(const Eigen::Vector2d& undistorted_px) const {
  if (!distortion.any()) return undistorted_px;
  const Intrinsics& K = intrinsics;
  return project({(undistorted_px.x() - K.cx) / K.fx, (undistorted_px.y() - K.cy) / K.fy, 1.0});
}

Eigen::Vector2d CameraModel::undistorted_pixel(const Eigen::Vector2d& distorted_px) const {
  if (!distortion.any()) return distorted_px;
  const Intrinsics& K = intrinsics;
  const Eigen::Vector2d xy = undistort({(distorted_px.x() - K.cx) / K.fx, (distorted_px.y() - K.cy) / K.fy});
  return {K.fx * xy.x() + K.cx, K.fy * xy.y() + K.cy};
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
  const double coefficients[] = {d.k1, d.k2, d.p1, d.p2, d.k3, d.k4, d.k5, d.k6};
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
