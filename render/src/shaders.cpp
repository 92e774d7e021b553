#include "shaders.hpp"

namespace enclose::render::shaders {

const char* const kSurfaceVertex = R"(#version 330 core
layout(location = 0) in vec3 a_position_W;
layout(location = 1) in vec3 a_normal_W;
uniform mat4 u_clip_from_world;
uniform vec3 u_sun;              // unit, towards the sun
uniform float u_sun_strength;
uniform float u_ambient;
uniform float u_tile;            // [m]
out vec2 v_ground_xy;            // in units of two tiles (one period of the checkerboard)
out vec2 v_world_xy;             // [m], for the shadows
flat out float v_shade;
void main() {
  v_ground_xy = a_position_W.xy * (0.5 / u_tile);
  v_world_xy = a_position_W.xy;
  v_shade = u_ambient + u_sun_strength * max(0.0, dot(a_normal_W, u_sun));
  gl_Position = u_clip_from_world * vec4(a_position_W, 1.0);
}
)";

// Shared by both fragment programs (prepended to each): the cylinders' shadows.
const char* const kSunShadow = R"(
uniform vec3 u_sun_dir;          // unit, towards the sun
uniform float u_penumbra;        // the sun's angular radius [rad]
uniform int u_shadow_count;
uniform vec4 u_casters[8];       // x, y, radius, height of each cylinder (kMaxShadowCasters)

// The fraction of the sun the vertical cylinders hide from world point p (the ground, or
// another cylinder's surface; the caster standing at `self` is skipped): the ray towards
// the sun passes a caster's axis at horizontal distance D after L metres, at height
// p.z + L tan(el); across the penumbra (L times the sun's angular radius) the cover ramps
// linearly.
float sun_hidden(vec3 p, vec2 self) {
  float hidden = 0.0;
  vec2 s = u_sun_dir.xy;
  float s_len = length(s);
  if (s_len < 1e-6 || u_sun_dir.z <= 0.0) return 0.0;
  vec2 d = s / s_len;
  float rise = u_sun_dir.z / s_len;  // height gained per metre along the ground
  for (int i = 0; i < u_shadow_count; ++i) {
    if (distance(u_casters[i].xy, self) < 1e-3) continue;
    vec2 c = u_casters[i].xy - p.xy;
    float along = dot(c, d);
    float across = abs(c.x * d.y - c.y * d.x);
    float r = u_casters[i].z;
    float L = max(along, 0.0);
    float w = max(L * u_penumbra, 1e-4);
    float side = clamp(0.5 + 0.5 * (r - across) / w, 0.0, 1.0);
    float top = clamp(0.5 + 0.5 * (u_casters[i].w - (p.z + L * rise)) / max(w * rise, 1e-4), 0.0, 1.0);
    float ahead = along > -r ? 1.0 : 0.0;
    hidden = max(hidden, side * top * ahead);
  }
  return hidden;
}
)";

// The ground's checkerboard is procedural and box-filtered over the pixel footprint
// (the integral of the square wave), so it is anti-aliased at every distance without
// a mipmapped texture (trilinear sampling over half the image costs ~1 ms on llvmpipe).
// It is half the cost of the ground: the scale is folded into the vertex stage and the
// two axes share one division.
const char* const kSurfaceFragment = R"(
in vec2 v_ground_xy;
in vec2 v_world_xy;
flat in float v_shade;
uniform int u_is_ground;
uniform vec3 u_color_a;
uniform vec3 u_color_b;
uniform vec3 u_color;
uniform float u_sun_direct;      // the sun's share of the ground's shade
out vec4 frag;

void main() {
  vec3 albedo = u_color;
  float shade = v_shade;
  if (u_is_ground == 1) {
    if (u_shadow_count > 0) shade -= u_sun_direct * sun_hidden(vec3(v_world_xy, 0.0), vec2(1e30));
    // Per axis, the mean of the square wave over the footprint [q - w/2, q + w/2] is
    // the difference of its integral (a triangle wave) at the ends, over w.
    vec2 q = v_ground_xy;
    vec2 w = fwidth(q) + 5e-5;
    vec2 d = abs(fract(q - 0.5 * w) - 0.5) - abs(fract(q + 0.5 * w) - 0.5);
    albedo = mix(u_color_a, u_color_b, 0.5 - 0.5 * (d.x * d.y) / (w.x * w.y));
  }
  frag = vec4(min(albedo * shade, vec3(1.0)), 1.0);
}
)";

const char* const kCylinderVertex = R"(#version 330 core
layout(location = 0) in vec2 a_window;   // window coordinates of the proxy rectangle
uniform vec2 u_viewport;
void main() {
  gl_Position = vec4(2.0 * a_window / u_viewport - 1.0, 0.0, 1.0);
}
)";

