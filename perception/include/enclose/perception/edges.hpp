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
///    the limb, through the pixel's box and a PSF fitted to the target's two edges
///    together (a Gaussian or a defocus disc, of the optics or as a filter on the
///    sampled image), in linear light;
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

/// Locates one silhouette edge. `gray` is CV_8UC1, read through options.transfer, or
/// CV_32FC1 holding linear intensities (shading_free_plane; not with the canny method).
EdgeLine find_edge(const cv::Mat& gray, const CameraModel& camera, const EdgeSearch& search,
                   const EdgeOptions& options);

/// The model method's PSF for the silhouette edges in `searches` together
/// (EdgeOptions::model_psf), read from `plane` as find_edge reads it. The two generators of
/// a cylinder's silhouette lie at one depth, so one PSF (the lens's defocus, the sensor's
/// and the pixel filter's blur) is seen at both: chosen from both edges' rows, one edge's
/// shading, texture or noise moves it less (path-traced set, model, from the tags: line
/// RMS 0.155 -> 0.138 px; edges_conditions 0.109 -> 0.051 px; perception/README.md). -1
/// where the method is not the model or the options fix the PSF (model_blur_sigma_px).
int choose_shared_psf(const cv::Mat& plane, const CameraModel& camera, const std::vector<EdgeSearch>& searches,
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
