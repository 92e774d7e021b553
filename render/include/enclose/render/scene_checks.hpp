#pragma once
/// @file
/// What the renderer requires of a scene, checked before drawing. Apart from scene.hpp
/// because the camera model's check needs the render target's geometry (the drawn,
/// undistorted image), which itself is computed from the scene's types.

#include "enclose/render/scene.hpp"

namespace enclose::render {

/// Checks everything the renderer relies on; throws std::invalid_argument whose message
/// is one line naming the field, its value and the rule (image size, intrinsics, the
/// camera inside an object or under the ground, tag ids, ...).
void validate(const Scene& scene);

/// The part of validate() that depends on the camera model alone (the scenario loader
/// checks it once at load): plumb_bob must be invertible over the whole image and the
/// undistorted view of plausible size. Throws std::invalid_argument naming camera.distortion.
void validate_camera_model(const perception::CameraModel& model);

}  // namespace enclose::render
