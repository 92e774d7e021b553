#pragma once
// GLSL sources of the two programs the renderer draws with.
namespace enclose::render::shaders {

/// The cylinders' shadows (sun_hidden), prepended to both fragment sources after their
/// #version line.
extern const char* const kSunShadow;

/// Ground and boxes: Lambertian polygons in world coordinates (the fragment source has
/// no #version line).
extern const char* const kSurfaceVertex;
extern const char* const kSurfaceFragment;

/// Cylinders (target and robots): screen-space rectangles whose fragments ray cast the
/// solid and compute the pixel's coverage analytically. The fragment source has no
/// #version line: prepend it with RIMS (supersample near the rims), TAGS (draw the tag
/// texture) and INTERIOR (only side hits fully inside the silhouette: no coverage, rim
/// or cap logic) and SHADOWS (the other cylinders' shadows) defined to 0 or 1, and
/// COAT_REACH_PX (kCoatReachPx). llvmpipe runs
/// both sides of every branch, so code a pixel does not need is compiled out and each
/// 8 x 8 tile gets the cheapest variant (shader_regions in render_target.hpp).
extern const char* const kCylinderVertex;
extern const char* const kCylinderFragment;

}  // namespace enclose::render::shaders
