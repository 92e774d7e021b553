#pragma once
/// @file
/// Sub-pixel tangent edges of the disk target: the left and right silhouette
/// lines of a vertical cylinder, located row by row in the (distorted) image,
/// undistorted, and fitted robustly as straight lines in undistorted pixels.
///
/// Three edge locators, selectable:
///  - `canny`: pixel-level baseline. cv::Canny on the search region, the edge pixel
///    nearest the prediction in each row. Integer positions (plus the line fit).
///  - `gradient`: gradient-maximum interpolation in the manner of Devernay (1995):
///    the maximum of the smoothed gradient magnitude along the row, refined by a
///    parabola through its three samples.
///  - `model`: the physical model of a row (perception/src/edge_model.hpp): the
///    background's side meeting the target's shaded side, a + b sqrt(x) + c x x px inside
///    the limb, through the pixel's box and a PSF fitted per edge (a Gaussian or a defocus
///    disc), in linear light;
///    the edge where the model's least-squares residual is least.
///  - `area` (default): the partial-area effect (Trujillo-Pino et al. 2013) in
///    one dimension. A pixel crossed by a straight edge holds the mix of the two
///    intensities in proportion to the area on each side, so over a window that
///    spans the transition the sum of (I - R) / (L - R) is the distance from the
///    window's start to the edge. This is exact for any symmetric blur and any
///    edge slope, where the parabola peak is biased by up to 0.1 px depending on
///    the sub-pixel phase; the flank intensities L and R are fitted per row.

#include <algorithm>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "enclose/perception/camera.hpp"
#include "enclose/perception/edge_method.hpp"
#include "enclose/perception/edge_search.hpp"

namespace enclose::perception {

/// EdgeLine::channel of a line found on the shading-free plane.
constexpr int kShadingFreeChannel = 3;

/// A fitted silhouette line, in undistorted pixel coordinates.
struct EdgeLine {
  bool found = false;
  /// u = u0 + slope * (v - v_ref): near-vertical parametrisation. In a measurement
  /// (TargetPerception::bearings_from_lines), where the camera's attitude is trusted, the
  /// world vertical's image through the rows' weighted centroid (u0 at v_ref).
  double u0 = 0, slope = 0, v_ref = 0;
  /// The rows' own least-squares slope: the lean they show. Tests of the rows (the lean,
  /// what runs on past an end) read this one.
  double fitted_slope = 0;
  double v_min = 0, v_max = 0;  ///< span of the inlier rows
  int rows_searched = 0;        ///< rows in the search range
  int points = 0;               ///< rows where an edge point was found
  int inliers = 0;
  /// Inliers dropped with a suspect band that disagreed with the rest (EdgeSearch::
  /// suspect_rows): rows that saw the edge through texture, not rows hidden from it.
  int rows_set_aside = 0;
  /// Where the line was chosen among the upright ones (EdgeSearch::vertical_vanishing) and
  /// took under half the rows with a point: the inliers of the best line through them that
  /// leans beyond the prior (0: none leans, or none was fitted). A camera whose tilt is
  /// misreported sees the silhouette lean so, and is told apart from an occluded edge.
  int leaning_inliers = 0;
  /// The rows the inliers are counted against: searched, less those set aside.
  int rows_expected() const { return std::max(1, rows_searched - rows_set_aside); }
  double rms_residual_px = 0;   ///< of the inliers
  double sigma_u_px = 0;        ///< standard error of the line's position at v_ref
  double contrast = 0;          ///< mean |L - R| of the inliers (grey levels)
  bool touches_border = false;  ///< some search window hit the image border
  /// Area method: the half width of the window every row was read with, where the rows'
  /// pooled profile showed a blurred edge; 0 where each row chose its own.
  int window_half_width_px = 0;
  /// The image plane it was found on: -1 grey, 0..2 a BGR colour channel,
  /// kShadingFreeChannel the colour image's shading-free plane (shading_free.hpp).
  int channel = -1;
  std::vector<Eigen::Vector2d> inlier_points_px;  ///< undistorted, for drawing and diagnostics

  double u_at(double v) const { return u0 + slope * (v - v_ref); }
  /// The line as a u + b v + c = 0, a^2 + b^2 = 1, with a > 0.
  Eigen::Vector3d homogeneous() const;
};

/// Locates one silhouette edge. `gray` is CV_8UC1, read through options.transfer, or
/// CV_32FC1 holding linear intensities (shading_free_plane; not with the canny method).
EdgeLine find_edge(const cv::Mat& gray, const CameraModel& camera, const EdgeSearch& search,
                   const EdgeOptions& options);

/// The image rectangle (distorted pixels, not clipped to the image) holding every
/// pixel find_edge may read for this search: an image that is right inside it gives
/// the same line as the whole image.
cv::Rect find_edge_footprint(const CameraModel& camera, const EdgeSearch& search, const EdgeOptions& options);

/// One row's sub-pixel edge position in a grey profile (ProfileEdge): exposed for tests
/// and the benchmark. `profile` holds the row's pixels, `guess` the predicted position
/// (index into profile). Returns false when no edge passes the checks.
/// `target_side`: +1 the target lies at higher indices, -1 at lower, 0 unknown (the model
/// method needs it known; it reads the row with EdgeOptions::model_blur_sigma_px's Gaussian,
/// or the box where that is < 0: find_edge fits the PSF to the edge's rows instead).
/// `rim`: the target's coat (EdgeSearch::rim).
bool locate_profile_edge(const float* profile, int size, double guess, const EdgeOptions& options, int target_side,
                         ProfileEdge* out, const CoatedRim& rim = {});

}  // namespace enclose::perception
