#pragma once
/// @file
/// The analytic silhouette of a vertical cylinder, shared by the renderer (which draws
/// its edges from these lines) and the ground truth (which reports them).

#include <Eigen/Geometry>

#include "enclose/perception/camera.hpp"

namespace enclose::render {

/// The two points where lines from `eye_xy` touch the circle (center, radius), in the
/// horizontal plane. `left` has the larger azimuth seen from the eye (phi + beta) and so
/// appears on the left of an upright image; `right` has phi - beta.
struct Tangents {
  Eigen::Vector2d left = Eigen::Vector2d::Zero();
  Eigen::Vector2d right = Eigen::Vector2d::Zero();
  double phi = 0.0;   ///< azimuth of the centre seen from the eye [rad]
  double beta = 0.0;  ///< half the angle the circle subtends, asin(r / distance) [rad]
  double distance = 0.0;
};

/// Requires |center - eye_xy| > radius (the eye outside the circle).
Tangents tangent_points(const Eigen::Vector2d& center, double radius, const Eigen::Vector2d& eye_xy);

/// The image line (undistorted pixels) of the vertical line through `xy`, as (a, b, c)
/// with a u + b v + c = 0 and a^2 + b^2 = 1, oriented so that `inside_W` (a 3-D point)
/// has a positive value. T_CW maps world to the optical frame. Computed homogeneously,
/// so it is right even when parts of the vertical line lie behind the camera.
Eigen::Vector3d vertical_line_in_image(const perception::Intrinsics& K, const Eigen::Isometry3d& T_CW,
                                       const Eigen::Vector2d& xy, const Eigen::Vector3d& inside_W);

/// Homogeneous pinhole projection (no distortion) of a world point: (u w, v w, w), w = Z.
Eigen::Vector3d project_homogeneous(const perception::Intrinsics& K, const Eigen::Isometry3d& T_CW,
                                    const Eigen::Vector3d& p_W);

}  // namespace enclose::render
