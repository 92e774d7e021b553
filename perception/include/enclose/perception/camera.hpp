#pragma once
/// @file
/// The camera model shared by the renderer and perception (no OpenGL here):
/// pinhole intrinsics in OpenCV's pixel convention (pixel centres at integer
/// coordinates), plumb_bob distortion, and the pan-tilt mount at the sensor point.

#include <Eigen/Geometry>
#include <string>
#include <vector>

namespace enclose::perception {

/// Pinhole intrinsics (OpenCV convention: u = fx x + cx, the first pixel's centre at 0).
struct Intrinsics {
  int width = 640;
  int height = 480;
  double fx = 320.0;
  double fy = 320.0;
  double cx = 319.5;
  double cy = 239.5;

  /// Intrinsics with a given horizontal field of view [rad], square pixels, centred.
  static Intrinsics from_horizontal_fov(int width, int height, double hfov_rad);
  double horizontal_fov() const;
  /// K = [fx 0 cx; 0 fy cy; 0 0 1].
  Eigen::Matrix3d matrix() const {
    Eigen::Matrix3d K;
    K << fx, 0, cx, 0, fy, cy, 0, 0, 1;
    return K;
  }
};

/// The lens models ROS's camera_calibration and OpenCV write:
///  - plumb_bob (Brown-Conrady, cv::projectPoints with 5 coefficients k1, k2, p1, p2, k3);
///  - rational_polynomial (cv::projectPoints with 8: k1, k2, p1, p2, k3, k4, k5, k6; the
///    radial factor is (1 + k1 r^2 + k2 r^4 + k3 r^6) / (1 + k4 r^2 + k5 r^4 + k6 r^6));
///  - equidistant (cv::fisheye, ROS's "equidistant": k1..k4 in the fields k1, k2, k3, k4;
///    theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8), theta the
///    angle from the optical axis, p1 = p2 = 0).
enum class DistortionModel { plumb_bob, rational_polynomial, equidistant };
const char* to_string(DistortionModel model);

/// Coefficients in OpenCV's order; which of them mean what depends on `model`.
struct Distortion {
  double k1 = 0, k2 = 0, p1 = 0, p2 = 0, k3 = 0;
  double k4 = 0, k5 = 0, k6 = 0;
  DistortionModel model = DistortionModel::plumb_bob;
  bool any() const { return k1 != 0 || k2 != 0 || p1 != 0 || p2 != 0 || k3 != 0 || k4 != 0 || k5 != 0 || k6 != 0; }
  /// The coefficients as OpenCV lists them for this model (5, 8 or 4 numbers).
  std::vector<double> coefficients() const;
  bool operator==(const Distortion& o) const {
    return model == o.model && k1 == o.k1 && k2 == o.k2 && p1 == o.p1 && p2 == o.p2 && k3 == o.k3 && k4 == o.k4 &&
           k5 == o.k5 && k6 == o.k6;
  }
  bool operator!=(const Distortion& o) const { return !(*this == o); }
};
/// A model by the name ROS writes ("plumb_bob", "rational_polynomial", "equidistant";
/// "fisheye" too) and its coefficients; std::invalid_argument saying which counts it takes.
Distortion make_distortion(const std::string& model, const std::vector<double>& coefficients);

struct CameraModel {
  Intrinsics intrinsics;
  Distortion distortion;

  /// Normalised image coordinates (X/Z, Y/Z) to distorted normalised coordinates.
  Eigen::Vector2d distort(const Eigen::Vector2d& xy) const;
  /// Inverse of distort() by Newton's method (to 1e-12 in normalised units).
  Eigen::Vector2d undistort(const Eigen::Vector2d& xy_distorted) const;
  /// A point in the optical frame (z forward, x right, y down) to pixels; Z > 0 expected.
  Eigen::Vector2d project(const Eigen::Vector3d& p_C) const;
  /// A pixel to the unit ray through it in the optical frame.
  Eigen::Vector3d back_project(const Eigen::Vector2d& px) const;
  /// An undistorted pixel position (where a pinhole with these intrinsics puts a ray) to
  /// the distorted image's pixel position of the same ray.
  Eigen::Vector2d distorted_pixel(const Eigen::Vector2d& undistorted_px) const;
  /// Its inverse: a distorted image's pixel position to where a pinhole puts its ray.
  Eigen::Vector2d undistorted_pixel(const Eigen::Vector2d& distorted_px) const;
};

/// The largest image side any reader accepts, checked before an image or a buffer of
/// that size is allocated (8K sensors included).
constexpr int kMaxImageSide = 8192;

/// The first rule `camera` breaks, as "field = value: rule" (fields named as in the
/// labels and calibration files: width, fx, cx, distortion ...), or "" when it is
/// usable: sides in 1..kMaxImageSide, focal lengths finite and > 0, the principal
/// point inside the image, distortion coefficients finite. (Whether a distortion can be
/// inverted is the renderer's check: fitted lenses often fold past the calibrated field.)
std::string camera_model_problem(const CameraModel& camera);

/// The pan-tilt camera pose: yaw (heading + pan) about the world's vertical, then
/// tilt (positive looks down), at the sensor point raised to `height`.
/// Returns T_WC: optical frame to world (REP-103: x east, y north, z up).
Eigen::Isometry3d camera_to_world(const Eigen::Vector2d& p_WS, double height, double yaw_rad, double tilt_rad);

}  // namespace enclose::perception
