#include "edge_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Core>
#include <Eigen/QR>

namespace enclose::perception::detail {

namespace {

/// The PSFs tabulated. Gaussians [sigma, px]: sharp (the box of an ideal sensor, a path
/// tracer's narrow pixel filter) to soft optics. Discs [radius, px]: a lens's defocus in
/// geometric optics, whose line spread is a half ellipse, not a Gaussian (a 3 px disc read
/// with the nearest Gaussian put the edge 0.9 px out under 2% noise). Each also as a filter
/// on the sampled image (BlurKind::sampled_*), the blur of an image-processing pipeline or
/// of a simulation's post-process, which spreads whole pixels, not the scene: read with
/// the continuous PSFs alone a 1 px filtered disc put edges 0.09-0.11 px inward,
/// noise-free (edges_small); a lit limb under a 1-3 px filter comes out 0.16-0.33 px off
/// with the area method, within 0.001 px with these
/// (EdgeModel.ABlurAppliedToTheSampledImageIsReadAsTheFilterItIs). Gaussian filters are
/// tabulated from 0.6 px; narrower ones were not tried.
constexpr double kGaussianSigmas[] = {0.0, 0.15, 0.3, 0.45, 0.6, 0.8, 1.0, 1.3, 1.7, 2.2};
constexpr double kDiscRadii[] = {1.0, 1.5, 2.0, 2.5, 3.0, 4.0};
constexpr double kSampledGaussianSigmas[] = {0.6, 0.8, 1.0, 1.3, 1.7, 2.2};

double positive_power(double y, double power) { return y > 0 ? std::pow(y, power) : 0.0; }

using BlurKind = EdgeProfileModel::BlurKind;
/// A filter on the sampled image (taps at whole pixels), not the optics' blur.
bool is_filter(BlurKind kind) { return kind == BlurKind::sampled_gaussian || kind == BlurKind::sampled_disc; }
bool is_gaussian(BlurKind kind) { return kind == BlurKind::gaussian || kind == BlurKind::sampled_gaussian; }

}  // namespace

std::vector<double> EdgeProfileModel::responses(BlurKind kind, double width, int first, int n) {
  constexpr double h = 1.0 / kSteps;
  // The target side's functions x^p (p = 0, 1/2, 1 for x > 0) integrated over a pixel
  // centred at d, analytically, on the grid widened by the PSF's reach.
  const bool sampled = is_filter(kind), gaussian = is_gaussian(kind);
  const int pad = sampled ? (static_cast<int>(std::ceil((gaussian ? 4.0 : 1.0) * width)) + 1) * kSteps
                          : static_cast<int>(std::ceil((gaussian ? 6.0 : 1.0) * width * kSteps));
  const int wide = n + 2 * pad;
  constexpr int kTarget = kBases - 2;
  constexpr double kPowers[kTarget] = {0.0, 0.5, 1.0};
  std::vector<double> boxed(kTarget * static_cast<std::size_t>(wide));
  for (int j = 0; j < wide; ++j) {
    const double d = (first - pad + j) * h;
    for (int f = 0; f < kTarget; ++f) {
      const double q = kPowers[f] + 1.0;
      boxed[kTarget * j + f] = (positive_power(d + 0.5, q) - positive_power(d - 0.5, q)) / q;
    }
  }
  // Then the PSF's line spread, sampled on the same grid and normalised to sum 1: a
  // Gaussian's is a Gaussian, a disc's of radius r is sqrt(r^2 - z^2). A filter on the
  // sampled image has taps at whole pixels only, each the line spread integrated over its
  // pixel.
  auto spread = [&](double z) {
    return gaussian ? std::exp(-0.5 * std::pow(z / width, 2)) : std::sqrt(std::max(0.0, width * width - z * z));
  };
  std::vector<double> weights(2 * pad + 1, sampled ? 0.0 : 1.0);
  if (width > 0) {
    if (!sampled)
      for (int k = -pad; k <= pad; ++k) weights[k + pad] = spread(k * h);
    else
      for (int m = -pad / kSteps; m <= pad / kSteps; ++m)
        for (int sub = -kSteps / 2; sub < kSteps / 2; ++sub) weights[m * kSteps + pad] += spread(m + (sub + 0.5) * h);
    double total = 0;
    for (double w : weights) total += w;
    for (double& w : weights) w /= total;
  }
  std::vector<double> out(kBases * static_cast<std::size_t>(n));
  for (int j = 0; j < n; ++j) {
    double g[kTarget] = {};
    for (int k = -pad; k <= pad; ++k)
      for (int f = 0; f < kTarget; ++f) g[f] += weights[k + pad] * boxed[kTarget * (j + pad - k) + f];
    // The background's side: 1 and x where x < 0, i.e. 1 - H and x - x H, and x blurred
    // by a symmetric kernel is x.
    double* r = &out[kBases * static_cast<std::size_t>(j)];
    r[0] = 1.0 - g[0], r[1] = (first + j) * h - g[2];
    for (int f = 0; f < kTarget; ++f) r[2 + f] = g[f];
  }
  return out;
}

EdgeProfileModel::EdgeProfileModel() {
  std::vector<std::pair<BlurKind, double>> psfs;
  for (double sigma : kGaussianSigmas) psfs.emplace_back(BlurKind::gaussian, sigma);
  for (double radius : kDiscRadii) psfs.emplace_back(BlurKind::disc, radius);
  for (double sigma : kSampledGaussianSigmas) psfs.emplace_back(BlurKind::sampled_gaussian, sigma);
  for (double radius : kDiscRadii) psfs.emplace_back(BlurKind::sampled_disc, radius);
  for (const auto& [kind, width] : psfs) {
    Level level;
    level.kind = kind;
    level.width = width;
    // The window holds the transition's tails (two sigmas, or the disc's radius, past the
    // mixed pixel) and the side pixels beyond them that fix the shading.
    // A filter's taps reach half a pixel further: the whole of their pixels.
    const double reach = (is_gaussian(kind) ? 2.0 * width : width) + (is_filter(kind) ? 0.5 : 0.0);
    const int tails = std::max(0, static_cast<int>(std::ceil(reach)) - 1);
    level.background_pixels = kBackgroundPixels + tails;
    level.target_pixels = kTargetPixels + tails;
    const int count = level.count();
    // Every d a trial reads, on the 1 / kSteps grid: -background_pixels - 1.5 px to
    // target_pixels + 1.5 px.
    const int first = -(level.background_pixels * kSteps + kReachSteps);
    const std::vector<double> table = responses(kind, width, first, (count - 1) * kSteps + 2 * kReachSteps + 1);
    level.q.resize(static_cast<std::size_t>(kOffsets) * count * kBases);
    level.r.resize(static_cast<std::size_t>(kOffsets) * kBases * kBases);
    Eigen::MatrixXd a(count, kBases);
    for (int offset = 0; offset < kOffsets; ++offset) {
      // The edge `offset - kReachSteps` steps from the centre; pixel k's centre lies k - that from it.
      for (int k = -level.background_pixels; k <= level.target_pixels; ++k) {
        const double* row = &table[kBases * static_cast<std::size_t>(k * kSteps - (offset - kReachSteps) - first)];
        for (int c = 0; c < kBases; ++c) a(k + level.background_pixels, c) = row[c];
      }
      const Eigen::HouseholderQR<Eigen::MatrixXd> qr(a);
      const Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(count, kBases);
      const Eigen::MatrixXd r = qr.matrixQR().topRows(kBases).triangularView<Eigen::Upper>();
      std::copy(q.data(), q.data() + count * kBases, &level.q[static_cast<std::size_t>(offset) * count * kBases]);
      std::copy(r.data(), r.data() + kBases * kBases, &level.r[static_cast<std::size_t>(offset) * kBases * kBases]);
    }
    levels_.push_back(std::move(level));
  }
}

const EdgeProfileModel& EdgeProfileModel::instance() {
  static const EdgeProfileModel model;
  return model;
}

std::vector<int> EdgeProfileModel::blur_levels(BlurKind kind) const {
  std::vector<int> levels;
  for (int k = 0; k < static_cast<int>(levels_.size()); ++k)
    if (levels_[k].kind == kind) levels.push_back(k);
  return levels;
}

int EdgeProfileModel::nearest_gaussian(double sigma) const {
  int best = 0;
  for (int k : blur_levels(BlurKind::gaussian))
    if (std::abs(levels_[k].width - sigma) < std::abs(levels_[best].width - sigma)) best = k;
  return best;
}

double EdgeProfileModel::rss_at(const Level& level, const double* y, double yy, int offset, double* qty) const {
  const int count = level.count();
  const double* q = &level.q[static_cast<std::size_t>(offset) * count * kBases];
  double explained = 0;
  for (int c = 0; c < kBases; ++c, q += count) {
    double dot = 0;
    for (int k = 0; k < count; ++k) dot += q[k] * y[k];
    explained += dot * dot;
    if (qty) qty[c] = dot;
  }
  return std::max(0.0, yy - explained);
}

bool EdgeProfileModel::fit_row(const float* p, int size, int start, int target_side, int blur, RowModelFit* out) const {
  const Level& level = levels_[blur];
  const int count = level.count();
  double y[64];
  if (count > 64) return false;
  int centre = start;
  for (int pass = 0; pass < 2; ++pass) {
    const int first =
        std::min(centre - target_side * level.background_pixels, centre + target_side * level.target_pixels);
    const int last =
        std::max(centre - target_side * level.background_pixels, centre + target_side * level.target_pixels);
    if (first < 0 || last >= size) return false;
    double yy = 0;
    for (int k = -level.background_pixels; k <= level.target_pixels; ++k) {
      y[k + level.background_pixels] = p[centre + target_side * k];
      yy += y[k + level.background_pixels] * y[k + level.background_pixels];
    }
    auto rss = [&](int offset) { return rss_at(level, y, yy, std::clamp(offset, 0, kOffsets - 1)); };
    // A ladder a quarter pixel apart over the 3 px of trial edges, then halving steps
    // around its best, then a parabola through the best trial and its neighbours.
    int best = 0;
    double best_rss = std::numeric_limits<double>::infinity();
    for (int offset = 0; offset < kOffsets; offset += kSteps / 4) {
      const double r = rss(offset);
      if (r < best_rss) best_rss = r, best = offset;
    }
    for (int step = kSteps / 8; step >= 1; step /= 2) {
      const int left = std::max(0, best - step), right = std::min(kOffsets - 1, best + step);
      const double rl = rss(left), rr = rss(right);
      if (rl < best_rss && rl <= rr)
        best_rss = rl, best = left;
      else if (rr < best_rss)
        best_rss = rr, best = right;
    }
    double fraction = 0;
    if (best > 0 && best < kOffsets - 1) {
      const double rl = rss(best - 1), rr = rss(best + 1), curvature = rl - 2 * best_rss + rr;
      if (curvature > 0) fraction = std::clamp(0.5 * (rl - rr) / curvature, -0.5, 0.5);
    }
    const double delta = (best + fraction - kReachSteps) / kSteps;  // the edge from the centre, towards the target
    const double e = centre + target_side * delta;
    if (std::abs(delta) > 0.5 && pass == 0) {
      centre = static_cast<int>(std::lround(e));  // the window again, centred on the edge found
      continue;
    }
    // The coefficients at the trial nearest the edge found: R x = Q^T y.
    using Vector = Eigen::Matrix<double, kBases, 1>;
    Vector qty;
    rss_at(level, y, yy, best, qty.data());
    const Eigen::Map<const Eigen::Matrix<double, kBases, kBases>> r(
        &level.r[static_cast<std::size_t>(best) * kBases * kBases]);
    const Vector x = r.triangularView<Eigen::Upper>().solve(qty);
    if (!x.allFinite()) return false;
    out->position = e;
    out->residual_rms = std::sqrt(best_rss / std::max(1, count - kBases - 1));
    out->background = x[0];
    out->target_level = x.tail(kBases - 2).sum();
    out->contrast = std::abs(out->target_level - out->background);
    return true;
  }
  return false;
}

bool model_row_edge(const float* p, int size, int start, double guess, const EdgeOptions& o, int target_side, int blur,
                    ProfileEdge* out, double* variance) {
  RowModelFit fit;
  if (!EdgeProfileModel::instance().fit_row(p, size, start, target_side, blur, &fit)) return false;
  if (variance) *variance = fit.residual_rms * fit.residual_rms;
  if (fit.contrast < o.min_contrast) return false;
  if (fit.residual_rms > std::max(o.max_flank_roughness * fit.contrast, o.max_flank_roughness_sigmas * o.noise_sigma))
    return false;
  if (std::abs(fit.position - guess) > o.search_half_width_px + 0.5) return false;
  out->position = fit.position;
  out->contrast = fit.contrast;
  out->background = fit.background;
  out->target_level = fit.target_level;
  out->impure_background = 0;
  return true;
}

}  // namespace enclose::perception::detail
