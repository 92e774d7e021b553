#pragma once
/// @file
/// What the cameras are and what the world looks like: the `camera:` and `scene:`
/// sections shared by scenario files and image-set specs (datasets/README.md), and the
/// render::World of a simulation state.

#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "enclose/config/config_error.hpp"
#include "enclose/config/field_rules.hpp"
#include "enclose/perception/edge_method.hpp"
#include "enclose/render/degradations.hpp"
#include "enclose/render/renderer_options.hpp"
#include "enclose/render/scene.hpp"
#include "enclose/render/world.hpp"

namespace YAML {
class Node;
}

namespace YAML {
class Node;
}

namespace enclose::sim {

struct State;

/// An injected fault of the vision loop (fault-injection tests, robustness runs).
struct VisionFault {
  /// renderer_error: the robot's renderer fails (a lost GL context, say); the run stops
  /// with a RunError, the one fatal fault, which exercises the loop's failure path.
  enum class Kind { blind, wrong_detection, link_down, renderer_error } kind = Kind::blind;
  int robot = 0;            ///< 0-based
  double from = 0, to = 0;  ///< [s], frames with from <= t < to
  double phi_offset = 0.3;  ///< wrong_detection: added to the measured phi [rad]
};

/// `measurement: {source: vision, ...}`: the camera loop around perception.
struct VisionLoopSpec {
  perception::EdgeMethod edge_method = perception::EdgeMethod::area;
  int tag_interval = 10;  ///< tag detection every n frames while tracking
  int hold_frames = 30;   ///< frames bridged by prediction before the law gets nothing
  /// `render: regions`: a camera whose perception is tracking renders only the windows
  /// it will read (perception::TargetPerception::planned_reads), byte for byte the
  /// pixels of the whole image there, so the measurements are the same. `full`: every
  /// pixel of every frame (a video always gets full frames).
  bool render_regions = true;
  /// `perception: geometry`: no images are made; each frame measures the target exactly
  /// (phi and beta from the true geometry, turned by the reported camera yaw, so encoder
  /// noise still enters) where the target lies whole inside the camera's horizontal field
  /// of view, and nothing where it does not (status cut_by_border) or the camera is inside
  /// a body or blind. Everything else of the loop is as with images: the pan servo, the
  /// hold and outlier gate, the link. `enclose budget` uses it to tell the camera loop's
  /// share of the error from perception's. `images` (default): render and perceive.
  bool geometric_perception = false;
  double outlier_rad = 0.06;   ///< |measured - predicted| of phi or beta beyond this: rejected
  double pan_gain = 10.0;      ///< [1/s] pan rate per rad of target offset from the optical axis
  double pan_max_rate = 3.0;   ///< [rad/s]
  double pan_max_angle = 3.2;  ///< [rad] |pan| limit
  double pan_noise = 0.0;      ///< pan-encoder noise sigma [rad]
  double heading_noise = 0.0;  ///< compass noise sigma [rad]
  std::vector<VisionFault> faults;
};

struct VisionSpec {
  VisionLoopSpec loop;
  render::CameraMount mount;          ///< intrinsics, distortion, height, tilt
  render::RendererOptions renderer;   ///< backend, anti-aliasing
  render::Degradations degradations;  ///< applied to every image
  render::TargetAppearance target;
  render::RobotAppearance robot;
  render::Lighting lighting;
  render::Ground ground;
  std::vector<render::Box> clutter;
};

// ---- The field lists of the structs above and of the render structs a scenario's
// camera: and scene: hold (enclose/sim/archive.hpp walks them). ----

/// The camera loop's fields of `measurement:` (source: vision); faults are a list, read
/// on their own, and the link (any source's) is Model::link.
template <class A>
void describe(A& a, VisionLoopSpec& v) {
  a.choice("edge_method", v.edge_method,
           config::Names<perception::EdgeMethod>{{"canny", perception::EdgeMethod::canny},
                                                 {"gradient", perception::EdgeMethod::gradient},
                                                 {"area", perception::EdgeMethod::area},
                                                 {"model", perception::EdgeMethod::model}});
  a.choice("render", v.render_regions, config::Names<bool>{{"regions", true}, {"full", false}});
  a.choice("perception", v.geometric_perception, config::Names<bool>{{"images", false}, {"geometry", true}});
  a.whole("tag_interval", v.tag_interval, 1, 10000);
  a.whole("hold_frames", v.hold_frames, 0, 100000);
  a.number("outlier", v.outlier_rad, config::greater_than(0, "rad"));
  a.group("pan", [&](auto& p) {
    p.number("gain", v.pan_gain, config::greater_than(0, "1/s"));
    p.number("max_rate", v.pan_max_rate, config::greater_than(0, "rad/s"));
    p.number("max_angle", v.pan_max_angle, config::greater_than(0, "rad"));
  });
  a.group("encoder_noise", [&](auto& n) {
    n.number("pan", v.pan_noise, config::at_least(0, "rad"));
    n.number("heading", v.heading_noise, config::at_least(0, "rad"));
  });
}

template <class A>
void describe(A& a, VisionFault& f) {
  a.choice("kind", f.kind,
           config::Names<VisionFault::Kind>{{"blind", VisionFault::Kind::blind},
                                            {"wrong_detection", VisionFault::Kind::wrong_detection},
                                            {"link_down", VisionFault::Kind::link_down},
                                            {"renderer_error", VisionFault::Kind::renderer_error}});
  a.number("from", f.from);
  a.number("to", f.to);
  a.number("phi_offset", f.phi_offset);
}

template <class A>
void describe(A& a, render::Degradations& g) {
  a.number("gaussian_noise", g.gaussian_noise);
  a.number("shot_noise_full_well", g.shot_noise_full_well);
  a.number("defocus_px", g.defocus_px);
  a.number("motion_blur_px", g.motion_blur_px);
  a.number("motion_blur_angle", g.motion_blur_angle);
  a.number("exposure", g.exposure);
  a.number("gamma", g.gamma);
  a.choice("encoding", g.srgb, config::Names<bool>{{"linear", false}, {"srgb", true}});
  a.number("vignetting", g.vignetting);
  a.whole("jpeg_quality", g.jpeg_quality, 0, 100);
}

// ---- camera: and scene: (scenario files and image-set specs) ----

template <class A>
void describe(A& a, render::TagRing& t) {
  a.ids("ids", t.ids, 0, 586, "tag36h11 ids are integers 0..586", "must be a list of tag36h11 ids");
  a.number("size", t.size, config::greater_than(0));
  a.number("center_height", t.center_height, config::greater_than(0));
  a.number("phase", t.phase);
  a.ids("quarter_turns", t.quarter_turns, 0, 3, "quarter turns are integers 0..3",
        "must be a list of quarter turns, one per tag");
}

template <class A>
void describe(A& a, render::TargetAppearance& t) {
  a.number("height", t.height, config::greater_than(0));
  a.vec("color", t.color, config::channel());
  a.vec("top_color", t.top_color, config::channel());
  a.group("tags", [&](auto& g) { describe(g, t.tags); });
  a.number("gloss", t.gloss, config::in_closed(0, 1));
  a.number("fresnel_f0", t.fresnel_f0, config::in_closed(0, 1));
}

template <class A>
void describe(A& a, render::RobotAppearance& r) {
  a.number("radius", r.radius, config::greater_than(0));
  a.number("height", r.height, config::greater_than(0));
  a.vec("color", r.color, config::channel());
  a.vec("top_color", r.top_color, config::channel());
  a.whole("first_tag_id", r.first_tag_id, 0, 586);
  a.whole("tags_per_robot", r.tags_per_robot, 0, 32);
  a.number("tag_size", r.tag_size, config::greater_than(0));
  a.number("tag_center_height", r.tag_center_height, config::greater_than(0));
}

template <class A>
void describe(A& a, render::Lighting& l) {
  a.vec("sun_direction", l.sun_direction_W);
  a.check([&](const auto& r, const auto& map, const std::string& path) {
    if (!(l.sun_direction_W.norm() > 0))
      r.fail(r.join(path, "sun_direction"), r.excerpt(map["sun_direction"]), "must be a non-zero direction");
  });
  a.number("sun", l.sun, config::at_least(0));
  a.number("ambient", l.ambient, config::at_least(0));
  a.vec("background", l.background, config::channel());
  a.flag("shadows", l.shadows);
  a.number("sun_angular_radius", l.sun_angular_radius, config::in_closed(0, 0.2));
}

template <class A>
void describe(A& a, render::Ground& g) {
  a.flag("visible", g.visible);
  a.number("tile_size", g.tile_size, config::greater_than(0));
  a.vec("color_a", g.color_a, config::channel());
  a.vec("color_b", g.color_b, config::channel());
}

template <class A>
void describe(A& a, render::Box& b) {
  a.required("center", "missing (required)");
  a.vec("center", b.center_W);
  a.vec("size", b.size, config::greater_than(0).worded("every extent must be > 0 m"));
  a.check([&](const auto& r, const auto& map, const std::string& path) {
    if (b.center_W.z() - 0.5 * b.size.z() < -1e-9)
      r.fail(r.join(path, "center"), r.excerpt(map["center"]),
             "the box's bottom (z - size.z / 2) must be >= 0: boxes stand on or above the ground");
  });
  a.number("yaw", b.yaw);
  a.vec("color", b.color, config::channel());
}

/// `scene:`: what the cameras see besides the geometry the model fixes.
template <class A>
void describe_scene(A& a, VisionSpec& v) {
  a.group(
      "target", [&](auto& t) { describe(t, v.target); }, config::Style::block);
  a.group(
      "robots", [&](auto& r) { describe(r, v.robot); }, config::Style::block);
  a.group(
      "lighting", [&](auto& l) { describe(l, v.lighting); }, config::Style::block);
  a.group(
      "ground", [&](auto& g) { describe(g, v.ground); }, config::Style::block);
  a.list(
      "clutter", v.clutter, "must be a list of boxes", [](auto& b, render::Box& box, int, int) { describe(b, box); },
      [](int, int) { return render::Box{}; }, config::Style::flow);
  a.group(
      "degradations",
      [&](auto& d) {
        describe(d, v.degradations);
        d.check([&](const auto& r, const auto&, const std::string&) {
          try {
            render::validate(v.degradations);
          } catch (const std::invalid_argument& e) {
            throw config::ConfigError(r.file() + ": scene." + e.what());  // e.what() names the field, value and rule
          }
        });
      },
      config::Style::block);
}

namespace detail {
class Reader;
/// Fills the camera's intrinsics from whichever spelling `cam` uses: a calibration file
/// (a relative path is resolved against the config file's folder), hfov, or fx/fy/cx/cy
/// with their defaults (vision_config.cpp).
void read_intrinsics(const Reader& r, const YAML::Node& cam, VisionSpec& v);
/// The camera model's own rules and the renderer's (a distortion that folds the image),
/// at load rather than at the first frame of a run.
void check_camera_model(const Reader& r, const VisionSpec& v);
}  // namespace detail

/// `camera:` as the resolved config writes it: explicit intrinsics, whatever the file
/// said (hfov, a calibration file: read by read_camera, which fills the intrinsics first,
/// and never written back, since a calibration path would not travel with the config).
template <class A>
void describe_camera(A& a, VisionSpec& v) {
  perception::Intrinsics& k = v.mount.model.intrinsics;
  perception::Distortion& d = v.mount.model.distortion;
  a.input_only("calibration");
  a.input_only("hfov");
  a.check([&](const auto& r, const auto& cam, const std::string&) { detail::read_intrinsics(r, cam, v); });
  a.whole("width", k.width, 1, 8192);
  a.whole("height", k.height, 1, 8192);
  a.number("fx", k.fx, config::greater_than(0));
  a.number("fy", k.fy, config::greater_than(0));
  a.number("cx", k.cx);
  a.number("cy", k.cy);
  // The lens model first: it says how many coefficients `distortion` holds (5, 8 or 4).
  a.choice("distortion_model", d.model,
           config::Names<perception::DistortionModel>{
               {"plumb_bob", perception::DistortionModel::plumb_bob},
               {"rational_polynomial", perception::DistortionModel::rational_polynomial},
               {"equidistant", perception::DistortionModel::equidistant}});
  if (d.model == perception::DistortionModel::rational_polynomial) {
    Eigen::Matrix<double, 8, 1> c;
    c << d.k1, d.k2, d.p1, d.p2, d.k3, d.k4, d.k5, d.k6;
    a.vec("distortion", c);
    d = {c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], d.model};
  } else if (d.model == perception::DistortionModel::equidistant) {
    Eigen::Matrix<double, 4, 1> c(d.k1, d.k2, d.k3, d.k4);
    a.vec("distortion", c);
    d = {c[0], c[1], 0, 0, c[2], c[3], 0, 0, d.model};
  } else {
    Eigen::Matrix<double, 5, 1> c(d.k1, d.k2, d.p1, d.p2, d.k3);
    a.vec("distortion", c);
    d = {c[0], c[1], c[2], c[3], c[4], 0, 0, 0, d.model};
  }
  a.number("mount_height", v.mount.height, config::greater_than(0));
  a.number("tilt", v.mount.tilt, config::in_open(-M_PI / 2, M_PI / 2).worded("must be within (-90, 90) deg"));
  a.number("near", v.mount.near_m, config::greater_than(0));
  a.number("far", v.mount.far_m);
  a.check([&](const auto& r, const auto&, const std::string& path) {
    if (!(v.mount.far_m > v.mount.near_m))
      r.fail(r.join(path, "far"), config::number_text(v.mount.far_m), "must be greater than camera.near");
  });
  a.choice("antialiasing", v.renderer.antialiasing,
           config::Names<render::Antialiasing>{{"none", render::Antialiasing::none},
                                               {"analytic", render::Antialiasing::analytic},
                                               {"msaa4", render::Antialiasing::msaa4}});
  a.choice("backend", v.renderer.backend,
           config::Names<render::Backend>{{"osmesa", render::Backend::osmesa}, {"egl", render::Backend::egl}});
  a.check([&](const auto& r, const auto&, const std::string&) { detail::check_camera_model(r, v); });
}

namespace detail {
class Reader;
/// Reads `camera:` and `scene:` of `root` (either may be missing: defaults). Relative
/// calibration paths are resolved against the config file's folder. Throws ConfigError.
VisionSpec read_vision(const Reader& r, const YAML::Node& root);
}  // namespace detail

}  // namespace enclose::sim
