#pragma once
/// @file
/// The shading-free plane of a colour image: where grey cannot tell the target's
/// silhouette from a shadow on its side.
///
/// A matte side lit by white light (sun and sky, or the renderer's ambient and sun)
/// shows the same colour at every brightness: its linear RGB is its albedo times one
/// scalar, the irradiance, whatever the shading, the limb's darkening or a shadow across
/// it. Projected on a direction w orthogonal to that colour, the whole side reads 0,
/// while a background of another colour keeps w . B. The projection is linear, so a
/// silhouette pixel still holds the area-weighted mix of the two sides and the area
/// method locates it as in grey; but a shadow's edge on the side, which in grey may look
/// exactly like the silhouette (a shadowed side as dark as the ground behind it), is not
/// there at all.
///
/// It needs the target's colour to differ from the background's in chromaticity, not
/// only in brightness: a grey target on grey ground has no such plane
/// (shading_free_direction says so).

#include <optional>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "enclose/perception/edges.hpp"

namespace enclose::perception {

/// The direction of a shading-free plane, and what it shows.
struct ShadingFreeDirection {
  Eigen::Vector3d target_bgr;  ///< the target's colour, unit length, in linear BGR
  Eigen::Vector3d weights;     ///< w: unit, orthogonal to target_bgr; the background reads > 0
  double background = 0;       ///< the median background value w . B [linear grey levels]
};

/// From linear-BGR-decoded samples of the target's side and of the background beside it:
/// the target's colour is the per-component median of the samples' chromaticities (tags,
/// highlights and clutter stay a minority); w is the direction, orthogonal to it, along
/// which the backgrounds' own components are largest (the principal axis, so a sky and a
/// ground of opposite tints do not cancel). Samples darker than `min_level` linear grey
/// levels (summed over B, G, R) carry no colour and are skipped. None where fewer than
/// 16 target samples carry colour, no background sample is given, or the median
/// background reads below `min_contrast`: no colour contrast to measure with.
std::optional<ShadingFreeDirection> shading_free_direction(const cv::Mat& bgr, Transfer transfer,
                                                           const std::vector<cv::Point>& target_px,
                                                           const std::vector<cv::Point>& background_px,
                                                           double min_contrast, double min_level = 12.0);

/// Pixel `p` of the 8-bit BGR image decoded through `transfer`: linear B, G, R (0..255).
Eigen::Vector3d linear_colour(const cv::Mat& bgr, Transfer transfer, cv::Point p);

/// Pixel `p`'s linear colour projected on w.
double shading_free_value(const cv::Mat& bgr, Transfer transfer, const Eigen::Vector3d& weights, cv::Point p);

/// The plane itself, CV_32FC1 of the image's size, in linear grey levels (what find_edge
/// takes): only the pixels inside `regions` (clipped to the image) are computed, the
/// others read 0, so an edge search belongs inside them (find_edge_footprint).
cv::Mat shading_free_plane(const cv::Mat& bgr, Transfer transfer, const Eigen::Vector3d& weights,
                           const std::vector<cv::Rect>& regions);

}  // namespace enclose::perception
