#pragma once
/// @file
/// What one silhouette edge's search is given (the image's transfer curve, the options,
/// the predicted line and its rows, the target's coat), what one row's search gives
/// (ProfileEdge) and the line the rows make (EdgeLine): shared by the edge locators
/// (edges.hpp), the physical edge model (perception/src/edge_model.hpp) and the line fit
/// (perception/src/edge_line_fit.hpp), which edges.cpp calls.

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "enclose/perception/edge_method.hpp"

namespace enclose::perception {

/// The image's transfer curve: how its 8-bit values encode light. A silhouette pixel holds
/// the area-weighted mix of the two sides' *light*, so edges are located in linear
/// intensity; an sRGB image read as linear puts them 0.03-0.05 px inward (the curve is
/// concave: the mix looks brighter than it is).
enum class Transfer { linear, srgb };
const char* to_string(Transfer transfer);
/// "linear" or "srgb"; throws std::invalid_argument naming the value and the choices.
Transfer parse_transfer(const std::string& name);
/// The 256 linear intensities (0..255 scale) the 8-bit codes of `transfer` stand for.
const float* linear_values(Transfer transfer);

/// Which silhouette: the image's left edge (p_TL) has background on its left.
enum class EdgeSide { left, right };

struct EdgeOptions {
  EdgeMethod method = EdgeMethod::area;
  Transfer transfer = Transfer::linear;  ///< of the image; contrasts below are in linear grey levels
  int search_half_width_px = 8;          ///< around the predicted line, per row
  int transition_half_width_px = 3;      ///< area method: the largest half window summed over the edge
  /// Area method: every row's window this half width, not grown per row until settled
  /// (find_edge's choice for a blurred edge, from all its rows); 0: per row. At most
  /// transition_half_width_px + 2 (the profile find_edge reads).
  int fixed_window_half_width = 0;
  /// Area method: the window stops growing where neighbouring pixels outside it
  /// differ by at most this fraction of the contrast.
  double settle_fraction = 0.03;
  int flank_px = 3;            ///< pixels each side used to estimate the two intensities
  double min_contrast = 12.0;  ///< grey levels between the flanks (0..255)
  /// Flank deviation allowed, as a fraction of the contrast or, with noise, in units
  /// of the noise sigma (whichever is larger): rejects rows crossing tags or texture.
  double max_flank_roughness = 0.03;
  double max_flank_roughness_sigmas = 4.0;
  /// Image noise sigma [grey levels]; <= 0: estimated from the search band.
  double noise_sigma = 0.0;
  double inlier_threshold_px = 0.35;  ///< residual bound for the robust line fit
  int row_step = 1;                   ///< every n-th row is measured
  int max_rows = 120;                 ///< a longer edge is sampled on this many rows, evenly
  /// Fewer inliers: no line. A short edge (a far target) needs only a third of its rows,
  /// and never fewer than 5: each row's point is as good as on a near target, so the
  /// line's position error grows as 1/sqrt(rows) (EdgeLine::sigma_u_px), not faster; a
  /// far target's tag band and a ground as dark as its side can leave a third usable.
  int min_points = 12;
  /// Model method: the camera's PSF as a Gaussian sigma [px] beside the pixel's box (0: the
  /// box alone), where it is known; < 0: fitted per edge (edge_model.hpp).
  double model_blur_sigma_px = -1;
  /// Model method: the PSF chosen for a target's edges together (choose_shared_psf: an
  /// index into the edge model's table of PSFs), read on every row where >= 0; < 0: each
  /// edge fits its own (or model_blur_sigma_px's).
  int model_psf = -1;
  /// The lean allowed a line off the world vertical (EdgeSearch::vertical_vanishing) over
  /// the search's rows, from their middle to either end: the larger of max_lean_px and
  /// max_lean_fraction of the rows searched. 0 and 0: no line is refused for its lean.
  double max_lean_px = 0;
  double max_lean_fraction = 0;
  /// The image was coded lossily (Frame::lossy): its ringing beside a strong edge leaves
  /// background pixels off the background's level on rows that are not textured, so rows
  /// are not judged by them (ProfileEdge::impure_background).
  bool lossy = false;
};

/// A target's clear coat, as its silhouette edge shows it. A dielectric coat's reflectance
/// F(cos i), from the Fresnel equations (an unpolarised ray; fresnel_reflectance), climbs
/// from f0 at normal incidence to 1 as the view grazes the surface, so the rim takes the
/// brightness of what lies beside it and the transition starts inside the target: read as
/// a matte edge it comes out up to 0.3 px inward. With a reflectance set, the rim's
/// excess, reflectance S(cos i) (B - D) for background B and body D, S = (F - f0) / (1 -
/// f0) its shape, is taken out of the target's pixels before the edge is located.
struct CoatedRim {
  /// The fraction of the environment's radiance, beyond the body's, the coat mirrors at
  /// grazing incidence: 0 matte, 1 a smooth clear coat whatever its f0
  /// (coat_rim_reflectance for a coat mixed over the body).
  double reflectance = 0;
  /// The limb's curvature in the image: a surface point x px inside the silhouette is
  /// seen at cos i = sqrt(2 x / limb_radius_px) (about R f / (distance to the tangent
  /// point), with the row's obliquity). 0: unknown (no rim model).
  double limb_radius_px = 0;
  /// The coat's reflectance at normal incidence, which fixes the rim's shape S: 0.04, a
  /// dielectric of index 1.5 (lacquer, paint, most plastics).
  double f0 = 0.04;
  bool active() const { return reflectance > 0 && limb_radius_px > 0; }
};

/// The Fresnel equations' reflectance of an unpolarised ray meeting a dielectric at
/// incidence cos_i, the dielectric's index n given by its reflectance at normal incidence,
/// f0 = ((n - 1) / (n + 1))^2 (in [0, 0.99]): 1/2 ((g - c) / (g + c))^2 (1 + ((c (g + c) -
/// 1) / (c (g - c) + 1))^2), g = sqrt(n^2 - 1 + c^2).
double fresnel_reflectance(double cos_i, double f0);

/// CoatedRim::reflectance of a coat of weight `gloss` and normal reflectance `f0` mixed
/// over a Lambertian body (the renderer's Cylinder::gloss, fresnel_f0): the body then
/// shows D = L (1 - g f0) + E g f0 and the rim D + g (F - f0) (E - L), so the excess over
/// D is g (1 - f0) / (1 - g f0) of S (E - D).
double coat_rim_reflectance(double gloss, double f0);

/// A band of rows (undistorted) that may hold texture at the silhouette (EdgeSearch::
/// suspect_rows).
struct SuspectRows {
  double first = 0, second = 0;  ///< the band's rows [first, second]
  /// Within it, the rows most suspect (a tag's own square, not its white border and the
  /// prediction's margins), judged on their own where the band's rows cannot be: too few
  /// rows outside the band to fix the line (a far target's short edge, of which the band
  /// is most). None where core_first > core_second.
  double core_first = 1, core_second = 0;
};

/// Where to look for one edge: a predicted line in undistorted pixels, between
/// two undistorted rows (the ends of the visible generator, rims excluded).
struct EdgeSearch {
  EdgeSide side = EdgeSide::left;
  /// Predicted line u = u0 + slope * (v - v_ref) in undistorted pixels.
  double u0 = 0, slope = 0, v_ref = 0;
  double v_begin = 0, v_end = 0;
  /// Rows (undistorted) to skip, e.g. the rows of a tag that reaches the edge.
  std::vector<std::pair<double, double>> excluded_rows;
  /// Rows (undistorted) that may hold texture at the silhouette (the band the target's
  /// tags occupy, wherever around the side they are): kept only where they agree with
  /// the line the other rows give. A tag seen edge-on is too fine to decode or to fail a
  /// row's flank test, yet its white border or its cells under the rim's mixed pixel
  /// shift that band's points together by up to half a pixel. Each band is tested on
  /// its own.
  std::vector<SuspectRows> suspect_rows;
  CoatedRim rim;  ///< the target's coat, if it has one
  /// The world vertical's vanishing point in the undistorted image (homogeneous: K R_CW z),
  /// where the camera's attitude is known; zero: unknown. The silhouette is a vertical
  /// generator, so its image passes through this point: a line through the rows that leans
  /// off it by more than EdgeOptions::max_lean_px (or max_lean_fraction of the search's
  /// rows) is not the silhouette, however many rows it takes (find_edge).
  Eigen::Vector3d vertical_vanishing = Eigen::Vector3d::Zero();
};

/// One row's sub-pixel edge (locate_profile_edge in edges.hpp).
struct ProfileEdge {
  double position = 0;    ///< index units, pixel centres at integers
  double contrast = 0;    ///< |L - R|
  double background = 0;  ///< the background side's level next to the transition (target_side != 0)
  /// Area method, target_side != 0: the window's pixels wholly on the background's side of
  /// the edge found that differ from the background's level by over a tenth of the contrast
  /// and twice the noise. None on a sharp step; blur, or a texture's edge beside it, gives some.
  int impure_background = 0;
  double target_level = 0;  ///< the target side's level next to the transition (target_side != 0)
};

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
  /// kShadingFreeChannel (edges.hpp) the colour image's shading-free plane (shading_free.hpp).
  int channel = -1;
  std::vector<Eigen::Vector2d> inlier_points_px;  ///< undistorted, for drawing and diagnostics

  double u_at(double v) const { return u0 + slope * (v - v_ref); }
  /// The line as a u + b v + c = 0, a^2 + b^2 = 1, with a > 0.
  Eigen::Vector3d homogeneous() const {
    // u - slope v - (u0 - slope v_ref) = 0, normalised.
    const Eigen::Vector3d l(1.0, -slope, -(u0 - slope * v_ref));
    return l / std::hypot(1.0, slope);
  }
};

}  // namespace enclose::perception
