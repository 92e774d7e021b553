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

}  // namespace enclose::perception::detail
