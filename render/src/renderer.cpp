#include "enclose/render/renderer.hpp"

#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <map>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "enclose/render/geometry.hpp"
#include "enclose/render/scene_checks.hpp"
#include "gl_api.hpp"
#include "distortion_warp.hpp"
#include "shaders.hpp"

namespace enclose::render {

namespace {

/// The ground drawn reaches this fraction of the far plane from the camera (a square; a
/// coat's reflection of it, a disc).
constexpr double kGroundReach = 0.9;

/// A GL info log as one line, for the one-line error rule.
std::string one_line(std::string log) {
  std::replace(log.begin(), log.end(), '\n', ' ');
  return log;
}

GLuint compile(const GlApi& gl, GLenum type, const char* source) {
  const GLuint shader = gl.CreateShader(type);
  gl.ShaderSource(shader, 1, &source, nullptr);
  gl.CompileShader(shader);
  GLint ok = 0;
  gl.GetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2048];
    gl.GetShaderInfoLog(shader, sizeof log, nullptr, log);
    gl.DeleteShader(shader);
    throw GlError("shader compilation failed: " + one_line(log));
  }
  return shader;
}

GLuint link(const GlApi& gl, const char* vertex, const char* fragment) {
  const GLuint vs = compile(gl, GL_VERTEX_SHADER, vertex);
  const GLuint fs = compile(gl, GL_FRAGMENT_SHADER, fragment);
  const GLuint program = gl.CreateProgram();
  gl.AttachShader(program, vs);
  gl.AttachShader(program, fs);
  gl.LinkProgram(program);
  gl.DeleteShader(vs);
  gl.DeleteShader(fs);
  GLint ok = 0;
  gl.GetProgramiv(program, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[2048];
    gl.GetProgramInfoLog(program, sizeof log, nullptr, log);
    gl.DeleteProgram(program);
    throw GlError("shader link failed: " + one_line(log));
  }
  return program;
}

/// Uniform locations looked up once per program.
class Uniforms {
 public:
  Uniforms(const GlApi& gl, GLuint program) : gl_(gl), program_(program) {}
  GLint operator[](const char* name) {
    auto it = cache_.find(name);
    if (it != cache_.end()) return it->second;
    return cache_[name] = gl_.GetUniformLocation(program_, name);
  }

 private:
  const GlApi& gl_;
  GLuint program_;
  std::map<std::string, GLint> cache_;
};

std::array<float, 16> to_gl(const Eigen::Matrix4d& m) {
  std::array<float, 16> out{};
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) out[c * 4 + r] = static_cast<float>(m(r, c));
  return out;
}

}  // namespace

struct Renderer::Impl {
  RendererOptions options;
  std::unique_ptr<GlContext> context;
  GlApi gl;
  GLuint surface_program = 0;
  std::unique_ptr<Uniforms> surface_uniforms;
  /// Cylinder shader variants, indexed by ShaderRegion::variant(), in two sets: without
  /// and with the cylinders' shadows on each other (Lighting::shadows), the second built
  /// when a scene first needs it. The shadow test costs a fifth of a frame even when no
  /// caster is set (llvmpipe runs both sides of a branch), so it is compiled out.
  static constexpr std::size_t kVariants = ShaderRegion::kVariants;
  struct CylinderPrograms {
    std::array<GLuint, kVariants> programs{};
    std::array<std::unique_ptr<Uniforms>, kVariants> uniforms;
  };
  std::array<CylinderPrograms, 2> cylinder_sets;
  CylinderPrograms* frame_cylinders = nullptr;  ///< the set this frame draws with
  GLuint vao = 0, surface_vbo = 0, cylinder_vbo = 0;
  // Framebuffers: `draw` (multisampled for msaa4) and, for msaa4, `resolve`.
  GLuint draw_fbo = 0, draw_color = 0, draw_depth = 0, resolve_fbo = 0, resolve_color = 0;
  int fbo_width = 0, fbo_height = 0;
  std::map<int, std::array<GLuint, 4>> tag_bit_cache;
  DistortionWarpCache warp_cache;
  cv::Mat readback;
  cv::Mat warp_sample, warp_sum;

  explicit Impl(RendererOptions o) : options(o) {
    if (options.rasterizer_threads >= 0)
      setenv("LP_NUM_THREADS", std::to_string(options.rasterizer_threads).c_str(), /*overwrite=*/0);
    context = create_context(options.backend);
    gl.load(*context);
    const std::string surface = std::string("#version 330 core\n") + shaders::kSunShadow + shaders::kSurfaceFragment;
    surface_program = link(gl, shaders::kSurfaceVertex, surface.c_str());
    build_cylinder_programs(false);
    surface_uniforms = std::make_unique<Uniforms>(gl, surface_program);
    gl.GenVertexArrays(1, &vao);
    gl.GenBuffers(1, &surface_vbo);
    gl.GenBuffers(1, &cylinder_vbo);
    gl.check("renderer set-up");
  }

