#pragma once
// The physical edge model (EdgeMethod::model): one row of a silhouette edge as the scene's
// radiance along the row, the background's side meeting the target's lit side at the edge,
// seen through the camera's point spread function and integrated over each pixel.
//
// Along the row, x pixels from the edge towards the target (x < 0 on the background):
//   background  B(x) = b0 + b1 x                         (x < 0)
//   target      T(x) = t0 + t1 sqrt(x) + t2 x            (x > 0)
// A vertical cylinder's side seen at the row's tangent point turns its normal by
// sqrt(2 x / R) over the x pixels inside the limb (R: the limb's radius in the image, about
// r f / range), so any shading that is smooth in the surface's normal (Lambert's cosine,
// a sky's light, Fresnel's reflectance rising to the environment at grazing view) is, to
// first order, a + b sqrt(x) + c x there: the square root is the geometry of the limb, not
// of one renderer's shader. A flat-step model reads a limb whose shading rises or falls
// steeply as part of the transition (0.1-0.3 px inward on the path-traced set).
//
// A pixel centred d px from the edge (oriented: towards the target positive) reads
//   p(d) = integral over x of B or T at x, times K(d - x),
// K the pixel's box (1 px) convolved with the PSF: a Gaussian (0: box alone; a path
// tracer's pixel filter, a camera's optics and demosaicing) or a defocus disc, of the
// optics or as a filter on the sampled image (taps at whole pixels). Given the edge e and
// the PSF, p is linear in (b0, b1, t0, t1, t2): the five basis responses are tabulated
// once per PSF, the coefficients solved by least squares per trial edge, and e found where
// the residual is least (variable projection). The PSF is one per target (both
// generators lie at one depth), fitted on a sample of the edges' rows (choose_model_blur).
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "enclose/perception/edge_search.hpp"
#include "median.hpp"

namespace enclose::perception::detail {

/// One row's fit.
struct RowModelFit {
  double position = 0;      ///< the edge, index units (pixel centres at integers)
  double background = 0;    ///< B at the edge
  double target_level = 0;  ///< T one pixel inside the edge
  double contrast = 0;      ///< |target_level - background|
  double residual_rms = 0;  ///< of the window's pixels about the fitted model, per degree of freedom
};

class EdgeProfileModel {
 public:
  /// Pixels read either side of the edge's start, beyond those a blur's tails reach.
  static constexpr int kBackgroundPixels = 5, kTargetPixels = 5;

  /// The shared tables (built once, on first use; read-only after).
  static const EdgeProfileModel& instance();

  /// The PSFs tabulated: the pixel's box with a Gaussian of sigma `width` (0: the box alone),
  /// or with a defocus disc of radius `width`; sampled_*: the same applied as a filter on
  /// the sampled image, its taps at whole pixels (each its pixel's integral of the PSF's
  /// line spread), then the box.
  enum class BlurKind { gaussian, disc, sampled_gaussian, sampled_disc };
  /// The levels of one kind, by width ascending; all levels are 0 .. level_count() - 1.
  std::vector<int> blur_levels(BlurKind kind) const;
  int level_count() const { return static_cast<int>(levels_.size()); }
  /// The Gaussian level whose sigma is nearest `sigma`.
  int nearest_gaussian(double sigma) const;

  /// Fits the row `p[0..size)` with the target at higher indices (`target_side` +1) or lower
  /// (-1), its edge within 1.5 px of the pixel `start`, under blur level `blur`. False where
  /// the window leaves the profile or the fit is degenerate.
  bool fit_row(const float* p, int size, int start, int target_side, int blur, RowModelFit* out) const;

