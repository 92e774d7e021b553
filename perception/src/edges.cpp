#include "enclose/perception/edges.hpp"

#include "coat_rim.hpp"
#include "edge_line_fit.hpp"
#include "edge_model.hpp"
#include "median.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <utility>

#include <opencv2/imgproc.hpp>

namespace enclose::perception {

using namespace detail;

const char* to_string(Transfer transfer) { return transfer == Transfer::srgb ? "srgb" : "linear"; }

Transfer parse_transfer(const std::string& name) {
  if (name == "linear") return Transfer::linear;
  if (name == "srgb") return Transfer::srgb;
  throw std::invalid_argument("transfer = '" + name + "': must be linear or srgb");
}

const float* linear_values(Transfer transfer) {
  struct Tables {
    float linear[256], srgb[256];
    Tables() {
      for (int i = 0; i < 256; ++i) {
        const double c = i / 255.0;
        linear[i] = static_cast<float>(i);
        // IEC 61966-2-1's decoding curve.
        srgb[i] = static_cast<float>(255.0 * (c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4)));
      }
    }
  };
  static const Tables tables;
  return transfer == Transfer::srgb ? tables.srgb : tables.linear;
}

namespace {

/// Window pixels may leave the two sides' range by this fraction of the contrast.
constexpr double kWindowTolerance = 0.15;
/// A sharp edge's neighbours are pure within this fraction of the contrast (plus noise):
/// a box-filtered slanted edge leaves them a few percent, a 1 px defocus 12-17% in most
/// sub-pixel phases (limb_corrected).
constexpr double kSharpNeighbourTolerance = 0.1;
/// A blur's tail is settled where the rows' pooled background pixels are within this
/// fraction of the contrast (BlurProfile): a sharp edge's are exactly pure, and a median
/// over rows is not thrown by one row's texture, so the per-row settle_fraction's 3%
/// margin is not needed. A 3 px pillbox's last half pixel holds 0.7% of the contrast: at
/// 1% its window came out a pixel short (-0.13 px on the synthetic row), at 0.5% not.
constexpr double kPooledSettle = 0.005;

/// Least-squares fit of the flank: value and slope at the pixel nearest the edge.
struct Flank {
  double value_at_inner = 0;  ///< fitted intensity at the flank pixel next to the window
  double slope = 0;           ///< per pixel, pointing away from the edge
  double roughness = 0;       ///< max |residual|
};

Flank fit_flank(const float* p, int first, int count, int direction, bool linear) {
  // Pixels first, first + direction, ...: index k = distance from the window.
  double sk = 0, sv = 0, skk = 0, skv = 0;
  for (int k = 0; k < count; ++k) {
    const double v = p[first + direction * k];
    sk += k;
    sv += v;
    skk += k * k;
    skv += k * v;
  }
  Flank f;
  const double n = count;
  const double den = n * skk - sk * sk;
  f.slope = linear && den > 0 ? (n * skv - sk * sv) / den : 0.0;
  f.value_at_inner = (sv - f.slope * sk) / n;
  for (int k = 0; k < count; ++k)
    f.roughness = std::max(f.roughness, std::abs(p[first + direction * k] - (f.value_at_inner + f.slope * k)));
  return f;
}

/// Index of the largest |central difference| in [lo, hi], or -1.
int gradient_peak(const float* p, int size, int lo, int hi) {
  lo = std::max(lo, 1);
  hi = std::min(hi, size - 2);
  int best = -1;
  float best_g = 0;
  for (int i = lo; i <= hi; ++i) {
    const float g = std::abs(p[i + 1] - p[i - 1]);
    if (g > best_g) {
      best_g = g;
      best = i;
    }
  }
  return best;
}

/// The model method's row (model_row_edge), started at the gradient's peak near `guess`.
bool locate_model_edge(const float* p, int size, double guess, const EdgeOptions& o, int target_side, int blur,
                       ProfileEdge* out, double* variance) {
  const int g0 = static_cast<int>(std::lround(guess));
  const int peak = gradient_peak(p, size, g0 - o.search_half_width_px, g0 + o.search_half_width_px);
  return peak >= 0 && model_row_edge(p, size, peak, guess, o, target_side, blur, out, variance);
}

/// The covered fraction c in [0, 1] of a mixed pixel holding `value` when the background
/// `bg` meets a limb whose shading is a + b sqrt(x): (1 - c) bg + a c + (2/3) b c^1.5.
/// Solved in s = sqrt(c), where it is the cubic (2/3) b s^3 + (a - bg) s^2 + bg = value,
/// by Newton's method kept inside a shrinking bracket (a bisection step wherever Newton's
/// would leave it): a few polynomial steps (4.4 on average over random rows), where a
/// bisection in c took sixty square roots, about a quarter of a tracked frame. NaN where
/// no c in [0, 1] gives `value`.
double limb_covered_fraction(double bg, double a, double b, double value) {
  const double v0 = bg, v1 = a + (2.0 / 3.0) * b;
  const double span = v1 - v0;
  if ((value - v0) * (value - v1) > 0 || span == 0) return std::numeric_limits<double>::quiet_NaN();
  // h(s) rises from h(0) <= 0 to h(1) >= 0 across the bracket [lo, hi].
  auto h = [&](double s) { return ((a - bg) * s * s + (2.0 / 3.0) * b * s * s * s + bg - value) * span; };
  auto dh = [&](double s) { return (2.0 * (a - bg) * s + 2.0 * b * s * s) * span; };
  double lo = 0, hi = 1;
  double s = std::sqrt(std::clamp((value - v0) / span, 0.0, 1.0));  // the flat limb's answer
  for (int it = 0; it < 60; ++it) {
    const double f = h(s);
    if (f == 0) break;
    (f < 0 ? lo : hi) = s;
    const double d = dh(s);
    double next = d != 0 ? s - f / d : 0.5 * (lo + hi);
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    const bool settled = std::abs(next - s) < 1e-12 || hi - lo < 1e-12;
    s = next;
    if (settled) break;
  }
  return s * s;
}

/// A sharp edge of a lit cylinder: the side's shading near the limb rises or falls
/// as the square root of the distance x from the silhouette (the surface normal
/// turns as sqrt(2 x / R)), too steep for the flat or linear flank of the area
/// sum. Fits I(x) = a + b sqrt(x) to the target's pixels beside the edge and
/// solves the one mixed pixel for its covered fraction under that model.
double limb_corrected(const float* p, int size, double position, int target_side, const Flank& background,
                      double tolerance) {
  double e = position;
  {
    // Only a sharp edge has one mixed pixel: under blur its neighbours are mixed too,
    // and solving one pixel for the whole transition is wrong by up to 0.3 px. The
    // neighbour on the target's side must lie on the limb model fitted to the four
    // beyond it.
    const int m = static_cast<int>(std::lround(e));
    double s1 = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (int k = 2; k <= 5; ++k) {
      const int i = m + target_side * k;
      if (i < 0 || i >= size) return position;
      const double x = std::sqrt(std::abs(i - e));
      s1 += 1, sx += x, sy += p[i], sxx += x * x, sxy += x * p[i];
    }
    const double den = s1 * sxx - sx * sx;
    if (den <= 0) return position;
    const double b = (s1 * sxy - sx * sy) / den, a = (sy - b * sx) / s1;
    const int n = m + target_side, before = m - target_side;
    if (std::abs(p[n] - (a + b * std::sqrt(std::max(0.25, std::abs(n - e))))) > tolerance) return position;
    // And the neighbour on the background's side must be background.
    if (before < 0 || before >= size || std::abs(p[before] - background.value_at_inner) > tolerance) return position;
  }
  for (int iteration = 0; iteration < 2; ++iteration) {
    const int m = static_cast<int>(std::lround(e));
    // The target's pixels next to the mixed one: x = distance of their centres from the edge.
    double s1 = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (int k = 1; k <= 4; ++k) {
      const int i = m + target_side * k;
      if (i < 0 || i >= size) return position;
      const double x = std::sqrt(std::max(0.25, std::abs(i - e)));
      s1 += 1;
      sx += x;
      sy += p[i];
      sxx += x * x;
      sxy += x * p[i];
    }
    const double den = s1 * sxx - sx * sx;
    if (den <= 0) return position;
    const double b = (s1 * sxy - sx * sy) / den, a = (sy - b * sx) / s1;
    const double covered = limb_covered_fraction(background.value_at_inner, a, b, p[m]);
    if (!(covered >= 0)) return position;  // not bracketed: keep the area estimate
    const double next = target_side > 0 ? m + 0.5 - covered : m - 0.5 + covered;
    if (std::abs(next - position) > 0.75) return position;
    e = next;
  }
  return e;
}

/// The window [l, r]'s pixels wholly on the background's side of the edge at `position`
/// that do not read as the background's `level` (within `pure`): none on a sharp step; a
/// texture's edge beside it, or blur.
int impure_background(const float* p, int l, int r, double position, int target_side, double level, double pure) {
  int n = 0;
  for (int i = l; i <= r; ++i)
    if (target_side * (position - i) >= 0.5 && std::abs(p[i] - level) > pure) ++n;
  return n;
}

/// The gradient or area method's edge on the profile `p` with the window centred on the
/// pixel `centre` (locate_profile_edge): false where the window leaves the profile, the
/// flanks are rough or of too little contrast, or (area) a pixel inside it lies beyond
/// both sides.
bool measure_window(const float* p, int size, int centre, const EdgeOptions& o, int target_side, ProfileEdge* e) {
  // The window [l, r] spans the transition; the flanks lie just outside it.
  const int T = o.transition_half_width_px, F = o.flank_px;
  const int T_max = std::max(T, o.fixed_window_half_width);
  // The window grows until the pixels just outside it have settled: as narrow as
  // the blur allows, because the shading of the target's side near its limb is
  // steep and a wide window mixes it into the edge's area.
  const int outer_l = centre - T_max - F - 1, outer_r = centre + T_max + F + 1;
  if (outer_l < 0 || outer_r >= size) return false;
  const double rough_contrast = std::abs(p[outer_l] - p[outer_r]);
  int t = o.fixed_window_half_width > 0 ? o.fixed_window_half_width : 1;
  for (; t < T && o.fixed_window_half_width <= 0; ++t) {
    // Only the background side decides: the target's side carries the limb's
    // shading, which never settles near the edge.
    const double settle = o.settle_fraction * rough_contrast;
    const bool left_settled = std::abs(p[centre - t - 1] - p[centre - t - 2]) <= settle;
    const bool right_settled = std::abs(p[centre + t + 1] - p[centre + t + 2]) <= settle;
    if (target_side > 0 ? left_settled : target_side < 0 ? right_settled : (left_settled && right_settled)) break;
  }
  const int l = centre - t, r = centre + t;
  if (l - F < 0 || r + F >= size) return false;
  // The background is flat; only the target's side has a shading trend to follow.
  const Flank left = fit_flank(p, l - 1, F, -1, target_side < 0);
  const Flank right = fit_flank(p, r + 1, F, +1, target_side > 0);
  const double contrast = std::abs(left.value_at_inner - right.value_at_inner);
  if (contrast < o.min_contrast) return false;
  const double tolerance = std::max(o.max_flank_roughness * contrast, o.max_flank_roughness_sigmas * o.noise_sigma);
  if (std::max(left.roughness, right.roughness) > tolerance) return false;
  e->contrast = contrast;
  e->background = target_side > 0 ? left.value_at_inner : right.value_at_inner;
  if (o.method == EdgeMethod::gradient) {
    const double a = std::abs(p[centre] - p[centre - 2]), b = std::abs(p[centre + 1] - p[centre - 1]),
                 c = std::abs(p[centre + 2] - p[centre]);
    const double den = a - 2 * b + c;
    const double delta = den < 0 ? 0.5 * (a - c) / den : 0.0;
    if (std::abs(delta) > 1.0) return false;
    e->position = centre + delta;
    return true;
  }
  // Partial-area effect: each pixel holds L on its left part and R on its right
  // part, L and R extrapolated linearly from the flanks (shading near the limb).
  // A step's window lies between its two sides: a tag cell or a texture edge
  // inside it would not. (Loosely: the limb's shading keeps changing inside it.)
  const double window_tolerance = std::max(kWindowTolerance * contrast, tolerance);
  const double lo = std::min(left.value_at_inner, right.value_at_inner) - window_tolerance;
  const double hi = std::max(left.value_at_inner, right.value_at_inner) + window_tolerance;
  for (int i = l; i <= r; ++i)
    if (p[i] < lo || p[i] > hi) return false;
  double left_area = 0;
  for (int i = l; i <= r; ++i) {
    const double L = left.value_at_inner - left.slope * (i - (l - 1));
    const double R = right.value_at_inner - right.slope * ((r + 1) - i);
    const double d = L - R;
    if (std::abs(d) < 0.5 * o.min_contrast) return false;
    left_area += std::clamp((p[i] - R) / d, -0.5, 1.5);
  }
  e->position = l - 0.5 + left_area;
  // What a sharp step leaves of either side's level: its pixels pure to this.
  const double pure = kSharpNeighbourTolerance * contrast + 2.0 * o.noise_sigma;
  e->impure_background = target_side == 0
                             ? 0
                             : impure_background(p, l, r, e->position, target_side,
                                                 target_side > 0 ? left.value_at_inner : right.value_at_inner, pure);
  if (t == 1 && target_side != 0 && o.fixed_window_half_width <= 0)
    e->position = limb_corrected(p, size, e->position, target_side, target_side > 0 ? left : right, pure);
  e->target_level = target_side > 0 ? right.value_at_inner : left.value_at_inner;
  return true;
}

}  // namespace

