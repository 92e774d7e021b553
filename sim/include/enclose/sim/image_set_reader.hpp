#pragma once
/// @file
/// Reading an image set in the documented format (datasets/README.md), whoever
/// produced it: the labels file parsed into plain structs for perception and the
/// edge benchmark. Malformed lines are refused with "FILE:LINE: field: rule".

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "enclose/perception/camera.hpp"
#include "enclose/perception/target.hpp"

namespace enclose::sim {

struct EdgeLabel {
  Eigen::Vector3d line_px = Eigen::Vector3d::Zero();  ///< a u + b v + c = 0, undistorted, positive inside
  double azimuth_W = 0;
  double visible_fraction = 0;
};

struct LabeledImage {
  int line = 0;      ///< in labels.jsonl (1-based)
  std::string file;  ///< absolute or relative to the working directory
  std::string group;
  nlohmann::json params;
  perception::CameraModel camera;
  /// `camera.transfer`: how the image encodes light (linear when the record says nothing).
  perception::Transfer transfer = perception::Transfer::linear;
  perception::CameraPose pose;
  Eigen::Vector3d position_W = Eigen::Vector3d::Zero();
  std::optional<perception::TargetSpec> target;  ///< from the `objects` entry of kind target
  Eigen::Vector2d target_center_W = Eigen::Vector2d::Zero();
  bool target_present = false;
  double phi_W = 0, beta = 0, rho = 0;
  EdgeLabel left, right;
  double visible_fraction = 0;
  std::vector<int> occluding_robots;
  std::vector<int> target_tags_visible;  ///< ids of the target's readable tags
};

struct ImageSet {
  std::string dir;
  std::string name;
  nlohmann::json header;
  std::vector<LabeledImage> images;
  /// What was read but is worth a word: a partial last line (an interrupted writer) that
  /// was left out.
  std::vector<std::string> warnings;
};

/// Throws std::runtime_error with one line naming the file, line, field and rule.
ImageSet read_image_set(const std::string& dir);

/// The same from the text of a labels file; `name` stands in for its path in messages
/// and `dir` is where image files are resolved from.
ImageSet parse_image_set_labels(const std::string& text, const std::string& name, const std::string& dir);

}  // namespace enclose::sim
