#pragma once
/// @file
/// The world the cameras look at (target, robots, clutter, light) and how a Scene for
/// one robot's pan-tilt camera is built from it. Kept free of sim types, so the
/// renderer depends only on perception's camera model; sim fills a World from its state.

#include <vector>

#include "enclose/render/scene.hpp"

namespace enclose::render {

struct TargetAppearance {
  double height = 1.2;  ///< [m]
  Eigen::Vector3d color{0.85, 0.50, 0.22};
  Eigen::Vector3d top_color{0.60, 0.35, 0.16};
  TagRing tags{{0, 1, 2, 3, 4, 5}, 0.3, 0.6, 0.0, {}};
  double gloss = 0.0;        ///< Cylinder::gloss: a clear coat's weight (0: matte)
  double fresnel_f0 = 0.04;  ///< Cylinder::fresnel_f0
};

/// Robots are cylinders too, by default the target's colour: only their tags (ids from
/// first_tag_id on, tags_per_robot each) tell them from the target.
struct RobotAppearance {
  double radius = 0.18;
  double height = 0.45;
  Eigen::Vector3d color{0.85, 0.50, 0.22};
  Eigen::Vector3d top_color{0.25, 0.25, 0.28};
  int first_tag_id = 100;
  int tags_per_robot = 4;
  double tag_size = 0.12;
  double tag_center_height = 0.25;
};

struct World {
  bool target_present = true;
  Eigen::Vector2d target_center_W = Eigen::Vector2d::Zero();
  double target_radius = 1.0;
  double target_yaw = 0.0;  ///< turns the tag ring
  TargetAppearance target;
  std::vector<Eigen::Vector3d> robot_poses;  ///< x, y, theta of each robot's centre
  double sensor_offset = 0.2;                ///< d: the camera sits at p + d (cos th, sin th)
  RobotAppearance robot;
  std::vector<Box> clutter;
  Lighting lighting;
  Ground ground;
};

/// The camera and its pan-tilt mount; pan is relative to the robot's heading.
struct CameraMount {
  perception::CameraModel model;
  double height = 0.35;  ///< optical centre above the ground [m]
  double tilt = 0.0;     ///< [rad], positive looks down
  double near_m = 0.02;
  double far_m = 300.0;
};

/// The pan that points robot `robot`'s optical axis at the target's centre [rad].
double pan_towards_target(const World& world, int robot);

/// What robot `robot`'s camera sees: the target, the other robots, clutter. Its own body
/// is left out (the camera sits on it).
Scene camera_view(const World& world, int robot, const CameraMount& mount, double pan_rad);

/// The robot's own tag ids.
std::vector<int> robot_tag_ids(const RobotAppearance& look, int robot);

}  // namespace enclose::render
