#include "render_target.hpp"
#include "enclose/perception/angles.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <stdexcept>

namespace enclose::render {

RenderTarget RenderTarget::for_camera(const Camera& camera) {
  RenderTarget rt;
  rt.K = camera.model.intrinsics;
  rt.near_m = camera.near_m;
  rt.far_m = camera.far_m;
  rt.distorted = camera.model.distortion.any();
  if (!rt.distorted) return rt;
  const perception::Intrinsics& K = camera.model.intrinsics;
  // The undistorted positions of the camera image's border (one sample per pixel) bound
  // the region the warp reads; plumb_bob within its valid range maps borders to borders.
  double u_min = 0, u_max = K.width - 1.0, v_min = 0, v_max = K.height - 1.0;
  auto visit = [&](double u, double v) {
    const Eigen::Vector2d xd((u - K.cx) / K.fx, (v - K.cy) / K.fy);
    const Eigen::Vector2d xu = camera.model.undistort(xd);
    if ((camera.model.distort(xu) - xd).norm() * K.fx > 1e-6 || !xu.allFinite())
      throw std::invalid_argument(
          "camera.distortion: " + std::string(perception::to_string(camera.model.distortion.model)) +
          " is not invertible at pixel (" + std::to_string(u) + ", " + std::to_string(v) +
          "): the coefficients fold the image");
    u_min = std::min(u_min, K.fx * xu.x() + K.cx);
    u_max = std::max(u_max, K.fx * xu.x() + K.cx);
    v_min = std::min(v_min, K.fy * xu.y() + K.cy);
    v_max = std::max(v_max, K.fy * xu.y() + K.cy);
  };
  for (int u = 0; u < K.width; ++u) visit(u, 0), visit(u, K.height - 1);
  for (int v = 0; v < K.height; ++v) visit(0, v), visit(K.width - 1, v);
  const int left = static_cast<int>(std::ceil(-u_min)) + 2,
            right = static_cast<int>(std::ceil(u_max - (K.width - 1))) + 2;
  const int top = static_cast<int>(std::ceil(-v_min)) + 2,
            bottom = static_cast<int>(std::ceil(v_max - (K.height - 1))) + 2;
  if (left + right > 2 * K.width || top + bottom > 2 * K.height)
    throw std::invalid_argument(
        "camera.distortion: the undistorted view is over three times the image size; "
        "the coefficients are implausible for this image");
  rt.offset_u = left;
  rt.offset_v = top;
  rt.K.width = K.width + left + right;
  rt.K.height = K.height + top + bottom;
  rt.K.cx = K.cx + left;
  rt.K.cy = K.cy + top;
  return rt;
}

Eigen::Matrix4d RenderTarget::clip_from_camera() const {
  Eigen::Matrix4d P = Eigen::Matrix4d::Zero();
  P(0, 0) = 2 * K.fx / K.width;
  P(0, 2) = 2 * (K.cx + 0.5) / K.width - 1;
  P(1, 1) = 2 * K.fy / K.height;
  P(1, 2) = 2 * (K.cy + 0.5) / K.height - 1;
  P(2, 2) = depth_a();
  P(2, 3) = depth_b();
  P(3, 2) = 1;
  return P;
}

bool RenderTarget::circle_bounds(const Eigen::Vector2d& center, double radius, double z, const Eigen::Isometry3d& T_CW,
                                 std::array<double, 4>& bounds) const {
  constexpr int kSides = 64;
  // The circumscribed polygon holds the circle, so its image holds the circle's.
  const double r = radius / std::cos(M_PI / kSides);
  bounds = {1e300, 1e300, -1e300, -1e300};
  for (int i = 0; i < kSides; ++i) {
    const double a = 2 * M_PI * i / kSides;
    const Eigen::Vector3d p = T_CW * Eigen::Vector3d(center.x() + r * std::cos(a), center.y() + r * std::sin(a), z);
    if (p.z() < near_m) return false;
    const double u = K.fx * p.x() / p.z() + K.cx + 0.5, v = K.fy * p.y() / p.z() + K.cy + 0.5;
    bounds = {std::min(bounds[0], u), std::min(bounds[1], v), std::max(bounds[2], u), std::max(bounds[3], v)};
  }
  return true;
}

std::array<double, 4> RenderTarget::proxy_rectangle(const Cylinder& c, const Eigen::Isometry3d& T_CW) const {
  std::array<double, 4> bottom, top;
  if (!circle_bounds(c.center_W, c.radius, 0.0, T_CW, bottom) ||
      !circle_bounds(c.center_W, c.radius, c.height, T_CW, top))
    return {0, 0, static_cast<double>(K.width), static_cast<double>(K.height)};
  const double margin = 2.0;  // the anti-aliased fringe
  return {std::max(0.0, std::floor(std::min(bottom[0], top[0]) - margin)),
          std::max(0.0, std::floor(std::min(bottom[1], top[1]) - margin)),
          std::min<double>(K.width, std::ceil(std::max(bottom[2], top[2]) + margin)),
          std::min<double>(K.height, std::ceil(std::max(bottom[3], top[3]) + margin))};
}

namespace {

constexpr int kTile = 8;  // px; small enough that a rim's tiles hold few pixels far from it
// The shader supersamples pixels within 1.5 px of a rim; the extra pixel covers the
// sampled polyline's sagitta and the shader's own estimate of the distance.
constexpr double kRimReach = 2.5;
// A tag's cells blend over one pixel's footprint, and fringe pixels up to 0.7 px beyond a
// silhouette line take the colour of the generator: 2.5 px holds both.
constexpr double kTagReach = 2.5;

/// Per-tile flags over a proxy rectangle, marked by window-coordinate boxes.
class TileGrid {
 public:
  // Tiles sit on the window's 8-pixel grid, so that they are whole blocks of llvmpipe's
  // rasteriser (4 x 4) and no block is shaded twice along region borders.
  explicit TileGrid(const std::array<double, 4>& proxy)
      : x0_(static_cast<int>(proxy[0]) / kTile * kTile),
        y0_(static_cast<int>(proxy[1]) / kTile * kTile),
        x1_(static_cast<int>(proxy[2])),
        y1_(static_cast<int>(proxy[3])),
        clip_x0_(static_cast<int>(proxy[0])),
        clip_y0_(static_cast<int>(proxy[1])),
        cols_((x1_ - x0_ + kTile - 1) / kTile),
        rows_((y1_ - y0_ + kTile - 1) / kTile),
        rims_(static_cast<std::size_t>(cols_ * rows_), 0),
        tags_(rims_) {}