bool locate_profile_edge(const float* raw, int size, double guess, const EdgeOptions& o, int target_side,
                         ProfileEdge* out, const CoatedRim& rim) {
  if (o.method == EdgeMethod::model) {
    // One row alone: the PSF as given (a Gaussian), or the box.
    if (target_side == 0) return false;
    const int blur = EdgeProfileModel::instance().nearest_gaussian(std::max(0.0, o.model_blur_sigma_px));
    return locate_model_edge(raw, size, guess, o, target_side, blur, out, nullptr);
  }
  const int g0 = static_cast<int>(std::lround(guess));
  const int peak = gradient_peak(raw, size, g0 - o.search_half_width_px, g0 + o.search_half_width_px);
  if (peak < 0) return false;
  ProfileEdge e;
  if (!measure_window(raw, size, peak, o, target_side, &e)) return false;
  // Centre the window on the estimate once, so the transition sits mid-window.
  const int centred = static_cast<int>(std::lround(e.position));
  if (o.method == EdgeMethod::area && centred != peak) {
    ProfileEdge again;
    if (measure_window(raw, size, centred, o, target_side, &again)) e = again;
  }
  if (rim.active() && target_side != 0) {
    e.position = coat_edge(raw, size, e.position, target_side, e.background, rim);
    if (!std::isfinite(e.position)) return false;
    // The area estimate the background's pixels were judged from lay inward of this edge.
    e.impure_background = 0;
  }
  if (std::abs(e.position - guess) > o.search_half_width_px + 0.5) return false;
  *out = e;
  return true;
}

