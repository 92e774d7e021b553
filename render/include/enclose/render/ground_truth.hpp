#pragma once
/// @file
/// Exact ground truth of a Scene, computed analytically on the CPU (no image needed):
/// what perception should measure from the rendered image. Conventions are those of
/// datasets/README.md.

#include <array>
#include <vector>

#include "enclose/render/scene.hpp"

namespace enclose::render {

/// One silhouette edge of a cylinder: the vertical line (generator) through its tangent point.
struct EdgeTruth {
  Eigen::Vector3d bottom_W = Eigen::Vector3d::Zero();  ///< tangent point at z = 0
  Eigen::Vector3d top_W = Eigen::Vector3d::Zero();     ///< tangent point at z = height
  double azimuth_W = 0.0;  ///< g_TL or g_TR: the tangent direction's azimuth seen from the camera [rad]
  /// a u + b v + c = 0 in undistorted pixels (OpenCV convention), a^2 + b^2 = 1, > 0 inside.
  Eigen::Vector3d line_px = Eigen::Vector3d::Zero();
  double visible_fraction = 0.0;  ///< of the generator: in the image, in front, unoccluded
};

struct TagTruth {
  int id = 0;
  int object_id = -1;  ///< -1: on the target; else the robot's index
  /// Black-square corners in (distorted) image pixels: top-left, top-right,
  /// bottom-right, bottom-left as seen from outside the cylinder, upright.
  std::array<Eigen::Vector2d, 4> corners_px;
  Eigen::Vector2d center_px = Eigen::Vector2d::Zero();
  double view_angle = 0.0;  ///< between the tag's outward normal and the direction to the camera [rad]
};

struct GroundTruth {
  bool target_present = false;
  /// Bearing of the target centre from the camera centre (= the sensor point p_s), world frame [rad].
  double phi_W = 0.0;
  /// The same bearing relative to the camera's heading (yaw of the optical axis), positive to the left.
  double phi_C = 0.0;
  double beta = 0.0;  ///< half the subtended angle, asin(r0 / rho) [rad]
  double rho = 0.0;   ///< horizontal distance camera centre to target axis [m]
  double camera_yaw = 0.0, camera_tilt = 0.0;
  EdgeTruth left, right;              ///< left: p_TL (azimuth phi + beta), on the image's left
  double visible_fraction = 0.0;      ///< of the target's visible side surface (in image, unoccluded)
  std::vector<int> occluding_robots;  ///< robots hiding some of the target's visible surface
  std::vector<TagTruth> tags;         ///< every tag (target's and robots') that a detector could read
};

/// A tag counts as visible when its outward normal is within this angle of the camera
/// direction, its corners and centre are in the image and nothing hides its centre or corners.
constexpr double kTagMaxViewAngle = 70.0 * M_PI / 180.0;

GroundTruth compute_ground_truth(const Scene& scene);

/// Whether the segment from the camera centre to `p_W` is blocked by a cylinder other
/// than `skip` (index in scene.cylinders) or by a box.
bool occluded(const Scene& scene, const Eigen::Vector3d& p_W, int skip, int* blocker_object_id = nullptr);

}  // namespace enclose::render
