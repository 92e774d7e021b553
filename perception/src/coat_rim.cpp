#include "coat_rim.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

namespace enclose::perception {

double coat_rim_reflectance(double gloss, double f0) { return gloss * (1 - f0) / (1 - gloss * f0); }

double fresnel_reflectance(double cos_i, double f0) {
  const double root = std::sqrt(std::clamp(f0, 0.0, 0.99)), n = (1 + root) / (1 - root);
  const double c = std::clamp(cos_i, 0.0, 1.0), g = std::sqrt(n * n - 1 + c * c);
  const double a = (g - c) / (g + c), b = (c * (g + c) - 1) / (c * (g - c) + 1);
  return 0.5 * a * a * (1 + b * b);
}

namespace detail {

namespace {

/// The integrals of the rim's shape S(u) u over [0, U] (CoatedRim: S = (F - f0) / (1 - f0),
/// u = cos i): the rim term S(sqrt(2 x / R)) integrated over x from 0 is R times this at
/// U = sqrt(2 x / R), since dx = R u du. Tabulated for f0 = 0, 0.01, .. 0.99 and U on a
/// grid of 1/1024 (Simpson's rule between nodes), read by linear interpolation in both:
/// built once, on first use (2 x 10^5 evaluations of the Fresnel equations).
class RimIntegrals {
 public:
  static constexpr int kF0Steps = 99, kUSteps = 1024;
  static const RimIntegrals& instance() {
    static const RimIntegrals tables;
    return tables;
  }
  double at(double U, double f0) const {
    const double fu = std::clamp(U, 0.0, 1.0) * kUSteps, ff = std::clamp(f0, 0.0, 0.99) * 100;
    const int iu = std::min(static_cast<int>(fu), kUSteps - 1), jf = std::min(static_cast<int>(ff), kF0Steps - 1);
    const double wu = fu - iu, wf = ff - jf;
    auto value = [&](int j, int i) { return table_[static_cast<std::size_t>(j) * (kUSteps + 1) + i]; };
    const double lo = (1 - wu) * value(jf, iu) + wu * value(jf, iu + 1);
    const double hi = (1 - wu) * value(jf + 1, iu) + wu * value(jf + 1, iu + 1);
    return (1 - wf) * lo + wf * hi;
  }