// Compiled in six variants (RIMS x TAGS, and INTERIOR x TAGS; see shaders.hpp). Coordinates are
// relative to the cylinder's base centre so that float precision is
// spent where the cylinder is. A pixel's ray is eye + t * R_WC (x, y, 1): t is the
// camera-frame depth Z of the point it reaches.
const char* const kCylinderFragment = R"(
uniform vec3 u_eye;          // camera centre relative to the base centre [m]
uniform mat3 u_R_WC;
uniform vec4 u_K;            // fx, fy, cx, cy of the render target (OpenCV pixels)
uniform vec2 u_depth;        // NDC z = A + B / Z
uniform float u_radius;
uniform float u_height;
uniform vec3 u_line_left;    // a u + b v + c, unit (a, b), > 0 inside the silhouette
uniform vec3 u_line_right;
uniform int u_antialias;     // 0: none, 1: analytic coverage
uniform vec3 u_side_color;
uniform vec3 u_top_color;
uniform vec3 u_sun;
uniform float u_sun_strength;
uniform float u_ambient;
uniform int u_tag_count;
uniform uvec4 u_tag_bits[32];  // per tag: its 10 x 10 cells, row-major, bit i of word i / 32
uniform float u_tag_phase;
uniform float u_tag_total;   // edge of a tag with its white border [m]
uniform float u_tag_z;
uniform float u_rim_trigger;  // approximate rim distance [px] below which to check exactly
uniform float u_gloss;        // a Fresnel coat (scene.hpp, Cylinder::gloss); 0: Lambertian
uniform float u_f0;
uniform vec3 u_env_up;        // radiance the coat reflects from above the horizon (the sky)
uniform vec3 u_env_down;      // and from below it where there is no ground
uniform int u_ground_seen;    // the coat reflects the ground's checkerboard (Ground::visible)
uniform vec3 u_ground_lit_a;  // its two colours as lit (shadows are not reflected)
uniform vec3 u_ground_lit_b;
uniform float u_ground_tile;  // [m]
uniform vec2 u_base_W;        // the cylinder's base centre in the world [m]
uniform float u_ground_reach; // how far the ground extends from the camera [m]
out vec4 frag;

const float kPi = 3.14159265358979;
const int kCells = 10;       // tag36h11 with its white border

// kind: 0 side hit, 1 top-cap hit, 2 in the silhouette strip but above or below the
// solid, 3 outside the strip (t, p: where the ray passes closest to the axis).
struct Probe { float t; vec3 p; int kind; };

vec3 ray_direction(vec2 px) {
  return u_R_WC * vec3((px.x - u_K.z) / u_K.x, (px.y - u_K.w) / u_K.y, 1.0);
}

// Written with selects, not branches: llvmpipe runs both sides of every branch anyway,
// and the masks it keeps for them cost more than the arithmetic.
Probe probe(vec2 px) {
  vec3 d = ray_direction(px);
  float a = dot(d.xy, d.xy);
  float b = dot(u_eye.xy, d.xy);
  float c = dot(u_eye.xy, u_eye.xy) - u_radius * u_radius;
  float disc = b * b - a * c;
  bool miss = disc < 0.0 || a <= 0.0;
  float inv_a = 1.0 / max(a, 1e-30);
  float t_side = (-b - sqrt(max(disc, 0.0))) * inv_a;
  float t_axis = a > 0.0 ? -b * inv_a : -1.0;
  Probe pr;
  pr.t = miss ? t_axis : t_side;
  pr.p = u_eye + pr.t * d;
  pr.kind = miss ? 3 : ((pr.p.z >= 0.0 && pr.p.z <= u_height) ? 0 : 2);
  float t_cap = (u_height - u_eye.z) / min(d.z, -1e-30);
  vec3 p_cap = u_eye + t_cap * d;
  bool cap = pr.kind == 2 && u_eye.z > u_height && d.z < 0.0 && dot(p_cap.xy, p_cap.xy) <= u_radius * u_radius;
  pr.t = cap ? t_cap : pr.t;
  pr.p = cap ? p_cap : pr.p;
  pr.kind = cap ? 1 : pr.kind;
  return pr;
}

// Inside the solid's vertical extent: a hit, or (outside the strip) passing the axis
// between the ground and the top. Used to supersample the rims.
float vertically_inside(vec2 px) {
  Probe pr = probe(px);
  if (pr.t <= 0.0) return 0.0;
  if (pr.kind <= 1) return 1.0;
  return (pr.kind == 3 && pr.p.z >= 0.0 && pr.p.z <= u_height) ? 1.0 : 0.0;
}