namespace {

/// One edge plane's pixels as linear intensities: an 8-bit plane through its transfer
/// curve, a float plane (shading_free_plane: linear already) as it is.
class PlaneValues {
 public:
  PlaneValues(const cv::Mat& plane, Transfer transfer)
      : plane_(plane), lut_(plane.type() == CV_8UC1 ? linear_values(transfer) : nullptr) {}
  /// Row `row`'s value at `col`, the column clamped into the image.
  float at(int row, int col) const {
    col = std::clamp(col, 0, plane_.cols - 1);
    return lut_ ? lut_[plane_.ptr<uint8_t>(row)[col]] : plane_.ptr<float>(row)[col];
  }
  int rows() const { return plane_.rows; }
  int cols() const { return plane_.cols; }
  /// Row `row`'s values at columns start .. start + n - 1 into `out`, clamped likewise.
  void read_row(int row, int start, int n, float* out) const {
    const int last = plane_.cols - 1;
    if (start >= 0 && start + n - 1 <= last) {  // inside the image, as nearly every row is
      if (lut_) {
        const uint8_t* src = plane_.ptr<uint8_t>(row) + start;
        for (int k = 0; k < n; ++k) out[k] = lut_[src[k]];
      } else {
        std::copy_n(plane_.ptr<float>(row) + start, n, out);
      }
      return;
    }
    if (lut_) {
      const uint8_t* src = plane_.ptr<uint8_t>(row);
      for (int k = 0; k < n; ++k) out[k] = lut_[src[std::clamp(start + k, 0, last)]];
    } else {
      const float* src = plane_.ptr<float>(row);
      for (int k = 0; k < n; ++k) out[k] = src[std::clamp(start + k, 0, last)];
    }
  }

