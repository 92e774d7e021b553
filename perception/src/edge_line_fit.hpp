#pragma once
// The robust line through an edge's row positions (find_edge): a weighted least-squares
// fit, RANSAC around it, and the check that drops suspect rows only where they leave the
// other rows' line.
#include <algorithm>
#include <cmath>
#include <vector>

#include "enclose/perception/edge_search.hpp"

namespace enclose::perception::detail {

struct Point {
  double v, u;
  double weight = 1.0;  ///< the point's precision, relative (find_edge)
  /// Its window's background was not the background (mark_impure_rows).
  bool impure = false;
};

struct LineFit {
  double u0 = 0, slope = 0, v_ref = 0;
  double rms = 0, sigma_u = 0;
  std::vector<int> inliers;
};

bool least_squares(const std::vector<Point>& pts, const std::vector<int>& idx, LineFit* fit);

/// The directions a silhouette line may take (EdgeSearch::vertical_vanishing): the line
/// through the world vertical's vanishing point and the candidate's middle row, give or
/// take `max_lean` px at the ends of the rows searched.
struct UprightPrior {
  /// The search's prior (inactive where its vanishing point or the options' lean is unset).
  static UprightPrior of(const EdgeSearch& search, const EdgeOptions& options);
  bool active = false;
  double vx = 0, vy = 0, vw = 0;  ///< the vanishing point, homogeneous (undistorted pixels)
  double v_mid = 0, half_span = 0, max_lean = 0;
  /// Whether the line u = u0 + slope (v - v_ref) leans by at most max_lean.
  bool admits(double u0, double slope, double v_ref) const {
    if (!active) return true;
    const double u_mid = u0 + slope * (v_mid - v_ref);
    const double du = vx - vw * u_mid, dv = vy - vw * v_mid;
    if (std::abs(dv) < 1e-12) return false;  // the vertical is seen as horizontal here
    return std::abs(slope - du / dv) * half_span <= max_lean;
  }
};

/// RANSAC on two-point lines (fixed seed: reproducible), then least squares on the
/// consensus, re-selected until it settles. Rows hidden by a robot or crossing
/// texture give points off the line; the largest consistent set wins, among the lines
/// the `upright` prior admits (a robot's edge beside the target's lower half and the
/// target's upper half together make a leaning line with more rows than either).
bool robust_line(const std::vector<Point>& pts, double threshold, int min_points, LineFit* out,
                 const UprightPrior& upright = {});

/// The fit's inliers that `suspect` names are judged by the line the other inliers give;
/// where they agree they stay (suspicion alone costs no rows). A `band` (rows suspect
/// before they are read: a tag's) goes together, where its mean residual is beyond three
/// standard errors and 0.1 px; other suspects (each seen to be suspect) go each on its
/// own, where off the line by three times the others' scatter and 0.1 px. The others must
/// fix the line on their own, with as many points as a line needs; a band, whose rows are
/// not seen to be wrong, asks twice that, or (a short edge, a far target's, whose band is
/// half of it) as many with two at least on each side of the band, so the line is
/// interpolated across it, not extrapolated from one end. Returns how many were dropped,
/// or -1 where the others are too few to judge the suspects by.
template <class Suspect>
int drop_disagreeing(const std::vector<Point>& pts, const Suspect& suspect, bool band, double threshold, int min_points,
                     LineFit* fit) {
  std::vector<int> in_set, outside;
  double v_lo = 1e300, v_hi = -1e300;
  for (int i : fit->inliers) {
    if (suspect(pts[i])) {
      in_set.push_back(i);
      v_lo = std::min(v_lo, pts[i].v), v_hi = std::max(v_hi, pts[i].v);
    } else {
      outside.push_back(i);
    }
  }
  if (in_set.empty()) return 0;
  if (static_cast<int>(outside.size()) < min_points) return -1;
  if (band && static_cast<int>(outside.size()) < 2 * min_points) {
    int above = 0, below = 0;
    for (int i : outside) {
      if (pts[i].v < v_lo) ++above;
      if (pts[i].v > v_hi) ++below;
    }
    if (std::min(above, below) < 2) return -1;
  }
  LineFit clean;
  if (!least_squares(pts, outside, &clean)) return -1;
  const double spread = std::max(clean.rms, 0.1 * threshold);
  if (!band) {
    std::vector<int> kept = outside;
    for (int i : in_set)
      if (std::abs(pts[i].u - (clean.u0 + clean.slope * (pts[i].v - clean.v_ref))) <= std::max(0.1, 3.0 * spread))
        kept.push_back(i);
    const int dropped = static_cast<int>(fit->inliers.size() - kept.size());
    if (dropped == 0) return 0;
    std::sort(kept.begin(), kept.end());
    LineFit refit;
    if (!least_squares(pts, kept, &refit)) return 0;
    refit.inliers = kept;
    *fit = refit;
    return dropped;
  }
  double mean = 0;
  for (int i : in_set) mean += pts[i].u - (clean.u0 + clean.slope * (pts[i].v - clean.v_ref));
  mean /= static_cast<double>(in_set.size());
  if (std::abs(mean) <= std::max(0.1, 3.0 * spread / std::sqrt(static_cast<double>(in_set.size())))) return 0;
  clean.inliers = outside;
  *fit = clean;
  return static_cast<int>(in_set.size());
}

/// The robust line through an edge's row points (weighted by contrast; impure rows and
/// the search's suspect bands set aside where they disagree with the others), into `line`.
void fit_edge_line(const EdgeSearch& search, const EdgeOptions& o, double noise_sigma, std::vector<Point>& pts,
                   const std::vector<double>& contrasts, const std::vector<int>& impure, EdgeLine& line);

}  // namespace enclose::perception::detail