  enum Flag { rims, tags };
  /// Marks every tile that meets the box [u0, u1] x [v0, v1] (window coordinates).
  void mark(Flag flag, double u0, double v0, double u1, double v1) {
    auto& f = flag == rims ? rims_ : tags_;
    const int c0 = std::max(0, static_cast<int>(std::floor((u0 - x0_) / kTile)));
    const int c1 = std::min(cols_ - 1, static_cast<int>(std::floor((u1 - x0_) / kTile)));
    const int r0 = std::max(0, static_cast<int>(std::floor((v0 - y0_) / kTile)));
    const int r1 = std::min(rows_ - 1, static_cast<int>(std::floor((v1 - y0_) / kTile)));
    for (int r = r0; r <= r1; ++r)
      for (int c = c0; c <= c1; ++c) f[static_cast<std::size_t>(r) * cols_ + c] = 1;
  }
  bool has(Flag flag, int col, int row) const {
    return (flag == rims ? rims_ : tags_)[static_cast<std::size_t>(row) * cols_ + col] != 0;
  }
  int cols() const { return cols_; }
  int rows() const { return rows_; }
  /// Window x of the left edge of tile column `col` (col == cols(): the right end), and
  /// y of the top edge of tile row `row`, clipped to the proxy rectangle.
  int edge_x(int col) const { return col < cols_ ? std::max(clip_x0_, x0_ + col * kTile) : x1_; }
  int edge_y(int row) const { return row < rows_ ? std::max(clip_y0_, y0_ + row * kTile) : y1_; }
  /// Window-coordinate bounds of a tile, clipped to the proxy rectangle.
  std::array<int, 4> tile(int col, int row) const {
    return {edge_x(col), edge_y(row), edge_x(col + 1), edge_y(row + 1)};
  }

