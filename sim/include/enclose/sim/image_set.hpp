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
  std::string name;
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