  ~Impl() {
    context->make_current();
    release_framebuffers();
    gl.DeleteBuffers(1, &surface_vbo);
    gl.DeleteBuffers(1, &cylinder_vbo);
    gl.DeleteVertexArrays(1, &vao);
    gl.DeleteProgram(surface_program);
    for (const CylinderPrograms& set : cylinder_sets)
      for (GLuint p : set.programs)
        if (p) gl.DeleteProgram(p);
  }

  CylinderPrograms& build_cylinder_programs(bool shadows) {
    CylinderPrograms& set = cylinder_sets[shadows ? 1 : 0];
    if (set.programs[0]) return set;
    for (std::size_t v = 0; v < kVariants; ++v) {
      const ShaderRegion needs = ShaderRegion::of_variant(v);
      const std::string source = "#version 330 core\n#define RIMS " + std::to_string(needs.rims) + "\n#define TAGS " +
                                 std::to_string(needs.tags) + "\n#define INTERIOR " + std::to_string(needs.interior) +
                                 "\n#define SHADOWS " + std::to_string(shadows ? 1 : 0) + "\n#define COAT_REACH_PX " +
                                 std::to_string(kCoatReachPx) + "\n" + shaders::kSunShadow + shaders::kCylinderFragment;
      set.programs[v] = link(gl, shaders::kCylinderVertex, source.c_str());
      set.uniforms[v] = std::make_unique<Uniforms>(gl, set.programs[v]);
    }
    return set;
  }

  void release_framebuffers() {
    const GLuint fbos[] = {draw_fbo, resolve_fbo};
    const GLuint rbs[] = {draw_color, draw_depth, resolve_color};
    for (GLuint f : fbos)
      if (f) gl.DeleteFramebuffers(1, &f);
    for (GLuint r : rbs)
      if (r) gl.DeleteRenderbuffers(1, &r);
    draw_fbo = draw_color = draw_depth = resolve_fbo = resolve_color = 0;
  }

