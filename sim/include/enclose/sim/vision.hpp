#pragma once
/// @file
/// What the cameras are and what the world looks like: the `camera:` and `scene:`
/// sections shared by scenario files and image-set specs (datasets/README.md), and the
/// render::World of a simulation state.

#include <cstdint>
#include <string>
#include <vector>

#include "enclose/render/degrade.hpp"
#include "enclose/render/renderer.hpp"
#include "enclose/render/world.hpp"

namespace YAML {
class Node;
}

namespace enclose::sim {

struct Model;
struct State;

struct VisionSpec {
  render::CameraMount mount;          ///< intrinsics, distortion, height, tilt
  render::RendererOptions renderer;   ///< backend, anti-aliasing
  render::Degradations degradations;  ///< applied to every image
  render::TargetAppearance target;
  render::RobotAppearance robot;
  render::Lighting lighting;
  render::Ground ground;
  std::vector<render::Box> clutter;
};

namespace detail {
class Reader;
/// Reads `camera:` and `scene:` of `root` (either may be missing: defaults). Relative
/// calibration paths are resolved against `base_dir`. Throws ConfigError.
VisionSpec read_vision(const Reader& r, const YAML::Node& root, const std::string& base_dir);
}  // namespace detail

/// The world the cameras see at a simulation snapshot (robot poses, target position).
render::World world_at(const Model& model, const VisionSpec& vision, const std::vector<Eigen::Vector3d>& poses,
                       const Eigen::Vector2d& target_W, double target_yaw);

}  // namespace enclose::sim