 private:
  const cv::Mat& plane_;
  const float* lut_;
};

/// Noise sigma [grey levels] from the second differences along rows of the search
/// band: sigma = 1.4826 median|d2| / sqrt(6), robust to the edge and texture.
double estimate_noise(const PlaneValues& value, const EdgeSearch& search, const CameraModel& camera, int half) {
  std::vector<float> d2;
  const double span = search.v_end - search.v_begin;
  for (int k = 0; k < 16; ++k) {
    const double v = search.v_begin + span * (k + 0.5) / 16;
    const Eigen::Vector2d pd = camera.distorted_pixel({search.u0 + search.slope * (v - search.v_ref), v});
    const int row = static_cast<int>(std::lround(pd.y())), c = static_cast<int>(std::lround(pd.x()));
    if (row < 0 || row >= value.rows()) continue;
    for (int col = std::max(1, c - half); col <= std::min(value.cols() - 2, c + half); ++col)
      d2.push_back(std::abs(value.at(row, col - 1) - 2.0f * value.at(row, col) + value.at(row, col + 1)));
  }
  if (d2.empty()) return 0.0;
  return 1.4826 * upper_median(std::move(d2)) / std::sqrt(6.0);
}

}  // namespace

namespace {

/// Half the width of the window find_edge reads around the predicted column of a row.
int profile_half_width(const EdgeOptions& o) {
  return o.search_half_width_px + std::max(o.transition_half_width_px, o.fixed_window_half_width) + o.flank_px + 2;
}

/// Where a blur's transition has settled on an edge's background side, from all its rows:
/// each row's background-side pixels, normalised to 0 at its background and 1 at its
/// target's level, binned by their centres' distance from its edge estimate (half-pixel
/// bins: rows differ in phase) and reduced to each bin's median (a textured row is
/// outvoted, the noise falls by the rows' square root). A pixel whose centre lies x from
/// the edge is pure once the blur's reach plus its own half width is below x: at x = 0.5
/// on a sharp (box-filtered) edge, at r + 0.5 under a pillbox of radius r.
class BlurProfile {
 public:
  static constexpr int kBins = 15;
  static constexpr double kBinWidth = 0.5;  ///< the first bin starts at x = kBinWidth

