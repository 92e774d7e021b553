#pragma once
/// @file
/// What a renderer is asked for (backend, anti-aliasing, tiling, threads), apart from the
/// renderer itself: scenario and spec loaders read and write these settings without
/// linking OpenGL (render/README.md: enclose_render_scene vs enclose_render).

#include <string>

namespace enclose::render {

enum class Backend { osmesa, egl };

const char* backend_name(Backend b);
/// "osmesa" or "egl"; throws std::invalid_argument naming the value otherwise.
Backend parse_backend(const std::string& name);

enum class Antialiasing { none, analytic, msaa4 };
const char* antialiasing_name(Antialiasing a);
/// "none", "analytic" or "msaa4"; throws std::invalid_argument otherwise.
Antialiasing parse_antialiasing(const std::string& name);

struct RendererOptions {
  Backend backend = Backend::osmesa;
  Antialiasing antialiasing = Antialiasing::analytic;
  /// Run the cylinder shader's supersampling and tag parts only in the 8 x 8 tiles that
  /// need them, and its cheap interior path inside the silhouette (the same image, byte
  /// for byte; render/README.md gives the cost). false: the full
  /// shader on every pixel of each cylinder's bounding rectangle, the reference the
  /// tiling is tested against.
  bool shader_regions = true;
  /// llvmpipe's rasterizer threads (LP_NUM_THREADS), set for the process unless the
  /// environment already sets it. Mesa reads it once, when the process's first context
  /// is created, so it only takes effect there. -1: Mesa's default (one per core); 0:
  /// draw on the calling thread (no hand-over to worker threads: faster for small
  /// regions while another thread uses the other core). The pixels are the same.
  int rasterizer_threads = -1;
};

}  // namespace enclose::render
