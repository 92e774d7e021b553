#pragma once
/// @file
/// What the cameras are and what the world looks like: the `camera:` and `scene:`
/// sections shared by scenario files and image-set specs (datasets/README.md), and the
/// render::World of a simulation state.

#include <cstdint>
#include <string>
#include <vector>

#include "enclose/perception/edge_method.hpp"
#include "enclose/render/degradations.hpp"
#include "enclose/render/renderer_options.hpp"
#include "enclose/render/scene.hpp"
#include "enclose/render/world.hpp"

namespace YAML {
class Node;
}

namespace enclose::sim {

struct Model;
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
  double link_latency = 0.0;   ///< [s] neighbour bearing delivery delay
  double link_loss = 0.0;      ///< probability a neighbour message is lost
  /// A neighbour bearing older than this is counted as stale (it stays in use) [s].
  double link_timeout = 0.25;
  /// Each message carries the sender's bearing rate; the receiver extrapolates the
  /// bearing over the message's age (at most link_timeout).
  bool link_compensate = true;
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

namespace detail {
class Reader;
/// Reads `camera:` and `scene:` of `root` (either may be missing: defaults). Relative
/// calibration paths are resolved against the config file's folder. Throws ConfigError.
VisionSpec read_vision(const Reader& r, const YAML::Node& root);
}  // namespace detail

/// The world the cameras see at a simulation snapshot (robot poses, target position).
render::World world_at(const Model& model, const VisionSpec& vision, const std::vector<Eigen::Vector3d>& poses,
                       const Eigen::Vector2d& target_W, double target_yaw);

struct Model;
/// Remark 1 at load time: the camera must see the whole target at beta_max, with
/// room for the pan servo's lag. Throws std::invalid_argument naming the numbers.
void check_field_of_view(const Model& model);

}  // namespace enclose::sim