  void add(const float* p, int size, const ProfileEdge& e, int target_side) {
    const double span = e.target_level - e.background;
    if (target_side == 0 || std::abs(span) <= 0) return;
    ++rows_;
    // The background side's pixels from kBinWidth to (kBins + 1) kBinWidth out.
    const double reach = (kBins + 1) * kBinWidth;
    const int first = std::max(0, static_cast<int>(std::floor(std::min(e.position, e.position - target_side * reach))));
    const int last =
        std::min(size - 1, static_cast<int>(std::ceil(std::max(e.position, e.position - target_side * reach))));
    for (int i = first; i <= last; ++i) {
      const int bin = static_cast<int>(std::floor(target_side * (e.position - i) / kBinWidth)) - 1;
      if (bin >= 0 && bin < kBins) bins_[bin].push_back(static_cast<float>((p[i] - e.background) / span));
    }
  }

  /// The distance from the edge from which on the background's pixels are pure: the
  /// first bin of three pixels or more whose median is not towards the target from the
  /// background by more than `settle`, plus two of that median's noise. A blur's tail
  /// falls off monotonically, so a pure bin with an impure one beyond it is texture beside
  /// a sharp edge, not blur (the ground 1-1.5 px beside the silhouette, seen from above: a
  /// window widened to it was 0.18 px off). Where the noise allowance is the larger, the
  /// tail below it cannot be seen and the distance is taken a pixel further: a 3 px
  /// pillbox's last 1% (2.5-3 px out) hides under 2% noise, and a window a pixel short of
  /// it was 0.14 px inward over 20 noise seeds (0.03 px with the pixel added). NaN where
  /// there are too few rows to say.
  double settled_distance(double settle, double noise_sigma, double contrast) const {
    if (rows_ < 5) return std::numeric_limits<double>::quiet_NaN();
    for (int k = 0; k < kBins; ++k) {
      const std::size_t n = bins_[k].size();
      if (n < 3) continue;
      // A median of n values is about 1.25 sigma / sqrt(n) uncertain.
      const double noise = 2.0 * 1.25 * noise_sigma / (std::max(contrast, 1e-9) * std::sqrt(static_cast<double>(n)));
      // A blur's tail lies between the background and the target: a bin beyond the
      // background, away from the target's level, is another level beside the edge.
      if (upper_median(bins_[k]) <= settle + noise) return kBinWidth * (k + 1) + (noise > settle ? 1.0 : 0.0);
    }
    return kBinWidth * (kBins + 1);
  }

 private:
  int rows_ = 0;
  std::array<std::vector<float>, kBins> bins_;
};

}  // namespace