// Area of the unit pixel square centred s pixels inside a straight edge with unit
// normal n: the distribution function of n . (x, y) for x, y uniform on [-1/2, 1/2].
// Branch-free: the distribution function of the sum of two uniforms (half-widths
// hi / 2 and lo / 2) is a difference of four clamped parabolas. s is clamped to the
// edge's reach first (outside it the answer is 0 or 1), or the parabolas of a pixel
// far inside would cancel to noise in float; below lo = 4e-3 they cancel badly even
// there, and the linear ramp is within lo / 8 of the truth.
float box_coverage(float s, vec2 n) {
  float hi = max(abs(n.x), abs(n.y));
  float lo = min(abs(n.x), abs(n.y));
  float h1 = 0.5 * (hi - lo);
  float h2 = 0.5 * (hi + lo);
  float sc = clamp(s, -h2, h2);
  vec4 r = max(vec4(sc + h2, sc + h1, sc - h1, sc - h2), 0.0);
  float smooth_edge = 0.5 * (r.x * r.x - r.y * r.y - r.z * r.z + r.w * r.w) / max(hi * lo, 1e-30);
  float ramp = 0.5 + sc / hi;
  return clamp(lo < 4e-3 ? ramp : smooth_edge, 0.0, 1.0);
}

vec2 to_pixel(vec3 p_rel) {
  vec3 q = transpose(u_R_WC) * (p_rel - u_eye);
  return vec2(u_K.x * q.x / q.z + u_K.z, u_K.y * q.y / q.z + u_K.w);
}

// One cell of tag k's 10 x 10 bit pattern (1: white), clamped to the pattern.
float tag_cell(int k, ivec2 c) {
  c = clamp(c, ivec2(0), ivec2(kCells - 1));
  int index = c.y * kCells + c.x;
  return float((u_tag_bits[k][index >> 5] >> uint(index & 31)) & 1u);
}

// The tag reflectance seen at surface point p, or -1 outside every tag. The cells are
// blended bilinearly with the blend squeezed to the pixel's footprint (cells_per_px), so
// cell edges are crisp when a cell spans several pixels and average out when it spans
// less than one. The bit patterns are uniforms: a texture fetch anywhere in this shader
// costs llvmpipe ~0.5 ms per frame even where it is not executed.
float tag_texel(vec3 p, vec2 cells_per_px) {
  float step_angle = 2.0 * kPi / float(u_tag_count);
  float rel = atan(p.y, p.x) - u_tag_phase;
  float nearest = floor(rel / step_angle + 0.5);
  float local = rel - nearest * step_angle;
  local -= 2.0 * kPi * floor((local + kPi) / (2.0 * kPi));
  // GLSL leaves % undefined for negative operands (llvmpipe wraps as unsigned): use mod().
  int k = int(mod(nearest, float(u_tag_count)) + 0.5) % u_tag_count;
  vec2 uv = vec2(local * u_radius / u_tag_total + 0.5, (u_tag_z - p.z) / u_tag_total + 0.5);
  if (any(lessThan(uv, vec2(0.0))) || any(greaterThan(uv, vec2(1.0)))) return -1.0;
  vec2 cell = uv * float(kCells) - 0.5;
  vec2 base = floor(cell);
  vec2 f = clamp((cell - base - 0.5) / max(cells_per_px, vec2(1e-3)) + 0.5, 0.0, 1.0);
  ivec2 b = ivec2(base);
  return mix(mix(tag_cell(k, b), tag_cell(k, b + ivec2(1, 0)), f.x),
             mix(tag_cell(k, b + ivec2(0, 1)), tag_cell(k, b + ivec2(1, 1)), f.x), f.y);
}

// The side's reflectance at surface point p (normal `normal`) for the pixel px whose
// ray reaches depth t: its colour, or within a tag the tag's cells.
vec3 side_albedo(vec3 p, vec3 normal, vec2 px, float t) {
  vec3 albedo = u_side_color;
#if TAGS
  if (u_tag_count > 0 && abs(p.z - u_tag_z) < 0.5 * u_tag_total) {
    // Footprint of one pixel on the surface, in tag cells (foreshortened across).
    vec3 ray = normalize(ray_direction(px));
    float across = max(abs(dot(ray, normal)), 0.05);
    float cell_m = u_tag_total / float(kCells);
    float texel = tag_texel(p, vec2(t / (u_K.x * across * cell_m), t / (u_K.y * cell_m)));
    if (texel >= 0.0) albedo = vec3(mix(0.04, 0.90, texel));
  }
#endif
  return albedo;
}

