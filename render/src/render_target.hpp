#pragma once
// The undistorted image the GL pipeline draws (larger than the camera image when the
// camera has distortion, so that the warp has every pixel it needs) and its projection;
// distortion_warp.hpp warps it to the distorted camera image.
#include <array>
#include <vector>

#include "enclose/render/scene.hpp"

namespace enclose::render {

struct RenderTarget {
  perception::Intrinsics K;        ///< pinhole intrinsics of the drawn image
  int offset_u = 0, offset_v = 0;  ///< where the camera image's principal point moved
  bool distorted = false;
  double near_m = 0.02, far_m = 300.0;

  static RenderTarget for_camera(const Camera& camera);

  /// Camera (OpenCV optical frame) to GL clip coordinates; window x = u + 1/2, y = v + 1/2.
  Eigen::Matrix4d clip_from_camera() const;
  /// NDC depth = depth_a() + depth_b() / Z.
  double depth_a() const { return (far_m + near_m) / (far_m - near_m); }
  double depth_b() const { return -2.0 * far_m * near_m / (far_m - near_m); }
  /// Window-coordinate rectangle {x0, y0, x1, y1} that holds the cylinder's image (with
  /// a 2 px margin for its fringe), clipped to the target; empty when out of view.
  std::array<double, 4> proxy_rectangle(const Cylinder& c, const Eigen::Isometry3d& T_CW) const;
  /// Window-coordinate bounds {x0, y0, x1, y1} of the horizontal circle (center, radius)
  /// at height z; false when part of it is behind the near plane.
  bool circle_bounds(const Eigen::Vector2d& center, double radius, double z, const Eigen::Isometry3d& T_CW,
                     std::array<double, 4>& bounds) const;
};

/// A rectangle of window pixels [x0, x1) x [y0, y1) of a cylinder's proxy rectangle and
/// the shader work its pixels need (see shaders.hpp for the variants).
struct ShaderRegion {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  bool rims = false;  ///< a visible rim (or the top cap's outline) passes near: supersampled
  bool tags = false;  ///< a tag's image (or its fringe) reaches into it
  /// No rim near, and every pixel a side hit fully inside both silhouette lines: drawn
  /// opaque by the cheap variants (no coverage, no rim or cap logic).
  bool interior = false;
  /// Index of the shader variant: (interior ? 4 : rims * 2) + tags.
  std::size_t variant() const {
    return (interior ? 4 : static_cast<std::size_t>(rims) * 2) + static_cast<std::size_t>(tags);
  }
  static constexpr std::size_t kVariants = 6;
  /// The flags of variant `v` (the inverse of variant()), on an empty rectangle.
  static ShaderRegion of_variant(std::size_t v) {
    ShaderRegion r;
    r.interior = v >= 4;
    r.rims = !r.interior && v >= 2;
    r.tags = v % 2 == 1;
    return r;
  }
  /// Every variant's work: the full shader (the reference, and the fallback).
  static ShaderRegion full_shader(int x0, int y0, int x1, int y1, const Cylinder& c) {
    return {x0, y0, x1, y1, true, !c.tags.ids.empty(), false};
  }
};

/// A coated cylinder's pixels this close to a silhouette line [px] (inside) average the
/// coat's radiance over 4 x 4 samples: the Fresnel term changes too fast there for one
/// sample to stand for the pixel. Such pixels are never in an interior tile.
constexpr double kCoatReachPx = 3.0;

/// Splits a cylinder's proxy rectangle (or any window inside it) into 8 x 8 pixel tiles
/// (on the window's 8-pixel grid) so that the expensive
/// shader variants run only where rims or tags are. Tiles that no pixel of the cylinder
/// reaches (beyond a silhouette line, or above or below the solid with no rim near) are
/// dropped; runs of equal tiles along a tile row are merged, then equal runs in
/// consecutive rows. `line_left` / `line_right`:
/// the silhouette lines in pixels, positive inside (as the shader gets them). When a rim
/// or tag crosses the near plane the whole rectangle is one region with every variant.
std::vector<ShaderRegion> shader_regions(const RenderTarget& rt, const Cylinder& c, const Eigen::Isometry3d& T_CW,
                                         const std::array<double, 4>& proxy, const Eigen::Vector3d& line_left,
                                         const Eigen::Vector3d& line_right);

}  // namespace enclose::render