 private:
  int x0_, y0_, x1_, y1_, clip_x0_, clip_y0_, cols_, rows_;
  std::vector<unsigned char> rims_, tags_;
};

/// What the shader's probe finds for the pixel centre (u, v) in OpenCV pixels, in
/// double precision (used only far from rims, where float and double agree).
enum class Probe { side, cap, inside_strip, outside_strip, behind };

struct ProbeResult {
  Probe kind;
  double z;  ///< height of the hit, or where the ray passes the axis
};

ProbeResult probe(const perception::Intrinsics& K, const Eigen::Matrix3d& R_WC, const Eigen::Vector3d& eye_rel,
                  const Cylinder& c, double u, double v) {
  const Eigen::Vector3d d = R_WC * Eigen::Vector3d((u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0);
  const double a = d.head<2>().squaredNorm(), b = eye_rel.head<2>().dot(d.head<2>());
  const double disc = b * b - a * (eye_rel.head<2>().squaredNorm() - c.radius * c.radius);
  if (a <= 0.0) return {Probe::behind, 0.0};
  const double t = disc < 0.0 ? -b / a : (-b - std::sqrt(disc)) / a;
  const double z = eye_rel.z() + t * d.z();
  if (t <= 0.0) return {Probe::behind, z};
  if (disc < 0.0) return {Probe::outside_strip, z};
  if (z >= 0.0 && z <= c.height) return {Probe::side, z};
  if (eye_rel.z() > c.height && d.z() < 0.0) {
    const double tc = (c.height - eye_rel.z()) / d.z();
    if ((eye_rel.head<2>() + tc * d.head<2>()).squaredNorm() <= c.radius * c.radius) return {Probe::cap, c.height};
  }
  return {Probe::inside_strip, z};
}

/// The shader's test of whether a pixel lies within the solid's vertical extent.
bool vertically_inside(const ProbeResult& p, const Cylinder& c) {
  return p.kind == Probe::side || p.kind == Probe::cap ||
         (p.kind == Probe::outside_strip && p.z >= 0.0 && p.z <= c.height);
}

/// Marks the box around each tag's front part, sampled along its azimuth and height;
/// false where a sample falls behind the camera (then nothing can be left out).
template <class Window>
bool mark_tags(const Cylinder& c, double psi, double visible, Window&& window, TileGrid& grid) {
  const int count = static_cast<int>(c.tags.ids.size());
  if (count > 0) {
    const double total = c.tags.size * kTagCells / kTagBlackCells;
    const double half_azimuth = 0.5 * total / c.radius;
    const double z0 = std::clamp(c.tags.center_height - 0.5 * total, 0.0, c.height);
    const double z1 = std::clamp(c.tags.center_height + 0.5 * total, 0.0, c.height);
    for (int k = 0; k < count; ++k) {
      const double centre = c.tags.phase + 2 * M_PI * k / count;
      std::array<double, 4> box{1e300, 1e300, -1e300, -1e300};
      constexpr int kSamples = 16;
      for (int i = 0; i <= kSamples; ++i) {
        const double a = centre - half_azimuth + 2 * half_azimuth * i / kSamples;
        // Only the front arc (and a little past its ends, where fringe pixels look).
        if (std::abs(perception::wrap_pi(a - psi)) > visible + 0.1) continue;
        for (double z : {z0, 0.5 * (z0 + z1), z1}) {
          Eigen::Vector2d w;
          if (!window(a, z, w)) return false;
          box = {std::min(box[0], w.x()), std::min(box[1], w.y()), std::max(box[2], w.x()), std::max(box[3], w.y())};
        }
      }
      if (box[0] <= box[2])
        grid.mark(TileGrid::tags, box[0] - kTagReach, box[1] - kTagReach, box[2] + kTagReach, box[3] + kTagReach);
    }
  }
  return true;
}

/// Runs of equal tiles along each tile row, then runs spanning the same columns in
/// consecutive rows merged into one rectangle (fewer, larger triangles to rasterise).
/// `classify(col, row, rims, tags)` gives a tile's region, or none for an empty tile.
template <class Classify>
std::vector<ShaderRegion> merge_tiles(const TileGrid& grid, Classify&& classify) {
  std::vector<ShaderRegion> regions, previous_row;
  for (int row = 0; row < grid.rows(); ++row) {
    std::vector<ShaderRegion> runs;
    bool open = false;  // whether runs.back() ends at this tile's left edge
    for (int col = 0; col < grid.cols(); ++col) {
      const auto r = classify(col, row, grid.has(TileGrid::rims, col, row), grid.has(TileGrid::tags, col, row));
      if (!r) {
        open = false;
      } else if (open && runs.back().variant() == r->variant()) {
        runs.back().x1 = r->x1;
      } else {
        runs.push_back(*r);
        open = true;
      }
    }
    std::vector<ShaderRegion> current;
    for (ShaderRegion& run : runs) {
      auto above = std::find_if(previous_row.begin(), previous_row.end(), [&](const ShaderRegion& p) {
        return p.x0 == run.x0 && p.x1 == run.x1 && p.y1 == run.y0 && p.variant() == run.variant();
      });
      if (above != previous_row.end()) {
        run.y0 = above->y0;
        above->y1 = above->y0;  // taken over by the run: leave it out below
      }
      current.push_back(run);
    }
    for (const ShaderRegion& p : previous_row)
      if (p.y1 > p.y0) regions.push_back(p);
    previous_row = std::move(current);
  }
  regions.insert(regions.end(), previous_row.begin(), previous_row.end());
  return regions;
}

}  // namespace

std::vector<ShaderRegion> shader_regions(const RenderTarget& rt, const Cylinder& c, const Eigen::Isometry3d& T_CW,
                                         const std::array<double, 4>& proxy, const Eigen::Vector3d& line_left,
                                         const Eigen::Vector3d& line_right) {
  const int px0 = static_cast<int>(proxy[0]), py0 = static_cast<int>(proxy[1]);
  const int px1 = static_cast<int>(proxy[2]), py1 = static_cast<int>(proxy[3]);
  std::vector<ShaderRegion> whole{ShaderRegion::full_shader(px0, py0, px1, py1, c)};  // returned by value
  const Eigen::Isometry3d T_WC = T_CW.inverse();
  const Eigen::Vector3d eye = T_WC.translation();
  const Eigen::Vector2d to_eye = eye.head<2>() - c.center_W;
  if (to_eye.norm() <= c.radius) return whole;
  const double psi = std::atan2(to_eye.y(), to_eye.x());       // azimuth of the eye
  const double visible = std::acos(c.radius / to_eye.norm());  // half the front arc
  auto window = [&](double azimuth, double z, Eigen::Vector2d& w) {
    const Eigen::Vector3d q = T_CW * Eigen::Vector3d(c.center_W.x() + c.radius * std::cos(azimuth),
                                                     c.center_W.y() + c.radius * std::sin(azimuth), z);
    if (q.z() < rt.near_m) return false;
    w = {rt.K.fx * q.x() / q.z() + rt.K.cx + 0.5, rt.K.fy * q.y() / q.z() + rt.K.cy + 0.5};
    return true;
  };
  TileGrid grid(proxy);
  // Rims: the front arcs where the side meets the ground and the top; seen from above
  // the top, the whole top circle (it outlines the cap against what is behind).
  auto rim = [&](double z, double from, double to, int samples) {
    Eigen::Vector2d prev, w;
    for (int i = 0; i <= samples; ++i) {
      if (!window(from + (to - from) * i / samples, z, w)) return false;
      if (i > 0)
        grid.mark(TileGrid::rims, std::min(prev.x(), w.x()) - kRimReach, std::min(prev.y(), w.y()) - kRimReach,
                  std::max(prev.x(), w.x()) + kRimReach, std::max(prev.y(), w.y()) + kRimReach);
      prev = w;
    }
    return true;
  };
  const bool cap_seen = eye.z() > c.height;
  if (!rim(0.0, psi - visible, psi + visible, 64) ||
      !(cap_seen ? rim(c.height, psi - M_PI, psi + M_PI, 128) : rim(c.height, psi - visible, psi + visible, 64)))
    return whole;
  // Tags: the box around each tag's front part.
  if (!mark_tags(c, psi, visible, window, grid)) return whole;
  // A tile is empty when every pixel lies beyond one silhouette line (zero coverage), or
  // when no rim passes through it and it lies above or below the solid.
  const Eigen::Matrix3d R_WC = T_WC.linear();
  const Eigen::Vector3d eye_rel = eye - Eigen::Vector3d(c.center_W.x(), c.center_W.y(), 0.0);
  // The least and most of a line's value over the tile's pixel centres, against
  // box_coverage's reach h2: below -h2 no coverage, above +h2 full coverage.
  auto line_range = [](const Eigen::Vector3d& line, const std::array<int, 4>& t) {
    std::array<double, 2> range{1e300, -1e300};
    for (int u : {t[0], t[2] - 1})
      for (int v : {t[1], t[3] - 1}) {
        const double s = line.x() * u + line.y() * v + line.z();
        range = {std::min(range[0], s), std::max(range[1], s)};
      }
    return range;
  };
  // The probe at the tiles' corners (window coordinates, OpenCV u = x - 1/2), each
  // computed once for the up to four tiles that share it: bit 0 vertically inside,
  // bit 1 a side hit.
  std::vector<signed char> corner_probe(static_cast<std::size_t>((grid.cols() + 1) * (grid.rows() + 1)), -1);
  auto corner = [&](int col, int row) {
    signed char& cached = corner_probe[static_cast<std::size_t>(row) * (grid.cols() + 1) + col];
    if (cached < 0) {
      const ProbeResult p = probe(rt.K, R_WC, eye_rel, c, grid.edge_x(col) - 0.5, grid.edge_y(row) - 0.5);
      cached = static_cast<signed char>((vertically_inside(p, c) ? 1 : 0) | (p.kind == Probe::side ? 2 : 0));
    }
    return cached;
  };
  auto classify = [&](int col, int row, bool rims, bool tags) {
    const std::array<int, 4> t = grid.tile(col, row);
    ShaderRegion r{t[0], t[1], t[2], t[3], rims, tags, false};
    bool full = true;
    for (const Eigen::Vector3d* line : {&line_left, &line_right}) {
      const double h2 = 0.5 * (std::abs(line->x()) + std::abs(line->y())) + 1e-3;
      const auto range = line_range(*line, t);
      if (range[1] < -h2) return std::optional<ShaderRegion>{};
      full = full && range[0] > h2 + (c.gloss > 0 ? kCoatReachPx : 0.0);
    }
    if (rims) return std::optional<ShaderRegion>{r};
    // No rim within reach of the tile: the probe's answer is the same over it, corners
    // included (they are half a pixel outside its pixel centres).
    bool any_inside = false, all_side = true;
    for (const auto& [i, j] : {std::pair<int, int>{col, row}, {col + 1, row}, {col, row + 1}, {col + 1, row + 1}}) {
      const signed char p = corner(i, j);
      any_inside = any_inside || (p & 1);
      all_side = all_side && (p & 2);
    }
    if (!any_inside) return std::optional<ShaderRegion>{};
    r.interior = full && all_side;
    return std::optional<ShaderRegion>{r};
  };
  return merge_tiles(grid, classify);
}

}  // namespace enclose::render