// What a coat at surface point p (relative to the base centre) mirrors along r: the sky,
// or the ground's checkerboard where r meets it, box-filtered over the `spread` [rad]
// the reflected ray sweeps over the sample's footprint (a convex mirror spreads it).
vec3 environment(vec3 p, vec3 r, float spread) {
  if (r.z >= 0.0) return u_env_up;
  if (u_ground_seen == 0) return u_env_down;
  float reach = p.z / -r.z;
  vec2 hit = u_base_W + p.xy + reach * r.xy;
  if (length(hit - u_base_W - u_eye.xy) > u_ground_reach) return u_env_up;
  vec2 q = hit * (0.5 / u_ground_tile);
  // The footprint is stretched along the ray by 1 / sin(elevation); per axis, its mean
  // of the square wave (as the ground's own shader filters it).
  float w_m = reach * spread / max(-r.z, 0.02);
  vec2 w = vec2(w_m * 0.5 / u_ground_tile) + 5e-5;
  vec2 d = abs(fract(q - 0.5 * w) - 0.5) - abs(fract(q + 0.5 * w) - 0.5);
  return mix(u_ground_lit_a, u_ground_lit_b, 0.5 - 0.5 * (d.x * d.y) / (w.x * w.y));
}

// The Fresnel equations' reflectance of an unpolarised ray meeting a dielectric at
// incidence cos_i, the dielectric's index from its reflectance at normal incidence,
// f0 = ((n - 1) / (n + 1))^2 (perception's fresnel_reflectance, edge_search.hpp, is the
// same physics; neither takes its rim from the other).
float fresnel(float cos_i, float f0) {
  float root = sqrt(clamp(f0, 0.0, 0.99));
  float n = (1.0 + root) / (1.0 - root);
  float g = sqrt(n * n - 1.0 + cos_i * cos_i);
  float a = (g - cos_i) / (g + cos_i);
  float b = (cos_i * (g + cos_i) - 1.0) / (cos_i * (g - cos_i) + 1.0);
  return 0.5 * a * a * (1.0 + b * b);
}

// Radiance leaving a surface point p towards the camera along `ray`: Lambert, and with a
// coat its Fresnel-weighted reflection of the environment (the branch is on a uniform).
// `footprint_px`: the image width the value stands for (a sample's spacing).
vec3 shaded(vec3 albedo, vec3 normal, vec3 ray, vec3 p, float footprint_px) {
  float sun = u_sun_strength * max(0.0, dot(normal, u_sun));
#if SHADOWS
  if (u_shadow_count > 0 && sun > 0.0) sun *= 1.0 - sun_hidden(vec3(u_base_W + p.xy, p.z), u_base_W);
#endif
  vec3 c = albedo * (u_ambient + sun);
  if (u_gloss > 0.0) {
    vec3 v = normalize(ray);
    float cos_i = clamp(-dot(v, normal), 0.0, 1.0);
    float f = fresnel(cos_i, u_f0);
    vec3 r = reflect(v, normal);
    // Across a footprint of one pixel the surface point moves by depth / (fx cos i) and
    // the normal turns by that over the radius; the reflection turns twice as much.
    float depth = dot(p - u_eye, u_R_WC[2]);
    float spread = 2.0 * footprint_px * depth / (u_K.x * max(cos_i, 0.02) * u_radius);
    c = mix(c, environment(p, r, spread), u_gloss * f);
  }
  return c;
}

// The pixel: its radiance, the coverage as alpha, and the depth of the point its ray
// reaches (camera-frame depth t).
void write_colour(vec3 colour, float coverage, float t) {
  frag = vec4(min(colour, vec3(1.0)), coverage);
  gl_FragDepth = 0.5 * (u_depth.x + u_depth.y / t) + 0.5;
}

void write_pixel(vec3 albedo, vec3 normal, vec2 px, float coverage, float t) {
  vec3 ray = ray_direction(px);
  write_colour(shaded(albedo, normal, ray, u_eye + t * ray, 1.0), coverage, t);
}

