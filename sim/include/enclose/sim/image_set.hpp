#pragma once
/// @file
/// Image sets with ground truth (format: datasets/README.md): the spec that sweeps
/// distance, image position, tilt, noise, blur, lighting and occluders, its expansion
/// into scenes, and the JSON records of the labels file.

#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "enclose/render/ground_truth.hpp"
#include "enclose/sim/vision_config.hpp"

namespace enclose::sim {

/// One group of images: the Cartesian product of its lists, `count` times each.
struct ImageGroup {
  std::string name = "group";
  int count = 1;
  std::vector<double> distance{3.0};  ///< camera centre to target axis [m]
  std::vector<double> image_offset{
      0.0};                       ///< target's bearing off the optical axis, fraction of half the hfov (+: right)
  std::vector<double> tilt{0.0};  ///< [rad], positive down
  std::vector<double> camera_height{0.35};
  std::vector<double> noise{0.0};               ///< Gaussian sigma, fraction of full scale
  std::vector<double> blur{0.0};                ///< defocus radius [px]
  std::vector<double> motion_blur{0.0};         ///< [px], random direction
  std::vector<std::string> lighting{"normal"};  ///< normal | dim | backlit | flat_sky | low_sun (shadows)
  std::vector<std::string> shading{"matte"};    ///< matte | glossy (the target's Fresnel coat)
  std::vector<std::string> encoding{"linear"};  ///< linear | srgb (the image's transfer curve)
  std::vector<int> tag_turns{0};                ///< quarter turns of every target tag (2: upside down)
  std::vector<int> occluders{0};                ///< robots placed in front of a silhouette edge
  std::vector<int> robots_in_view{0};           ///< other robots placed in the view
  bool target = true;                           ///< false: only robots (negatives for identification)
  bool clutter = false;                         ///< boxes behind and beside the target
};

struct ImageSetSpec {
  std::string name = "image_set";
  std::string source_file;
  std::uint64_t seed = 1;
  double target_radius = 1.0;
  double sensor_offset = 0.2;
  bool color = true;  ///< false: 8-bit grey PNGs
  VisionSpec vision;
  std::vector<ImageGroup> groups;
};

/// The field lists (enclose/sim/archive.hpp walks them). Each list of a group may be given
/// as one value. A group's distances are checked against the spec's target and robot in
/// image_set.cpp (the rule needs both).
template <class A>
void describe(A& a, ImageGroup& g) {
  a.text("name", g.name);
  a.whole("count", g.count, 1, 10000, "must be an integer in 1..10000");
  a.values("distance", g.distance);
  a.values("image_offset", g.image_offset,
           config::in_closed(-1.5, 1.5).worded("must be in [-1.5, 1.5] (fractions of half the hfov)"));
  a.values("tilt", g.tilt, config::in_closed(-1.2, 1.2).worded("must be within +-1.2 rad"));
  a.values("camera_height", g.camera_height, config::in_closed(0.01, 50).worded("must be in (0, 50] m"));
  a.values("noise", g.noise, config::in_closed(0, 1).worded("must be in [0, 1] (fraction of full scale)"));
  a.values("blur", g.blur, config::in_closed(0, 50).worded("must be in [0, 50] px"));
  a.values("motion_blur", g.motion_blur, config::in_closed(0, 100).worded("must be in [0, 100] px"));
  a.words("lighting", g.lighting, {"normal", "dim", "backlit", "flat_sky", "low_sun", "shadow_across"},
          "must be normal, dim, backlit, flat_sky, low_sun or shadow_across");
  a.words("shading", g.shading, {"matte", "glossy"}, "must be matte or glossy");
  a.words("encoding", g.encoding, {"linear", "srgb"}, "must be linear or srgb");
  a.wholes("tag_turns", g.tag_turns, 0, 3, "must be 0..3");
  a.wholes("occluders", g.occluders, 0, 8, "must be an integer in 0..8");
  a.wholes("robots_in_view", g.robots_in_view, 0, 8, "must be an integer in 0..8");
  a.flag("target", g.target);
  a.flag("clutter", g.clutter);
}

/// `check_groups` (image_set.cpp): the rules between a group and the spec around it.
template <class A>
void describe(A& a, ImageSetSpec& s) {
  a.text("name", s.name);
  a.count("seed", s.seed);
  a.number("target_radius", s.target_radius, config::greater_than(0, "m"));
  a.number("sensor_offset", s.sensor_offset);
  a.flag("color", s.color);
  a.group(
      "camera", [&](auto& c) { describe_camera(c, s.vision); }, config::Style::block);
  a.group(
      "scene", [&](auto& c) { describe_scene(c, s.vision); }, config::Style::block);
  a.required("groups", "must be a non-empty list of image groups");
  a.list(
      "groups", s.groups, "must be a non-empty list of image groups",
      [](auto& g, ImageGroup& group, int, int) { describe(g, group); }, [](int, int) { return ImageGroup(); });
}

/// Parses and validates a spec; throws ConfigError (one line: file, key, value, rule).
ImageSetSpec parse_image_set_spec(const std::string& yaml_text, const std::string& file_for_messages);
ImageSetSpec load_image_set_spec(const std::string& path);

/// One image to make: its scene, degradations and the parameters that produced it.
struct ImageItem {
  std::string group;
  render::Scene scene;
  render::Degradations degradations;
  std::uint64_t seed = 0;
  nlohmann::json params;
};

/// Expands the groups in order; deterministic for a spec (its seed).
std::vector<ImageItem> expand_image_set(const ImageSetSpec& spec);

/// How many images the spec describes (saturating at SIZE_MAX), without making them.
std::size_t image_set_size(const ImageSetSpec& spec);

/// The first `limit` images one at a time, in expand_image_set's order, without keeping
/// them: a spec of millions of images costs one image of memory. `visit(index, item)`
/// returns false to stop.
void for_each_image_item(const ImageSetSpec& spec, std::size_t limit,
                         const std::function<bool(std::size_t, const ImageItem&)>& visit);

/// The labels file's first line (what the set is; format version).
nlohmann::json image_set_header(const std::string& name, const nlohmann::json& extra);

/// The per-image record: camera, objects, ground truth (without file name and params).
nlohmann::json image_record(const render::Scene& scene, const render::GroundTruth& truth);

/// Everything a renderer needs to draw the image (camera with its pose, lighting,
/// ground, every cylinder with its tags' placement and colours, boxes), for a renderer
/// outside the project (tools/cycles: Blender Cycles) to draw the same scene the truth
/// describes. Colours are linear reflectances; frames as in render/scene.hpp.
nlohmann::json scene_record(const render::Scene& scene);

}  // namespace enclose::sim