 private:
  /// Trial edges are `kOffsets` offsets from the window's centre pixel, 1 / kSteps px apart,
  /// -kReachSteps to kReachSteps of them; the basis responses are tabulated on the same grid, so a trial edge's
  /// pixels read them exactly.
  static constexpr int kSteps = 64, kReachSteps = 96, kOffsets = 2 * kReachSteps + 1;
  /// The background's 1 and x, the target's 1, sqrt(x) and x (the model above).
  static constexpr int kBases = 5;
  struct Level {
    BlurKind kind = BlurKind::gaussian;
    double width = 0;
    int background_pixels = 0, target_pixels = 0;  ///< the window: centre - these .. centre + these
    int count() const { return background_pixels + target_pixels + 1; }
    /// Per trial offset, the thin QR factors of the window's five basis responses: Q
    /// (count() x 5, column-major), whose residual of a least-squares fit is y.y - |Q^T y|^2
    /// with no system to solve per trial, and R (5 x 5, column-major, upper triangular),
    /// whose R^-1 Q^T y are the coefficients of the edge found.
    std::vector<double> q, r;
  };
  EdgeProfileModel();
  /// The kBases responses of a pixel centred at d = (first + j) / kSteps px from the edge,
  /// j = 0 .. n - 1, under the PSF (kind, width).
  static std::vector<double> responses(BlurKind kind, double width, int first, int n);
  /// The residual of the trial `offset`; `qty`, where given, receives Q^T y.
  double rss_at(const Level& level, const double* y, double yy, int offset, double* qty = nullptr) const;
  std::vector<Level> levels_;
};

/// One row's edge by the model at blur level `blur`, its fit started at the pixel `start`
/// (find_edge: the gradient's peak near the prediction `guess`). A row the model does not
/// explain (a tag's cells, a texture's edge or an occluder inside the window) is refused by
/// its own residual: an RMS beyond max_flank_roughness of the contrast and
/// max_flank_roughness_sigmas of the noise; so is a contrast under min_contrast, or an edge
/// beyond the search. `variance`, where given, receives the fit's residual variance per
/// degree of freedom, refused or not.
bool model_row_edge(const float* p, int size, int start, double guess, const EdgeOptions& o, int target_side, int blur,
                    ProfileEdge* out, double* variance);

/// The model method's blur for one edge, or for a target's edges together (their
/// generators lie at one depth, so one PSF): EdgeOptions::model_blur_sigma_px's Gaussian
/// where given, else the tabulated PSF whose `score(level)` is least (find_edge: the log of
/// the median residual variance of the fits on about 12 of each edge's rows, summed over
/// the edges). Each kind's levels are tried on a ladder, then beside its best: the residual
/// falls and rises once across them.
template <class Score>
int choose_model_blur(const EdgeOptions& o, const Score& score_of) {
  using Kind = EdgeProfileModel::BlurKind;
  const EdgeProfileModel& model = EdgeProfileModel::instance();
  if (o.model_blur_sigma_px >= 0) return model.nearest_gaussian(o.model_blur_sigma_px);
  std::vector<double> scores(model.level_count(), std::numeric_limits<double>::quiet_NaN());  // NaN: not tried
  auto score = [&](int level) {
    if (std::isnan(scores[level])) scores[level] = score_of(level);
    return scores[level];
  };
  int best = -1;
  double best_score = std::numeric_limits<double>::infinity();
  for (Kind kind : {Kind::gaussian, Kind::disc, Kind::sampled_gaussian, Kind::sampled_disc}) {
    const std::vector<int> levels = model.blur_levels(kind);
    const int n = static_cast<int>(levels.size());
    int kind_best = 0;
    for (int k = 0; k < n; k += 2)
      if (score(levels[k]) < score(levels[kind_best])) kind_best = k;
    for (int round = 0; round < 2; ++round) {
      const int centre = kind_best;
      for (int k : {centre - 1, centre + 1})
        if (k >= 0 && k < n && score(levels[k]) < score(levels[kind_best])) kind_best = k;
    }
    if (score(levels[kind_best]) < best_score) best_score = score(levels[kind_best]), best = levels[kind_best];
  }
  return std::max(best, 0);
}

}  // namespace enclose::perception::detail