#if INTERIOR
// Every pixel of the region hits the side, fully inside both silhouette lines, with no
// rim near (shader_regions checked it): the hit, its colour, shade and depth, opaque.
// The same arithmetic as the general path below, so the pixels come out the same.
void main() {
  vec2 px = gl_FragCoord.xy - 0.5;
  vec3 d = ray_direction(px);
  float a = dot(d.xy, d.xy);
  float b = dot(u_eye.xy, d.xy);
  float c = dot(u_eye.xy, u_eye.xy) - u_radius * u_radius;
  float t = (-b - sqrt(max(b * b - a * c, 0.0))) * (1.0 / max(a, 1e-30));
  vec3 hit = u_eye + t * d;
  vec2 radial = normalize(hit.xy);
  vec3 normal = vec3(radial, 0.0);
  write_pixel(side_albedo(vec3(radial * u_radius, clamp(hit.z, 0.0, u_height)), normal, px, t), normal, px, 1.0, t);
}
#else
void main() {
  vec2 px = gl_FragCoord.xy - 0.5;   // OpenCV pixel coordinates of this pixel's centre
  float side = 1.0;
  if (u_antialias == 1) {
    side = box_coverage(dot(u_line_left.xy, px) + u_line_left.z, u_line_left.xy) *
           box_coverage(dot(u_line_right.xy, px) + u_line_right.z, u_line_right.xy);
    if (side <= 0.0) discard;
  }
  Probe centre = probe(px);
  if (centre.t <= 0.0) discard;

  float coverage;
  if (u_antialias == 0) {
    if (centre.kind > 1) discard;
    coverage = 1.0;
  } else {
    // Pixels within 1.5 px of a rim (image distance along the generator), or where the
    // top cap shows, are supersampled 4 x 4; elsewhere the vertical extent is a step.
    bool inside = centre.kind <= 1 || (centre.kind == 3 && centre.p.z >= 0.0 && centre.p.z <= u_height);
    float vertical = inside ? 1.0 : 0.0;
#if RIMS
    bool supersample = u_eye.z > u_height && (centre.kind == 1 || (centre.kind == 2 && centre.p.z > u_height));
    float approx_px = min(centre.p.z, u_height - centre.p.z) * u_K.y / centre.t;
    if (!supersample && approx_px < u_rim_trigger) {
      vec2 generator = length(centre.p.xy) > 0.0 ? normalize(centre.p.xy) * u_radius : vec2(u_radius, 0.0);
      float rim_px = min(length(to_pixel(vec3(generator, 0.0)) - px), length(to_pixel(vec3(generator, u_height)) - px));
      supersample = rim_px < 1.5;
    }
    if (supersample) {
      vertical = 0.0;
      for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j)
          vertical += vertically_inside(px + (vec2(i, j) + 0.5) / 4.0 - 0.5);
      vertical /= 16.0;
    }
#endif
    coverage = side * vertical;
    if (coverage <= 0.0) discard;
  }

  // The colour: at the hit, or for fringe pixels at the silhouette generator at the
  // height the ray passes.
  vec3 albedo = u_top_color;
  vec3 normal = vec3(0.0, 0.0, 1.0);
  if (centre.kind != 1) {
    vec2 radial = length(centre.p.xy) > 0.0 ? normalize(centre.p.xy) : vec2(1.0, 0.0);
    normal = vec3(radial, 0.0);
    albedo = side_albedo(vec3(radial * u_radius, clamp(centre.p.z, 0.0, u_height)), normal, px, centre.t);
  }
  // A coated rim's radiance changes within the pixel (F climbs to 1 at the silhouette,
  // steeply: (1 - cos i)^5 with cos i ~ sqrt(distance)): the mean over the pixel's
  // covered part, from 4 x 4 samples, not one sample's value, out to COAT_REACH_PX in
  // (kCoatReachPx, render_target.hpp).
  bool coat_varies = u_gloss > 0.0 && coverage < 1.0;
  if (u_gloss > 0.0 && u_antialias == 1)
    coat_varies = coat_varies || min(dot(u_line_left.xy, px) + u_line_left.z,
                                     dot(u_line_right.xy, px) + u_line_right.z) < COAT_REACH_PX;
  if (coat_varies) {
    vec3 sum = vec3(0.0);
    float hits = 0.0;
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) {
        vec2 q = px + (vec2(i, j) + 0.5) / 4.0 - 0.5;
        Probe s = probe(q);
        if (s.t <= 0.0 || s.kind > 1) continue;
        vec2 radial = length(s.p.xy) > 0.0 ? normalize(s.p.xy) : vec2(1.0, 0.0);
        vec3 n = s.kind == 1 ? vec3(0.0, 0.0, 1.0) : vec3(radial, 0.0);
        vec3 a = s.kind == 1 ? u_top_color : side_albedo(vec3(radial * u_radius, s.p.z), n, q, s.t);
        sum += shaded(a, n, ray_direction(q), s.p, 0.25);
        hits += 1.0;
      }
    if (hits > 0.0) {
      write_colour(sum / hits, coverage, centre.t);
      return;
    }
  }
  write_pixel(albedo, normal, px, coverage, centre.t);
}
#endif
)";

}  // namespace enclose::render::shaders