cv::Rect find_edge_footprint(const CameraModel& camera, const EdgeSearch& search, const EdgeOptions& o) {
  // The predicted line (a curve once distorted) sampled densely over its rows; each read
  // row spans the profile's half width around the rounded column, Canny's Sobel one
  // pixel more.
  double u0 = 1e300, u1 = -1e300, v0 = 1e300, v1 = -1e300;
  constexpr int kSamples = 32;
  for (int k = 0; k <= kSamples; ++k) {
    const double v = search.v_begin + (search.v_end - search.v_begin) * k / kSamples;
    const Eigen::Vector2d p = camera.distorted_pixel({search.u0 + search.slope * (v - search.v_ref), v});
    u0 = std::min(u0, p.x()), u1 = std::max(u1, p.x()), v0 = std::min(v0, p.y()), v1 = std::max(v1, p.y());
  }
  // Pixel coordinates become ints only within a bound far outside any image, so a line
  // predicted to infinity (a degenerate prior) gives an empty footprint, not an overflow.
  const auto to_int = [](double x) { return static_cast<int>(std::clamp(x, -1e7, 1e7)); };
  const int pad_u = profile_half_width(o) + 2, pad_v = 4;
  const int x0 = to_int(std::floor(u0)) - pad_u, x1 = to_int(std::ceil(u1)) + pad_u;
  const int y0 = to_int(std::floor(v0)) - pad_v, y1 = to_int(std::ceil(v1)) + pad_v;
  return {x0, y0, x1 - x0 + 1, y1 - y0 + 1};
}

/// Canny's edge map over the band between the search's first and last predicted pixels
/// `a` and `b` (distorted), `half` wider each side (its place in `roi`).
cv::Mat canny_band(const cv::Mat& gray, const Eigen::Vector2d& a, const Eigen::Vector2d& b, int half,
                   const EdgeOptions& o, cv::Rect* roi) {
  const int x0 = static_cast<int>(std::floor(std::min(a.x(), b.x()))) - half;
  const int x1 = static_cast<int>(std::ceil(std::max(a.x(), b.x()))) + half;
  const int y0 = static_cast<int>(std::floor(std::min(a.y(), b.y()))) - 2;
  const int y1 = static_cast<int>(std::ceil(std::max(a.y(), b.y()))) + 2;
  *roi = cv::Rect(x0, y0, x1 - x0 + 1, y1 - y0 + 1) & cv::Rect(0, 0, gray.cols, gray.rows);
  cv::Mat map;
  if (roi->area() > 0) cv::Canny(gray(*roi), map, 2.0 * o.min_contrast, 4.0 * o.min_contrast, 3, true);
  return map;
}

namespace {

/// One row's edge point: its column (distorted), contrast and impure background pixels.
struct RowPoint {
  double u = 0, contrast = 0;
  int impure_pixels = 0;
};

/// The canny method's point on one row: the edge pixel of `map` (its place `roi`) nearest
/// the predicted column `c`, within the search's half width.
bool canny_row_point(const cv::Mat& map, const cv::Rect& roi, int row, int c, const EdgeOptions& o, RowPoint* out) {
  if (map.empty()) return false;
  const int r = row - roi.y;
  if (r < 0 || r >= map.rows) return false;
  for (int du = 0; du <= o.search_half_width_px; ++du)
    for (int s : {-1, 1}) {
      const int col = c + s * du - roi.x;
      if (col >= 0 && col < map.cols && map.at<uint8_t>(r, col)) {
        out->u = col + roi.x;
        out->contrast = o.min_contrast;
        return true;
      }
    }
  return false;
}

/// The profile methods' point on one row: the row's pixels around the predicted column
/// read through the image's transfer curve, then located by the method in `options`.
struct RowReader {
  const PlaneValues& value;
  const EdgeOptions& options;
  int target_side, model_blur;
  const CoatedRim& rim;
  BlurProfile* blur;                        ///< where given, each row's profile is pooled into it
  std::vector<double>* fits;                ///< model method: where given, each row's residual variance
  int reach = profile_half_width(options);  ///< pixels read either side of the predicted column
  std::vector<float> profile = std::vector<float>(static_cast<std::size_t>(2 * reach + 1));

  bool read(int row, double predicted_u, RowPoint* out) {
    const int c = static_cast<int>(std::lround(predicted_u));
    const int start = c - reach, size = static_cast<int>(profile.size());
    value.read_row(row, start, size, profile.data());
    // Only the part of the profile inside the image is searched.
    const int lo = std::max(0, -start), hi = std::min(size - 1, value.cols() - 1 - start);
    const double guess = predicted_u - start - lo;
    ProfileEdge e;
    if (options.method == EdgeMethod::model) {
      double variance = std::numeric_limits<double>::infinity();
      const bool found =
          locate_model_edge(profile.data() + lo, hi - lo + 1, guess, options, target_side, model_blur, &e, &variance);
      if (fits) fits->push_back(variance);
      if (!found) return false;
    } else if (!locate_profile_edge(profile.data() + lo, hi - lo + 1, guess, options, target_side, &e, rim)) {
      return false;
    }
    if (blur) blur->add(profile.data() + lo, hi - lo + 1, e, target_side);
    out->u = start + lo + e.position;
    out->contrast = e.contrast;
    out->impure_pixels = e.impure_background;
    return true;
  }
};

}  // namespace

