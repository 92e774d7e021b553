#include "edge_line_fit.hpp"

#include <cstdint>
#include <limits>

#include "median.hpp"

namespace enclose::perception::detail {

bool least_squares(const std::vector<Point>& pts, const std::vector<int>& idx, LineFit* fit) {
  if (idx.size() < 2) return false;
  double sw = 0, sv = 0, su = 0;
  for (int i : idx) {
    const double w = pts[i].weight;
    sw += w;
    sv += w * pts[i].v;
    su += w * pts[i].u;
  }
  if (!(sw > 0)) return false;
  const double n = static_cast<double>(idx.size());
  const double mv = sv / sw, mu = su / sw;
  double svv = 0, svu = 0;
  for (int i : idx) {
    const double w = pts[i].weight;
    const double dv = pts[i].v - mv;
    svv += w * dv * dv;
    svu += w * dv * (pts[i].u - mu);
  }
  if (svv <= 0) return false;
  fit->slope = svu / svv;
  fit->u0 = mu;
  fit->v_ref = mv;
  double ss = 0, wss = 0;
  for (int i : idx) {
    const double w = pts[i].weight;
    const double r = pts[i].u - (mu + fit->slope * (pts[i].v - mv));
    ss += r * r;
    wss += w * r * r;
  }
  fit->rms = std::sqrt(ss / n);
  // The standard error of the weighted mean position: the weights' scale cancels.
  fit->sigma_u = n > 2 ? std::sqrt(wss / (n - 2) / sw) : fit->rms;
  return true;
}

UprightPrior UprightPrior::of(const EdgeSearch& search, const EdgeOptions& o) {
  UprightPrior upright;
  if (search.vertical_vanishing.squaredNorm() > 0 && (o.max_lean_px > 0 || o.max_lean_fraction > 0)) {
    upright.active = true;
    upright.vx = search.vertical_vanishing.x(), upright.vy = search.vertical_vanishing.y();
    upright.vw = search.vertical_vanishing.z();
    upright.v_mid = 0.5 * (search.v_begin + search.v_end);
    upright.half_span = 0.5 * (search.v_end - search.v_begin);
    upright.max_lean = std::max(o.max_lean_px, o.max_lean_fraction * (search.v_end - search.v_begin));
  }
  return upright;
}

/// RANSAC on two-point lines (fixed seed: reproducible), then least squares on the
/// consensus, re-selected until it settles. Rows hidden by a robot or crossing
/// texture give points off the line; the largest consistent set wins.
bool robust_line(const std::vector<Point>& pts, double threshold, int min_points, LineFit* out,
                 const UprightPrior& upright) {
  const int n = static_cast<int>(pts.size());
  if (n < min_points) return false;
  std::uint32_t state = 0x9E3779B9u;
  auto next = [&state]() {
    state ^= state << 13;
    state ^= state >> 17;
    state ^= state << 5;
    return state;
  };
  std::vector<int> best, cons;
  best.reserve(static_cast<std::size_t>(n));
  cons.reserve(static_cast<std::size_t>(n));
  int iterations = std::min(100, n * (n - 1) / 2);
  for (int it = 0; it < iterations; ++it) {
    const int a = static_cast<int>(next() % n), b = static_cast<int>(next() % n);
    if (std::abs(pts[a].v - pts[b].v) < 2.0) continue;
    const double slope = (pts[b].u - pts[a].u) / (pts[b].v - pts[a].v);
    if (!upright.admits(pts[a].u, slope, pts[a].v)) continue;
    cons.clear();
    for (int i = 0; i < n; ++i)
      if (std::abs(pts[i].u - (pts[a].u + slope * (pts[i].v - pts[a].v))) < 2 * threshold) cons.push_back(i);
    if (cons.size() > best.size()) {
      best.swap(cons);
      // Draws enough that two points of a set this large would have been drawn together
      // with probability 0.999 (the usual adaptive stop): a clean edge, most rows on its
      // line, needs a handful, not a hundred. The re-selection below settles most edges
      // on the same set whichever draw found their line; where two lines compete within
      // a pixel (an occluder's edge beside the target's), the draw can decide, as before.
      const double w = static_cast<double>(best.size()) / n;
      const double needed = w >= 1.0 ? 0.0 : std::ceil(std::log(1.0 - 0.999) / std::log(1.0 - w * w));
      iterations = std::min(iterations, std::max(it + 1, static_cast<int>(std::min(needed, 100.0))));
    }
  }
  if (static_cast<int>(best.size()) < min_points) return false;
  LineFit fit;
  std::vector<int> previous;
  for (int round = 0; round < 5; ++round) {
    if (!least_squares(pts, best, &fit)) return false;
    // Where the vertical is known: rows of a leaning edge that meets the silhouette lie
    // within the bound near where they meet, and taken in they tilt the line towards
    // them and bring in more. The set stops growing where its line would lean off the
    // prior.
    if (!upright.admits(fit.u0, fit.slope, fit.v_ref)) {
      if (previous.empty()) return false;
      best.swap(previous);
      break;
    }
    // The bound adapts to the noise actually present, never below `threshold`; the
    // scale is the residuals' median absolute deviation, which outliers cannot inflate.
    std::vector<double> residuals;
    residuals.reserve(best.size());
    for (int i : best) residuals.push_back(std::abs(pts[i].u - (fit.u0 + fit.slope * (pts[i].v - fit.v_ref))));
    const double bound = std::max(threshold, 3.0 * 1.4826 * upper_median(std::move(residuals)));
    std::vector<int> next_set;
    for (int i = 0; i < n; ++i)
      if (std::abs(pts[i].u - (fit.u0 + fit.slope * (pts[i].v - fit.v_ref))) < bound) next_set.push_back(i);
    if (static_cast<int>(next_set.size()) < min_points) return false;
    if (next_set == best) break;
    previous = best;
    best.swap(next_set);
  }
  if (!least_squares(pts, best, &fit)) return false;
  fit.inliers = best;
  *out = fit;
  return true;
}

namespace {

/// Marks the rows of a sharp edge whose window's background was not the background
/// (ProfileEdge::impure_background; `impure` holds each point's count). Blur is the same
/// all along an edge, its generator lying at one depth: where most rows show a sharp step
/// (none impure), a row with background pixels off the background's level has another
/// transition beside the silhouette (a ground tile's edge, seen from above), which the
/// area sum takes in as part of the target's: 0.3-0.7 px off, often inside RANSAC's bound.
/// Only where that test is decided by the image, not its noise (two pixels' difference,
/// 2 sigma, below the settle bound). The rows marked are dropped only where each leaves
/// the others' line (drop_disagreeing). A lossily coded image's ringing beside an edge
/// would mark clean rows, and is not judged so (EdgeOptions::lossy: find_edge does not
/// call this).
void mark_impure_rows(double noise_sigma, double settle_fraction, double typical_contrast,
                      const std::vector<int>& impure, std::vector<Point>* pts) {
  if (pts->empty()) return;
  if (!(2.0 * std::sqrt(2.0) * noise_sigma < settle_fraction * typical_contrast)) return;
  if (upper_median(impure) > 0) return;
  for (std::size_t i = 0; i < pts->size(); ++i) (*pts)[i].impure = impure[i] > 0;
}

}  // namespace

/// The robust line through the rows' points (weighted by contrast, impure and suspect
/// rows set aside where they disagree), into `line`.
void fit_edge_line(const EdgeSearch& search, const EdgeOptions& o, double noise_sigma, std::vector<Point>& pts,
                   const std::vector<double>& contrasts, const std::vector<int>& impure, EdgeLine& line) {
  const int min_points = std::clamp(line.rows_searched / 3, std::min(5, o.min_points), o.min_points);
  line.points = static_cast<int>(pts.size());
  if (pts.empty()) return;
  // Each point weighs in the line fit by its precision: a row's position error, from the
  // image's noise and from any misfit of the edge model in grey levels, goes as one over
  // its contrast. Rows of low contrast (ground nearly as dark as the side below the
  // horizon) count less; no row counts more than one of the edge's typical (median)
  // contrast, so a few rows of odd contrast (a tag's white border) cannot take the line.
  const double typical = upper_median(contrasts);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const double c = std::min(contrasts[i], typical);
    pts[i].weight = c * c;
  }
  if (o.method == EdgeMethod::area && !o.lossy) mark_impure_rows(noise_sigma, o.settle_fraction, typical, impure, &pts);
  const UprightPrior upright = UprightPrior::of(search, o);
  LineFit fit;
  const bool found = robust_line(pts, o.inlier_threshold_px, min_points, &fit, upright);
  if (upright.active && (!found || 2 * fit.inliers.size() < pts.size())) {
    LineFit free;
    if (robust_line(pts, o.inlier_threshold_px, min_points, &free) &&
        !upright.admits(free.u0, free.slope, free.v_ref) && free.inliers.size() > (found ? fit.inliers.size() : 0))
      line.leaning_inliers = static_cast<int>(free.inliers.size());
  }
  if (!found) return;
  auto rows_in = [](double first, double second) {
    return [first, second](const Point& p) { return p.v >= first && p.v <= second; };
  };
  for (const SuspectRows& band : search.suspect_rows) {
    int dropped =
        drop_disagreeing(pts, rows_in(band.first, band.second), true, o.inlier_threshold_px, min_points, &fit);
    if (dropped < 0 && band.core_first <= band.core_second)
      dropped = drop_disagreeing(pts, rows_in(band.core_first, band.core_second), true, o.inlier_threshold_px,
                                 min_points, &fit);
    line.rows_set_aside += std::max(0, dropped);
  }
  line.rows_set_aside +=
      std::max(0, drop_disagreeing(
                      pts, [](const Point& p) { return p.impure; }, false, o.inlier_threshold_px, min_points, &fit));
  line.fitted_slope = fit.slope;
  line.found = true;
  line.u0 = fit.u0;
  line.slope = fit.slope;
  line.v_ref = fit.v_ref;
  line.inliers = static_cast<int>(fit.inliers.size());
  line.rms_residual_px = fit.rms;
  line.sigma_u_px = fit.sigma_u;
  line.v_min = 1e300;
  line.v_max = -1e300;
  double csum = 0;
  for (int i : fit.inliers) {
    line.v_min = std::min(line.v_min, pts[i].v);
    line.v_max = std::max(line.v_max, pts[i].v);
    csum += contrasts[i];
    line.inlier_points_px.emplace_back(pts[i].u, pts[i].v);
  }
  line.contrast = csum / line.inliers;
}

}  // namespace enclose::perception::detail
