#pragma once
/// @file
/// What a camera sees, as plain values: built from the world (see world.hpp), then drawn
/// by a Renderer. Nothing here knows about OpenGL. World frame REP-103 (x east, y north,
/// z up, the ground at z = 0); colours are linear reflectances in [0, 1].

#include <Eigen/Geometry>
#include <vector>

#include "enclose/perception/camera.hpp"

namespace enclose::render {

/// AprilTag tag36h11 markers evenly spaced around a cylinder's side, upright, facing out.
struct TagRing {
  std::vector<int> ids;        ///< one tag per id; empty: no tags
  double size = 0.2;           ///< edge of the black square [m] (AprilTag's "tag size")
  double center_height = 0.5;  ///< height of the tag centres above the ground [m]
  double phase = 0.0;          ///< world azimuth of the first tag's centre [rad]
  /// Per tag, how its pattern is turned on the side, in quarter turns counter-clockwise
  /// seen from outside (2: upside down); empty: every tag upright. The black square's
  /// corners are the same four points whatever the turn: only which corner the decoder
  /// calls the tag's top-left changes.
  std::vector<int> quarter_turns;
  int turns_of(std::size_t k) const { return k < quarter_turns.size() ? ((quarter_turns[k] % 4) + 4) % 4 : 0; }
};

/// A vertical cylinder standing on the ground: the disk target or a robot body.
/// Drawn by ray casting, so its silhouette is exact (render.md).
struct Cylinder {
  int object_id = -1;  ///< -1: the target; otherwise the robot's index
  Eigen::Vector2d center_W = Eigen::Vector2d::Zero();
  double radius = 1.0;
  double height = 1.0;
  Eigen::Vector3d side_color{0.80, 0.45, 0.20};
  Eigen::Vector3d top_color{0.55, 0.30, 0.15};
  TagRing tags;
  /// A glossy side: a clear coat reflecting the sky (above the horizon) or the ground
  /// (below it) with the Fresnel equations' reflectance F(cos i) of a dielectric whose
  /// reflectance at normal incidence is `fresnel_f0` (an unpolarised ray), weighted
  /// by `gloss`, over the Lambertian base weighted by 1 - gloss F. At the silhouette the
  /// view grazes the surface (cos i -> 0, F -> 1): the rim takes the environment's
  /// brightness, as real painted and plastic targets do. 0: Lambertian only.
  double gloss = 0.0;
  double fresnel_f0 = 0.04;  ///< reflectance at normal incidence (0.04: paint, plastic)
};

/// An axis-aligned-then-yawed box (walls, crates).
struct Box {
  Eigen::Vector3d center_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d size{1, 1, 1};  ///< extent along its own x, y, z [m]
  double yaw = 0.0;
  Eigen::Vector3d color{0.5, 0.5, 0.5};
};

/// Lambertian shading: ambient + sun * max(0, n . sun_direction).
struct Lighting {
  Eigen::Vector3d sun_direction_W{0.4, 0.3, 0.87};  ///< towards the sun; normalised on use
  double sun = 0.65;
  double ambient = 0.35;
  /// The cylinders' shadows (up to kMaxShadowCasters of them, nearest the camera first)
  /// on the ground and on each other's sides and tops, soft over the penumbra a sun of
  /// this angular radius casts [rad] (the sun's own: 0.0047). Boxes neither cast nor take
  /// them. false: no shadows.
  bool shadows = false;
  double sun_angular_radius = 0.0047;
  Eigen::Vector3d background{0.62, 0.70, 0.80};  ///< where no surface is hit (sky)
};

/// A checkerboard ground plane at z = 0.
struct Ground {
  bool visible = true;
  double tile_size = 0.5;  ///< [m]
  Eigen::Vector3d color_a{0.42, 0.42, 0.40};
  Eigen::Vector3d color_b{0.30, 0.31, 0.30};
};

struct Camera {
  perception::CameraModel model;
  Eigen::Isometry3d T_WC = Eigen::Isometry3d::Identity();  ///< optical frame to world
  double near_m = 0.02;
  double far_m = 300.0;
};

struct Scene {
  Camera camera;
  Lighting lighting;
  Ground ground;
  std::vector<Cylinder> cylinders;  ///< at most one with object_id == -1 (the target)
  std::vector<Box> boxes;

  /// Index of the target in `cylinders`, or -1 when the scene has none.
  int target_index() const;
};

/// tag36h11 spans 10 x 10 cells with its white border, 8 x 8 inside it: a tag's total
/// width is size * kTagCells / kTagBlackCells.
constexpr int kTagCells = 10;
constexpr int kTagBlackCells = 8;
/// Cylinders whose ground shadows a frame draws (Lighting::shadows).
constexpr int kMaxShadowCasters = 8;

}  // namespace enclose::render