/// The area method's second pass where the rows' pooled profile shows a blurred edge.
template <typename ReadRows>
void reread_with_pooled_window(const EdgeOptions& row_options, const BlurProfile& blur,
                               const std::vector<double>& contrasts, ReadRows& read_rows, EdgeLine& line) {
  // A blur is the same all along an edge (its generator lies at one depth), but each
  // row's window, grown until its background side settles, is not: a defocus's soft
  // start settles a row a pixel or two early (a 2 px pillbox's first pixel is within 1%
  // of the background), and noise settles or unsettles rows at random. A window short of
  // the transition on the target's side has its flank fitted to the transition's tail
  // (+0.13 px outward at a 2 px defocus, noise-free), and rows of mixed windows mix
  // their biases. Where the rows' pooled profile shows a blurred edge (its background
  // pure only from 2 px out: a sharp edge's is from 0.5 px, a 1 px pillbox's from 1.5
  // px, which the rows' own windows hold), every row is read again with the one window
  // that holds its transition, as far past the edge on the target's side as the
  // background's side takes to settle: the pixels whose centres lie within that
  // distance of the edge, wherever it falls in the centre pixel.
  const double settled = blur.settled_distance(kPooledSettle, row_options.noise_sigma, upper_median(contrasts));
  if (settled >= 2.0) {
    EdgeOptions wide = row_options;
    wide.fixed_window_half_width =
        std::min(static_cast<int>(std::ceil(settled - 0.5)), row_options.transition_half_width_px + 2);
    read_rows(wide);
    line.window_half_width_px = wide.fixed_window_half_width;
  }
}

namespace {

/// One edge's rows as find_edge reads them: each row's predicted column through the lens,
/// its pixels through the plane's transfer curve, the noise estimated once from the band
/// where the options do not give it (options()).
class EdgeRows {
 public:
  /// One pass's points, a row each that gives an edge.
  struct Pass {
    std::vector<Point> pts;
    std::vector<double> contrasts;
    std::vector<int> impure;
    int rows_searched = 0;
    bool touches_border = false;
  };

  EdgeRows(const cv::Mat& plane, const CameraModel& camera, const EdgeSearch& search, const EdgeOptions& o)
      : plane_(plane), camera_(camera), search_(search), options_(o), value_(plane, o.transfer) {
    half_ = profile_half_width(o);
    // Canny's edge map over the search band, for the pixel-level baseline.
    if (o.method == EdgeMethod::canny)
      canny_map_ = canny_band(plane, predicted(search.v_begin), predicted(search.v_end), half_, o, &canny_roi_);
    if (options_.noise_sigma <= 0) options_.noise_sigma = estimate_noise(value_, search, camera, half_);
    target_side_ = search.side == EdgeSide::left ? +1 : -1;
    step_ = std::max<double>(o.row_step, std::ceil((search.v_end - search.v_begin) / std::max(1, o.max_rows)));
    model_every_ = std::max(1.0, std::floor(std::max(1.0, (search.v_end - search.v_begin) / step_) / 12.0));
  }

  /// The options rows are read with: the caller's, the noise estimated where not given.
  const EdgeOptions& options() const { return options_; }

  /// One pass over the rows with `ro`, every `every`-th of them; the model method reads at
  /// blur level `model_blur` and, where `fits` is given, leaves there each row's residual
  /// variance; the area method pools each row's profile into `blur` where given.
  void read(const EdgeOptions& ro, int model_blur, BlurProfile* blur, double every, std::vector<double>* fits,
            Pass& out) const {
    RowReader reader{value_, ro, target_side_, model_blur, search_.rim, blur, fits};
    out.pts.clear(), out.contrasts.clear(), out.impure.clear();
    out.rows_searched = 0;
    int last_row = INT32_MIN;
    for (double v = std::ceil(search_.v_begin); v <= search_.v_end; v += step_ * every) {
      bool skip = false;
      for (const auto& [lo, hi] : search_.excluded_rows) skip |= (v >= lo && v <= hi);
      if (skip) continue;
      const Eigen::Vector2d pd = predicted(v);
      const int row = static_cast<int>(std::lround(pd.y()));
      if (row < 0 || row >= plane_.rows || row == last_row) continue;
      last_row = row;
      ++out.rows_searched;
      const int c = static_cast<int>(std::lround(pd.x()));
      if (c - half_ < 0 || c + half_ >= plane_.cols) out.touches_border = true;
      RowPoint point;
      const bool found = ro.method == EdgeMethod::canny ? canny_row_point(canny_map_, canny_roi_, row, c, ro, &point)
                                                        : reader.read(row, pd.x(), &point);
      if (!found) continue;
      const Eigen::Vector2d pu = camera_.undistorted_pixel({point.u, static_cast<double>(row)});
      out.pts.push_back({pu.y(), pu.x()});
      out.contrasts.push_back(point.contrast);
      out.impure.push_back(point.impure_pixels);
    }
  }