  void ensure_framebuffers(int width, int height) {
    if (width == fbo_width && height == fbo_height && draw_fbo) return;
    release_framebuffers();
    const int samples = options.antialiasing == Antialiasing::msaa4 ? 4 : 0;
    auto make_rb = [&](GLenum format, int s) {
      GLuint rb = 0;
      gl.GenRenderbuffers(1, &rb);
      gl.BindRenderbuffer(GL_RENDERBUFFER, rb);
      gl.RenderbufferStorageMultisample(GL_RENDERBUFFER, s, format, width, height);
      return rb;
    };
    gl.GenFramebuffers(1, &draw_fbo);
    gl.BindFramebuffer(GL_FRAMEBUFFER, draw_fbo);
    draw_color = make_rb(GL_RGBA8, samples);
    draw_depth = make_rb(GL_DEPTH_COMPONENT24, samples);
    gl.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, draw_color);
    gl.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, draw_depth);
    if (gl.CheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      throw GlError("framebuffer " + std::to_string(width) + "x" + std::to_string(height) + " incomplete");
    if (samples > 0) {
      gl.GenFramebuffers(1, &resolve_fbo);
      gl.BindFramebuffer(GL_FRAMEBUFFER, resolve_fbo);
      resolve_color = make_rb(GL_RGBA8, 0);
      gl.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, resolve_color);
      if (gl.CheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
        throw GlError("resolve framebuffer incomplete");
    }
    fbo_width = width;
    fbo_height = height;
    gl.check("framebuffer set-up");
  }

  /// The 10 x 10 cell pattern of a tag36h11 tag (with its white border) as 100 bits,
  /// from libapriltag's own tables, turned `quarter_turns` times counter-clockwise as
  /// seen from outside; cached per id and turn.
  const std::array<GLuint, 4>& tag_bits(int id, int quarter_turns) {
    const int key = id * 4 + quarter_turns;
    auto it = tag_bit_cache.find(key);
    if (it != tag_bit_cache.end()) return it->second;
    apriltag_family_t* family = tag36h11_create();
    image_u8_t* img = apriltag_to_image(family, id);
    std::array<GLuint, 4> bits{};
    for (int y = 0; y < kTagCells; ++y)
      for (int x = 0; x < kTagCells; ++x) {
        // Cell (x, y) of the turned pattern shows the upright pattern's cell (sx, sy).
        int sx = x, sy = y;
        for (int q = 0; q < quarter_turns; ++q) {
          const int px = sx;
          sx = kTagCells - 1 - sy;
          sy = px;
        }
        if (img->buf[sy * img->stride + sx] > 127) {
          const int index = y * kTagCells + x;
          bits[static_cast<std::size_t>(index >> 5)] |= 1u << (index & 31);
        }
      }
    image_u8_destroy(img);
    tag36h11_destroy(family);
    return tag_bit_cache[key] = bits;
  }

  void upload(GLuint buffer, const std::vector<float>& data) {
    gl.BindBuffer(GL_ARRAY_BUFFER, buffer);
    gl.BufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(data.size() * sizeof(float)), data.data(), GL_STREAM_DRAW);
  }

  void set_vector(GLint location, const Eigen::Vector3d& c) {
    gl.Uniform3f(location, static_cast<float>(c.x()), static_cast<float>(c.y()), static_cast<float>(c.z()));
  }

  void set_lighting(Uniforms& u, const Lighting& L) {
    const Eigen::Vector3d sun = L.sun_direction_W.normalized();
    gl.Uniform3f(u["u_sun"], static_cast<float>(sun.x()), static_cast<float>(sun.y()), static_cast<float>(sun.z()));
    gl.Uniform1f(u["u_sun_strength"], static_cast<float>(L.sun));
    gl.Uniform1f(u["u_ambient"], static_cast<float>(L.ambient));
  }

  /// The cylinders whose shadows the ground shows (Lighting::shadows): the nearest the
  /// camera first, at most kMaxShadowCasters.
  /// The shadow casters of a frame (Lighting::shadows): the cylinders nearest the camera,
  /// at most kMaxShadowCasters, as the shaders' u_casters (x, y, radius, height).
  struct ShadowCasters {
    std::array<float, 4 * kMaxShadowCasters> data{};
    int count = 0;
  };
  ShadowCasters frame_casters;  ///< this frame's (prepare)

  static ShadowCasters shadow_casters(const Scene& scene) {
    ShadowCasters out;
    if (!scene.lighting.shadows) return out;
    std::vector<const Cylinder*> casters;
    for (const Cylinder& c : scene.cylinders) casters.push_back(&c);
    const Eigen::Vector2d eye = scene.camera.T_WC.translation().head<2>();
    std::stable_sort(casters.begin(), casters.end(), [&](const Cylinder* a, const Cylinder* b) {
      return (a->center_W - eye).norm() < (b->center_W - eye).norm();
    });
    if (casters.size() > static_cast<std::size_t>(kMaxShadowCasters)) casters.resize(kMaxShadowCasters);
    for (std::size_t i = 0; i < casters.size(); ++i) {
      out.data[4 * i] = static_cast<float>(casters[i]->center_W.x());
      out.data[4 * i + 1] = static_cast<float>(casters[i]->center_W.y());
      out.data[4 * i + 2] = static_cast<float>(casters[i]->radius);
      out.data[4 * i + 3] = static_cast<float>(casters[i]->height);
    }
    out.count = static_cast<int>(casters.size());
    return out;
  }

  /// The frame's casters (computed once, in prepare) to the bound program.
  void set_shadow_casters(Uniforms& u, const Lighting& L) {
    gl.Uniform1i(u["u_shadow_count"], static_cast<GLint>(frame_casters.count));
    if (frame_casters.count == 0) return;
    gl.Uniform4fv(u["u_casters"], static_cast<GLsizei>(frame_casters.count), frame_casters.data.data());
    const Eigen::Vector3d sun = L.sun_direction_W.normalized();
    set_vector(u["u_sun_dir"], sun);
    gl.Uniform1f(u["u_sun_direct"], static_cast<float>(L.sun * std::max(0.0, sun.z())));
    gl.Uniform1f(u["u_penumbra"], static_cast<float>(L.sun_angular_radius));
  }

  /// Everything a frame draws, built and uploaded once (prepare), then issued (issue):
  /// a region-of-interest frame issues the ground and boxes once per region.
  struct CylinderDraw {
    const Cylinder* cylinder;
    Eigen::Vector3d eye_rel, line_l, line_r;
    std::size_t variant;
    GLint first, count;
  };
  struct FrameDraws {
    bool ground = false;
    std::vector<Eigen::Vector3d> box_colors;  ///< 36 vertices each, after the ground's 6
    std::vector<CylinderDraw> cylinders;      ///< far to near
  };

  /// Ground and boxes: uniforms and one vertex upload for the frame.
  void prepare_surfaces(const Scene& scene, const RenderTarget& rt, FrameDraws& draws) {
    Uniforms& u = *surface_uniforms;
    gl.UseProgram(surface_program);
    const Eigen::Matrix4d clip_from_world = rt.clip_from_camera() * scene.camera.T_WC.inverse().matrix();
    const auto m = to_gl(clip_from_world);
    gl.UniformMatrix4fv(u["u_clip_from_world"], 1, GL_FALSE, m.data());
    set_lighting(u, scene.lighting);
    std::vector<float> v;  // x y z nx ny nz per vertex
    auto vertex = [&](const Eigen::Vector3d& p, const Eigen::Vector3d& n) {
      for (int k = 0; k < 3; ++k) v.push_back(static_cast<float>(p[k]));
      for (int k = 0; k < 3; ++k) v.push_back(static_cast<float>(n[k]));
    };
    draws.ground = scene.ground.visible;
    if (scene.ground.visible) {
      set_shadow_casters(u, scene.lighting);
      gl.Uniform1f(u["u_tile"], static_cast<float>(scene.ground.tile_size));
      set_vector(u["u_color_a"], scene.ground.color_a);
      set_vector(u["u_color_b"], scene.ground.color_b);
      // A square of ground centred under the camera, reaching 90% of the far plane.
      const Eigen::Vector3d c = scene.camera.T_WC.translation();
      const double R = kGroundReach * scene.camera.far_m;
      const Eigen::Vector3d up(0, 0, 1);
      const Eigen::Vector3d p00(c.x() - R, c.y() - R, 0), p10(c.x() + R, c.y() - R, 0), p11(c.x() + R, c.y() + R, 0),
          p01(c.x() - R, c.y() + R, 0);
      for (const auto& p : {p00, p10, p11, p00, p11, p01}) vertex(p, up);
    }
    for (const Box& b : scene.boxes) {
      draws.box_colors.push_back(b.color);
      const Eigen::Matrix3d R = Eigen::AngleAxisd(b.yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      // Six faces, each two triangles, normals outward.
      for (int axis = 0; axis < 3; ++axis)
        for (int sign = -1; sign <= 1; sign += 2) {
          Eigen::Vector3d n = Eigen::Vector3d::Zero();
          n[axis] = sign;
          const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
          std::array<Eigen::Vector3d, 4> q;
          const double s1[4] = {-1, 1, 1, -1}, s2[4] = {-1, -1, 1, 1};
          for (int i = 0; i < 4; ++i) {
            Eigen::Vector3d local = Eigen::Vector3d::Zero();
            local[axis] = 0.5 * sign * b.size[axis];
            local[a1] = 0.5 * s1[i] * b.size[a1];
            local[a2] = 0.5 * s2[i] * b.size[a2];
            q[i] = b.center_W + R * local;
          }
          const Eigen::Vector3d nW = R * n;
          for (int i : {0, 1, 2, 0, 2, 3}) vertex(q[i], nW);
        }
    }
    // One upload per frame: llvmpipe is slow for hundreds of frames when every draw
    // reallocates its buffer.
    upload(surface_vbo, v);
  }

  void issue_surfaces(const FrameDraws& draws) {
    Uniforms& u = *surface_uniforms;
    gl.UseProgram(surface_program);
    gl.BindVertexArray(vao);
    gl.BindBuffer(GL_ARRAY_BUFFER, surface_vbo);
    gl.VertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), nullptr);
    // GL takes the attribute's byte offset into the bound buffer as a pointer.
    gl.VertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float),
                           reinterpret_cast<void*>(3 * sizeof(float)));  // NOLINT(performance-no-int-to-ptr)
    gl.EnableVertexAttribArray(0);
    gl.EnableVertexAttribArray(1);
    GLint first = 0;
    if (draws.ground) {
      // Drawn first with nothing below it (cylinders stand on it, validate() keeps boxes
      // on or above it): no depth test or write, which saves the depth traffic of half
      // the image (about 8% of a frame), and the cylinders' bottom rims blend into it.
      gl.Uniform1i(u["u_is_ground"], 1);
      gl.Disable(GL_DEPTH_TEST);
      gl.DrawArrays(GL_TRIANGLES, 0, 6);
      gl.Enable(GL_DEPTH_TEST);
      first = 6;
    }
    gl.Uniform1i(u["u_is_ground"], 0);
    for (const Eigen::Vector3d& color : draws.box_colors) {
      set_vector(u["u_color"], color);
      gl.DrawArrays(GL_TRIANGLES, first, 36);
      first += 36;
    }
    gl.DisableVertexAttribArray(1);
  }

  /// Uniforms that are the same for every cylinder in a frame.
  void set_frame_uniforms(Uniforms& u, const Scene& scene, const RenderTarget& rt) {
    gl.Uniform2f(u["u_viewport"], static_cast<float>(rt.K.width), static_cast<float>(rt.K.height));
    gl.Uniform4f(u["u_K"], static_cast<float>(rt.K.fx), static_cast<float>(rt.K.fy), static_cast<float>(rt.K.cx),
                 static_cast<float>(rt.K.cy));
    gl.Uniform2f(u["u_depth"], static_cast<float>(rt.depth_a()), static_cast<float>(rt.depth_b()));
    gl.Uniform1i(u["u_antialias"], options.antialiasing == Antialiasing::none ? 0 : 1);
    const Eigen::Matrix3f R = scene.camera.T_WC.linear().cast<float>();
    gl.UniformMatrix3fv(u["u_R_WC"], 1, GL_FALSE, R.data());
    set_lighting(u, scene.lighting);
    set_shadow_casters(u, scene.lighting);  // the other cylinders' shadows on each side
    // What a coated side reflects: the sky above the horizon, the ground's checkerboard
    // (as lit, without shadows) below it, out to the ground's edge.
    const Lighting& L = scene.lighting;
    set_vector(u["u_env_up"], L.background);
    set_vector(u["u_env_down"], L.background);
    const double ground_shade = L.ambient + L.sun * std::max(0.0, L.sun_direction_W.normalized().z());
    gl.Uniform1i(u["u_ground_seen"], scene.ground.visible ? 1 : 0);
    set_vector(u["u_ground_lit_a"], Eigen::Vector3d(scene.ground.color_a * ground_shade));
    set_vector(u["u_ground_lit_b"], Eigen::Vector3d(scene.ground.color_b * ground_shade));
    gl.Uniform1f(u["u_ground_tile"], static_cast<float>(scene.ground.tile_size));
    gl.Uniform1f(u["u_ground_reach"], static_cast<float>(kGroundReach * scene.camera.far_m));
    // The cheap rim-distance estimate ignores tilt's foreshortening; widen it to match.
    const double tilt = std::asin(std::clamp(-scene.camera.T_WC.linear()(2, 2), -1.0, 1.0));
    gl.Uniform1f(u["u_rim_trigger"], static_cast<float>(2.0 / std::max(std::cos(tilt), 0.05)));
  }

  void set_cylinder_uniforms(Uniforms& u, const Cylinder& c, const Eigen::Vector3d& eye_rel,
                             const Eigen::Vector3d& line_l, const Eigen::Vector3d& line_r, bool tags) {
    set_vector(u["u_eye"], eye_rel);
    gl.Uniform2f(u["u_base_W"], static_cast<float>(c.center_W.x()), static_cast<float>(c.center_W.y()));
    set_vector(u["u_line_left"], line_l);
    set_vector(u["u_line_right"], line_r);
    gl.Uniform1f(u["u_radius"], static_cast<float>(c.radius));
    gl.Uniform1f(u["u_height"], static_cast<float>(c.height));
    set_vector(u["u_side_color"], c.side_color);
    set_vector(u["u_top_color"], c.top_color);
    gl.Uniform1f(u["u_gloss"], static_cast<float>(c.gloss));
    gl.Uniform1f(u["u_f0"], static_cast<float>(c.fresnel_f0));
    const int count = static_cast<int>(c.tags.ids.size());
    gl.Uniform1i(u["u_tag_count"], tags ? count : 0);
    if (!tags || count == 0) return;
    std::array<GLuint, 4 * 32> bits{};
    for (int k = 0; k < count; ++k) {
      const auto& b = tag_bits(c.tags.ids[static_cast<std::size_t>(k)], c.tags.turns_of(static_cast<std::size_t>(k)));
      std::copy(b.begin(), b.end(), bits.begin() + 4 * k);
    }
    gl.Uniform4uiv(u["u_tag_bits"], count, bits.data());
    gl.Uniform1f(u["u_tag_phase"], static_cast<float>(c.tags.phase));
    gl.Uniform1f(u["u_tag_total"], static_cast<float>(c.tags.size * kTagCells / kTagBlackCells));
    gl.Uniform1f(u["u_tag_z"], static_cast<float>(c.tags.center_height));
  }

  /// Cylinders: per-frame uniforms, the shader regions of each and one vertex upload.
  /// `clip` (disjoint rectangles, or null): only the parts of the regions inside them.
  void prepare_cylinders(const Scene& scene, const RenderTarget& rt, const std::vector<cv::Rect>* clip,
                         FrameDraws& draws) {
    frame_cylinders = &build_cylinder_programs(scene.lighting.shadows);
    for (std::size_t v = 0; v < kVariants; ++v) {
      gl.UseProgram(frame_cylinders->programs[v]);
      set_frame_uniforms(*frame_cylinders->uniforms[v], scene, rt);
    }
    const Eigen::Isometry3d T_CW = scene.camera.T_WC.inverse();
    const Eigen::Vector3d eye = scene.camera.T_WC.translation();
    // Far to near, so that each cylinder's anti-aliased fringe blends over what is behind it.
    std::vector<const Cylinder*> order;
    for (const Cylinder& c : scene.cylinders) order.push_back(&c);
    auto gap = [&](const Cylinder* c) { return (c->center_W - eye.head<2>()).norm() - c->radius; };
    std::stable_sort(order.begin(), order.end(), [&](auto* a, auto* b) { return gap(a) > gap(b); });

    // One draw per cylinder and shader variant, over all the regions that need it.
    std::vector<float> quads;
    for (const Cylinder* c : order) {
      const std::array<double, 4> box = rt.proxy_rectangle(*c, T_CW);
      if (box[0] >= box[2] || box[1] >= box[3]) continue;  // not in view
      const Tangents tan = tangent_points(c->center_W, c->radius, eye.head<2>());
      const Eigen::Vector3d mid(0.5 * (tan.left.x() + tan.right.x()), 0.5 * (tan.left.y() + tan.right.y()), eye.z());
      const Eigen::Vector3d line_l = vertical_line_in_image(rt.K, T_CW, tan.left, mid);
      const Eigen::Vector3d line_r = vertical_line_in_image(rt.K, T_CW, tan.right, mid);
      const Eigen::Vector3d eye_rel = eye - Eigen::Vector3d(c->center_W.x(), c->center_W.y(), 0.0);
      // The proxy rectangle, or its parts inside the clip rectangles: tiles are
      // classified only where they will be drawn.
      const cv::Rect proxy(cv::Point(static_cast<int>(box[0]), static_cast<int>(box[1])),
                           cv::Point(static_cast<int>(box[2]), static_cast<int>(box[3])));
      std::vector<cv::Rect> windows;
      if (!clip)
        windows.push_back(proxy);
      else
        for (const cv::Rect& keep : *clip)
          if ((proxy & keep).area() > 0) windows.push_back(proxy & keep);
      std::vector<ShaderRegion> regions;
      for (const cv::Rect& w : windows) {
        if (!options.shader_regions) {
          regions.push_back(ShaderRegion::full_shader(w.x, w.y, w.x + w.width, w.y + w.height, *c));
          continue;
        }
        const std::array<double, 4> window{static_cast<double>(w.x), static_cast<double>(w.y),
                                           static_cast<double>(w.x + w.width), static_cast<double>(w.y + w.height)};
        const std::vector<ShaderRegion> parts = shader_regions(rt, *c, T_CW, window, line_l, line_r);
        regions.insert(regions.end(), parts.begin(), parts.end());
      }
      for (std::size_t v = 0; v < kVariants; ++v) {
        const GLint first = static_cast<GLint>(quads.size() / 2);
        for (const ShaderRegion& r : regions) {
          if (r.variant() != v) continue;
          const float x0 = static_cast<float>(r.x0), x1 = static_cast<float>(r.x1);
          const float y0 = static_cast<float>(r.y0), y1 = static_cast<float>(r.y1);
          for (float f : {x0, y0, x1, y0, x1, y1, x0, y0, x1, y1, x0, y1}) quads.push_back(f);
        }
        const GLint count = static_cast<GLint>(quads.size() / 2) - first;
        if (count > 0) draws.cylinders.push_back({c, eye_rel, line_l, line_r, v, first, count});
      }
    }
    upload(cylinder_vbo, quads);  // once per frame (see prepare_surfaces)
  }

  void issue_cylinders(const FrameDraws& draws) {
    gl.BindVertexArray(vao);
    gl.BindBuffer(GL_ARRAY_BUFFER, cylinder_vbo);
    gl.VertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, 2 * sizeof(float), nullptr);
    gl.EnableVertexAttribArray(0);
    for (const CylinderDraw& d : draws.cylinders) {
      gl.UseProgram(frame_cylinders->programs[d.variant]);
      const ShaderRegion needs = ShaderRegion::of_variant(d.variant);
      set_cylinder_uniforms(*frame_cylinders->uniforms[d.variant], *d.cylinder, d.eye_rel, d.line_l, d.line_r,
                            needs.tags);
      // Interior pixels are opaque: blending them would only cost the read of what is behind.
      if (needs.interior) gl.Disable(GL_BLEND);
      gl.DrawArrays(GL_TRIANGLES, d.first, d.count);
      if (needs.interior) gl.Enable(GL_BLEND);
    }
  }

  FrameDraws prepare(const Scene& scene, const RenderTarget& rt, const std::vector<cv::Rect>* clip) {
    FrameDraws draws;
    frame_casters = shadow_casters(scene);
    prepare_surfaces(scene, rt, draws);
    prepare_cylinders(scene, rt, clip, draws);
    return draws;
  }

  /// Clears and draws the frame. `regions` (disjoint, or null for the whole image):
  /// the ground and boxes are drawn once per region within its scissor rectangle; the
  /// cylinders' quads were clipped to the regions by prepare(). (Scissoring the
  /// cylinders instead cost 0.34 ms against 0.19 ms for a 40 x 200 strip of the target.)
  void issue(const FrameDraws& draws, const std::vector<cv::Rect>* regions) {
    gl.Enable(GL_DEPTH_TEST);
    gl.DepthFunc(GL_LESS);
    gl.DepthMask(GL_TRUE);
    gl.Disable(GL_CULL_FACE);
    gl.Disable(GL_BLEND);
    if (!regions) {
      gl.Clear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
      issue_surfaces(draws);
    } else {
      // Cleared only inside the regions too: a full clear costs llvmpipe as much as
      // drawing two thin regions.
      gl.Enable(GL_SCISSOR_TEST);
      for (const cv::Rect& r : *regions) {
        gl.Scissor(r.x, r.y, r.width, r.height);  // GL row y is image row y
        gl.Clear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
        issue_surfaces(draws);
      }
      gl.Disable(GL_SCISSOR_TEST);
    }
    gl.Enable(GL_BLEND);
    gl.BlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
    issue_cylinders(draws);
    gl.Disable(GL_BLEND);
  }

  /// Overlapping rectangles merged (into their bounding box) until none overlap, so
  /// that clipped quads never draw a pixel twice.
  static std::vector<cv::Rect> disjoint(std::vector<cv::Rect> rects) {
    for (bool merged = true; merged;) {
      merged = false;
      for (std::size_t i = 0; i < rects.size() && !merged; ++i)
        for (std::size_t j = i + 1; j < rects.size() && !merged; ++j)
          if ((rects[i] & rects[j]).area() > 0) {
            rects[i] |= rects[j];
            rects.erase(rects.begin() + static_cast<std::ptrdiff_t>(j));
            merged = true;
          }
    }
    return rects;
  }

  cv::Mat render(const Scene& scene, const std::vector<cv::Rect>& regions, bool gray) {
    validate(scene);
    context->make_current();
    const RenderTarget rt = warp_cache.render_target(scene.camera);
    ensure_framebuffers(rt.K.width, rt.K.height);
    gl.BindFramebuffer(GL_FRAMEBUFFER, draw_fbo);
    gl.Viewport(0, 0, rt.K.width, rt.K.height);
    const Eigen::Vector3d& bg = scene.lighting.background;
    gl.ClearColor(static_cast<float>(bg.x()), static_cast<float>(bg.y()), static_cast<float>(bg.z()), 1.0f);
    // llvmpipe's scissored MSAA passes change pixels next to a region's border (seen in
    // the Regions test), and the distortion warp mixes pixels across the borders: both
    // render whole images.
    const bool partial = !regions.empty() && !rt.distorted && !resolve_fbo;
    if (!partial) {
      issue(prepare(scene, rt, nullptr), nullptr);
      return read_image(scene, rt, gray);
    }
    // Only the regions are drawn; the view (and so every pixel's value) is the full one.
    const cv::Rect image(0, 0, rt.K.width, rt.K.height);
    std::vector<cv::Rect> clipped;
    for (const cv::Rect& region : regions)
      if ((region & image).area() > 0) clipped.push_back(region & image);
    const std::vector<cv::Rect> drawn = disjoint(clipped);  // at least the regions, no pixel twice
    issue(prepare(scene, rt, &drawn), &drawn);
    gl.BindFramebuffer(GL_READ_FRAMEBUFFER, draw_fbo);
    cv::Mat out(rt.K.height, rt.K.width, gray ? CV_8UC1 : CV_8UC3, cv::Scalar::all(0));
    read_rects(rt, clipped, gray, out);
    return out;
  }

  /// Reads the rectangles of the bound read framebuffer into the same places of `out`
  /// (CV_8UC1 when `gray`, else CV_8UC3, the drawn image's size).
  void read_rects(const RenderTarget& rt, const std::vector<cv::Rect>& rects, bool gray, cv::Mat& out) {
    // The readback buffer lives across frames: a fresh 1.2 MB allocation per frame costs
    // page faults, and glibc takes hundreds of frames to stop returning it to the kernel.
    readback.create(rt.K.height, rt.K.width, CV_8UC4);
    gl.PixelStorei(GL_PACK_ALIGNMENT, 4);
    gl.PixelStorei(GL_PACK_ROW_LENGTH, rt.K.width);
    for (const cv::Rect& r : rects) {
      // GL row 0 is image row 0 (the projection maps v to window y = v + 1/2): no flip.
      // RGBA is llvmpipe's own layout (a copy); BGRA costs it a per-pixel swizzle that is
      // slower than OpenCV's. Grey straight from RGBA has the same weights and rounding
      // as BGR2GRAY of the colour image.
      gl.ReadPixels(r.x, r.y, r.width, r.height, GL_RGBA, GL_UNSIGNED_BYTE, readback.ptr(r.y, r.x));
      cv::Mat dst = out(r);
      cv::cvtColor(readback(r), dst, gray ? cv::COLOR_RGBA2GRAY : cv::COLOR_RGBA2BGR);
    }
    gl.PixelStorei(GL_PACK_ROW_LENGTH, 0);
    gl.check("render");
  }

  /// Reads the drawn image back (resolving MSAA) and warps it through the distortion.
  cv::Mat read_image(const Scene& scene, const RenderTarget& rt, bool gray) {
    if (resolve_fbo) {
      gl.BindFramebuffer(GL_READ_FRAMEBUFFER, draw_fbo);
      gl.BindFramebuffer(GL_DRAW_FRAMEBUFFER, resolve_fbo);
      gl.BlitFramebuffer(0, 0, rt.K.width, rt.K.height, 0, 0, rt.K.width, rt.K.height, GL_COLOR_BUFFER_BIT, GL_NEAREST);
      gl.BindFramebuffer(GL_READ_FRAMEBUFFER, resolve_fbo);
    } else {
      gl.BindFramebuffer(GL_READ_FRAMEBUFFER, draw_fbo);
    }
    // Grey is converted after the warp when there is one (the warp works in colour).
    const bool gray_now = gray && !rt.distorted;
    cv::Mat ideal(rt.K.height, rt.K.width, gray_now ? CV_8UC1 : CV_8UC3);
    read_rects(rt, {cv::Rect(0, 0, rt.K.width, rt.K.height)}, gray_now, ideal);
    if (!rt.distorted) return ideal;
    const DistortionWarp& warp = warp_cache.get(scene.camera.model, rt);
    cv::Mat out;
    // Each camera pixel averages 2 x 2 bilinear samples of the drawn image: a plain
    // bilinear warp biases anti-aliased edges by up to 0.1 px, phase-dependent.
    // The sample and sum buffers live across frames (see `readback`).
    warp_sum.create(warp.maps[0].rows, warp.maps[0].cols, CV_32FC3);
    warp_sum.setTo(cv::Scalar::all(0));
    for (std::size_t k = 0; k < warp.maps.size(); k += 2) {
      cv::remap(ideal, warp_sample, warp.maps[k], warp.maps[k + 1], cv::INTER_LINEAR, cv::BORDER_REPLICATE);
      cv::add(warp_sum, warp_sample, warp_sum, cv::noArray(), CV_32F);
    }
    warp_sum.convertTo(out, CV_8U, 2.0 / static_cast<double>(warp.maps.size()));
    if (gray) cv::cvtColor(out, out, cv::COLOR_BGR2GRAY);
    return out;
  }
};

Renderer::Renderer(RendererOptions options) : impl_(std::make_unique<Impl>(options)) {}
Renderer::~Renderer() = default;
cv::Mat Renderer::render(const Scene& scene) { return impl_->render(scene, {}, false); }
cv::Mat Renderer::render(const Scene& scene, const std::vector<cv::Rect>& regions) {
  return impl_->render(scene, regions, false);
}
cv::Mat Renderer::render_gray(const Scene& scene, const std::vector<cv::Rect>& regions) {
  return impl_->render(scene, regions, true);
}
const RendererOptions& Renderer::options() const { return impl_->options; }
std::string Renderer::description() const {
  impl_->context->make_current();
  return std::string(reinterpret_cast<const char*>(impl_->gl.GetString(GL_RENDERER))) + ", OpenGL " +
         reinterpret_cast<const char*>(impl_->gl.GetString(GL_VERSION)) + ", " + backend_name(impl_->options.backend);
}

}  // namespace enclose::render
