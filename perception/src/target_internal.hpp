#pragma once
// What target.cpp, target_measure.cpp, target_silhouette.cpp and target_check.cpp share:
// the stages of TargetPerception live in four files, their common constants and helpers here.
#include <optional>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "enclose/perception/camera.hpp"
#include "enclose/perception/edges.hpp"

namespace enclose::perception::detail {

/// The first pass searches this wide around a tag-based prediction, whose range
/// error is a few percent; the second pass re-searches around the first line.
constexpr int kRefineHalfWidthPx = 3;

/// How close to an end of its search a line's inliers must come to reach it: a pixel and
/// a half, or 8% of a long edge.
inline double end_tolerance(const EdgeSearch& search) { return std::max(1.5, 0.08 * (search.v_end - search.v_begin)); }

/// Whether a line's inliers reach the top or the bottom end of its search (the top to
/// within `min_rows` at least, where more is allowed than end_tolerance's floor).
inline bool reaches_top(const EdgeLine& l, const EdgeSearch& s, double min_rows = 0) {
  return l.v_min <= s.v_begin + std::max(min_rows, end_tolerance(s));
}
inline bool reaches_bottom(const EdgeLine& l, const EdgeSearch& s) { return l.v_max >= s.v_end - end_tolerance(s); }

/// The world vertical's vanishing point in undistorted pixels, K R_CW z (homogeneous): the
/// image of every vertical line, a silhouette's generator among them, passes through it.
inline Eigen::Vector3d vertical_vanishing(const Intrinsics& K, const Eigen::Matrix3d& R_WC) {
  return K.matrix() * (R_WC.transpose() * Eigen::Vector3d::UnitZ());
}

/// The ground plane's line at infinity in undistorted pixels, K^-T R_CW z (h . (u, v, 1) = 0).
inline Eigen::Vector3d horizon_line(const Intrinsics& K, const Eigen::Matrix3d& R_WC) {
  return K.matrix().transpose().inverse() * (R_WC.transpose() * Eigen::Vector3d::UnitZ());
}

/// The undistorted rows (top, bottom) a vertical segment spans in the image: at level-frame
/// position `xy`, from height z0 to z1 relative to the optical centre. Nothing when an end
/// lies within `near` metres of the camera plane.
std::optional<std::pair<double, double>> segment_rows(const Intrinsics& K, const Eigen::Matrix3d& R_CW,
                                                      const Eigen::Vector2d& xy, double z0, double z1, double near);

/// Whether `r` (clipped to the image) lies inside one of the drawn rectangles (none: the
/// whole image is drawn).
bool drawn_covers(const std::vector<cv::Rect>& drawn, cv::Rect r, const cv::Size& image);

}  // namespace enclose::perception::detail