  /// The model method's score of blur level `level` on this edge: the log of the median
  /// residual variance of its fits on about 12 of the rows (the median: a row crossing a
  /// tag or an occluder does not choose the PSF); NaN where the edge has no row to read.
  double model_score(int level) const {
    std::vector<double> fits;
    Pass ignored;
    read(options_, level, nullptr, model_every_, &fits, ignored);
    if (fits.empty()) return std::numeric_limits<double>::quiet_NaN();
    return std::log(upper_median(std::move(fits)));
  }

 private:
  Eigen::Vector2d predicted(double v) const {
    return camera_.distorted_pixel({search_.u0 + search_.slope * (v - search_.v_ref), v});
  }

  const cv::Mat& plane_;
  const CameraModel& camera_;
  const EdgeSearch& search_;
  EdgeOptions options_;
  const PlaneValues value_;
  int half_ = 0, target_side_ = 1;
  double step_ = 1;
  double model_every_ = 1;  ///< model_score reads every this-many-th row: about 12 of them
  cv::Rect canny_roi_;
  cv::Mat canny_map_;
};

/// The blur level that `edges` together fit best: the sum of their scores (EdgeRows::
/// model_score), over the edges that have rows. Each edge's noise and contrast are its
/// own, and a sum of logs weighs each edge's preference alike whatever its scale (the
/// likelihood of Gaussian residuals, each edge's variance its own).
int shared_model_blur(const EdgeOptions& o, const std::vector<const EdgeRows*>& edges) {
  return choose_model_blur(o, [&](int level) {
    double total = 0;
    int scored = 0;
    for (const EdgeRows* e : edges) {
      const double s = e->model_score(level);
      if (!std::isnan(s)) total += s, ++scored;
    }
    return scored > 0 ? total : std::numeric_limits<double>::infinity();
  });
}

}  // namespace

int choose_shared_psf(const cv::Mat& plane, const CameraModel& camera, const std::vector<EdgeSearch>& searches,
                      const EdgeOptions& o) {
  if (o.method != EdgeMethod::model || o.model_blur_sigma_px >= 0 || searches.empty()) return -1;
  CV_Assert(plane.type() == CV_8UC1 || plane.type() == CV_32FC1);
  std::vector<EdgeRows> rows;
  rows.reserve(searches.size());
  for (const EdgeSearch& s : searches) rows.emplace_back(plane, camera, s, o);
  std::vector<const EdgeRows*> edges;
  for (const EdgeRows& r : rows) edges.push_back(&r);
  return shared_model_blur(o, edges);
}

EdgeLine find_edge(const cv::Mat& gray, const CameraModel& camera, const EdgeSearch& search, const EdgeOptions& o) {
  CV_Assert(gray.type() == CV_8UC1 || (gray.type() == CV_32FC1 && o.method != EdgeMethod::canny));
  const EdgeRows rows(gray, camera, search, o);
  EdgeLine line;
  int model_blur = 0;
  if (o.method == EdgeMethod::model) model_blur = o.model_psf >= 0 ? o.model_psf : shared_model_blur(o, {&rows});
  EdgeRows::Pass pass;
  BlurProfile blur;
  const bool pooled_window = o.method == EdgeMethod::area && o.fixed_window_half_width <= 0 && !search.rim.active();
  rows.read(rows.options(), model_blur, pooled_window ? &blur : nullptr, 1, nullptr, pass);
  if (pooled_window && !pass.contrasts.empty()) {
    auto read_again = [&](const EdgeOptions& ro) { rows.read(ro, model_blur, nullptr, 1, nullptr, pass); };
    reread_with_pooled_window(rows.options(), blur, pass.contrasts, read_again, line);
  }
  line.rows_searched = pass.rows_searched;
  line.touches_border = pass.touches_border;
  fit_edge_line(search, o, rows.options().noise_sigma, pass.pts, pass.contrasts, pass.impure, line);
  return line;
}

}  // namespace enclose::perception