 private:
  RimIntegrals() : table_(static_cast<std::size_t>(kF0Steps + 1) * (kUSteps + 1)) {
    for (int j = 0; j <= kF0Steps; ++j) {
      const double f0 = 0.01 * j;
      auto integrand = [&](double u) { return (fresnel_reflectance(u, f0) - f0) / (1 - f0) * u; };
      double sum = 0, at_a = integrand(0.0);
      for (int i = 1; i <= kUSteps; ++i) {
        const double a = static_cast<double>(i - 1) / kUSteps, b = static_cast<double>(i) / kUSteps;
        const double at_b = integrand(b);
        sum += (b - a) / 6 * (at_a + 4 * integrand(0.5 * (a + b)) + at_b);
        at_a = at_b;
        table_[static_cast<std::size_t>(j) * (kUSteps + 1) + i] = sum;
      }
    }
  }
  std::vector<double> table_;  ///< f0 by f0, U = 0 .. 1
};

/// NaN where U is (an edge outside the pixel's span: no covered part).
double rim_integral(double U, double f0) {
  if (std::isnan(U)) return U;
  return RimIntegrals::instance().at(U, f0);
}

/// How badly the coat's model fits a row with its edge at `e` (CoatedRim): each target
/// pixel covering the inward distances [lo, hi] holds D (1 - G) + B G, G the coat's mean
/// excess over it, so D = (p - B G) / (1 - G) is what a matte side would show, and that
/// must be the body's smooth shading near the limb over the 8 pixels beyond the mixed
/// one, D(x) = a + b sqrt(x) (the Lambertian limb's leading terms: a term in x, its next,
/// is too weakly fixed over these pixels and took the rim's place, 0.03 px inward on the
/// glossy views).
/// The mixed pixel, covering c of its width, holds B - c (1 - G) (B - D). The sum of
/// squared residuals of both, D's coefficients fitted for this e.
double coat_misfit(const float* p, int size, double e, int target_side, double background, const CoatedRim& rim) {
  constexpr int kInner = 8;
  const int mixed = static_cast<int>(std::lround(e));
  const int last = mixed + target_side * kInner;
  if (mixed < 0 || mixed >= size || last < 0 || last >= size) return std::numeric_limits<double>::infinity();
  // Pixel k >= 1 beyond the mixed one spans the inward distances [covered + k - 1,
  // covered + k]: the coat's integral at those boundaries, shared by neighbours.
  const double covered = 0.5 + target_side * (mixed - e);
  const double R = rim.limb_radius_px;
  double integral[kInner + 1];
  for (int j = 0; j <= kInner; ++j) integral[j] = R * rim_integral(std::sqrt(2.0 * (covered + j) / R), rim.f0);
  double root_x[kInner], d[kInner];                 // sqrt of each pixel centre's inward distance; its matte value
  double s1 = 0, sx = 0, sxx = 0, sy = 0, sxy = 0;  // least squares of d on (1, sqrt(x))
  for (int k = 1; k <= kInner; ++k) {
    const double g = std::min(rim.reflectance * (integral[k] - integral[k - 1]), 0.95);
    const double root = std::sqrt(covered + k - 0.5);
    root_x[k - 1] = root;
    d[k - 1] = (p[mixed + target_side * k] - background * g) / (1.0 - g);
    s1 += 1, sx += root, sxx += root * root, sy += d[k - 1], sxy += root * d[k - 1];
  }
  const double den = s1 * sxx - sx * sx;
  if (!(den > 0)) return std::numeric_limits<double>::infinity();
  const double b = (s1 * sxy - sx * sy) / den, a = (sy - b * sx) / s1;
  double sum = 0;
  for (int k = 0; k < kInner; ++k) sum += (d[k] - a - b * root_x[k]) * (d[k] - a - b * root_x[k]);
  if (covered > 0) {
    const double g = std::min(rim.reflectance * integral[0] / covered, 0.95);
    const double predicted = background - covered * (1.0 - g) * (background - a - b * std::sqrt(0.5 * covered));
    sum += (p[mixed] - predicted) * (p[mixed] - predicted);
  }
  return sum;
}

}  // namespace

/// A coated rim's edge (CoatedRim): where the coat's model fits the row best. The matte
/// estimate `start` lies up to a few tenths inward of it (the rim looks like background):
/// the misfit is sampled from half a pixel inward to a pixel outward of it, then refined
/// by parabolas through the best sample and its neighbours. NaN where no sample fits.
double coat_edge(const float* p, int size, double start, int target_side, double background, const CoatedRim& rim) {
  auto misfit = [&](double at) { return coat_misfit(p, size, at, target_side, background, rim); };
  double best = start, best_misfit = std::numeric_limits<double>::infinity(), spacing = 0.4;
  for (double outward : {-0.45, -0.05, 0.35, 0.75}) {
    const double at = start - target_side * outward;
    const double m = misfit(at);
    if (m < best_misfit) best = at, best_misfit = m;
  }
  if (!std::isfinite(best_misfit)) return std::numeric_limits<double>::quiet_NaN();
  for (int round = 0; round < 4; ++round) {
    spacing *= round == 0 ? 0.5 : 0.3;
    const double ml = misfit(best - spacing), mr = misfit(best + spacing);
    if (ml < best_misfit || mr < best_misfit) {  // the minimum lies beyond a neighbour: move there first
      const bool left = ml < mr;
      best += left ? -spacing : spacing;
      best_misfit = left ? ml : mr;
      continue;
    }
    const double curvature = ml - 2 * best_misfit + mr;
    if (!(curvature > 0)) break;
    const double at = best + 0.5 * (ml - mr) / curvature * spacing, m = misfit(at);
    if (m < best_misfit) best = at, best_misfit = m;
  }
  return best;
}

}  // namespace detail

}  // namespace enclose::perception
