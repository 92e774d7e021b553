#pragma once
/// @file
/// Draws a Scene into a camera image (8-bit BGR, OpenCV's layout, top row first).
///
/// Projection: a camera-frame point (X, Y, Z) lands at u = fx X/Z + cx, v = fy Y/Z + cy
/// exactly as cv::projectPoints puts it (before distortion). GL pixel centres sit at half
/// integers, so the GL projection uses cx + 1/2, cy + 1/2, and image row v is GL row v.
///
/// Anti-aliasing (see render/README.md for what each costs and does to edges):
///  - analytic: cylinders (target and robots) are ray cast per pixel and their side
///    silhouettes get the exact area of the pixel square on the inside of the analytic
///    tangent line (box-filter coverage), so an edge's coverage profile sums to its true
///    position; rims near the top and bottom get 4x4 supersampling. Polygons (boxes,
///    ground) are not anti-aliased.
///  - msaa4: analytic, plus llvmpipe's 4x MSAA for polygon edges.
///  - none: every pixel takes the colour at its centre (a hard step; edges quantised to
///    whole pixels). For tests and comparisons.
/// Distortion: the undistorted image is rendered (larger, to cover the distorted view)
/// and warped with bilinear interpolation through the exact inverse of plumb_bob.

#include <memory>
#include <vector>
#include <opencv2/core.hpp>

#include "enclose/render/gl_context.hpp"
#include "enclose/render/renderer_options.hpp"
#include "enclose/render/scene.hpp"

namespace enclose::render {

/// Owns one GL context and its resources; renders cameras one after another (one
/// context is as fast as several on llvmpipe: they share its worker threads).
/// Not thread-safe; use one Renderer per thread.
class Renderer {
 public:
  explicit Renderer(RendererOptions options = {});
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// Validates the scene (validate()), draws it and returns the camera image (CV_8UC3).
  cv::Mat render(const Scene& scene);
  /// Region-of-interest readout: draws only the pixels inside `regions` (image
  /// rectangles, clipped to it; they may overlap) and leaves the rest black. Inside
  /// them the pixels are those of render(scene), byte for byte. An empty list, a
  /// camera with distortion (whose warp mixes pixels across the regions' borders) or
  /// msaa4 renders the whole image.
  cv::Mat render(const Scene& scene, const std::vector<cv::Rect>& regions);
  /// As render(scene, regions), as 8-bit grey (CV_8UC1): the same pixels as
  /// cv::cvtColor(render(...), COLOR_BGR2GRAY), one conversion cheaper.
  cv::Mat render_gray(const Scene& scene, const std::vector<cv::Rect>& regions = {});

  const RendererOptions& options() const;
  /// GL_RENDERER and GL_VERSION of the context, for reports.
  std::string description() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace enclose::render
