#include "enclose/render/scene_checks.hpp"

#include "render_target.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace enclose::render {

namespace {

/// tag36h11 holds 587 codes (ids 0..586).
constexpr int kTag36h11Codes = 587;
constexpr int kMaxTagsPerCylinder = 32;
constexpr int kMaxImageSide = 8192;

std::string str(double v) {
  std::ostringstream o;
  o.precision(6);
  o << v;
  return o.str();
}

[[noreturn]] void fail(const std::string& field, const std::string& value, const std::string& rule) {
  throw std::invalid_argument(field + " = " + value + ": " + rule);
}

void check_color(const Eigen::Vector3d& c, const std::string& field) {
  for (int k = 0; k < 3; ++k)
    if (!(c[k] >= 0 && c[k] <= 1))
      fail(field, "[" + str(c[0]) + ", " + str(c[1]) + ", " + str(c[2]) + "]", "each channel must be in [0, 1]");
}

void check_positive(double v, const std::string& field) {
  if (!(std::isfinite(v) && v > 0)) fail(field, str(v), "must be a finite number > 0");
}

}  // namespace

void validate(const Scene& s) {
  const perception::Intrinsics& K = s.camera.model.intrinsics;
  if (K.width <= 0 || K.width > kMaxImageSide) fail("camera.width", std::to_string(K.width), "must be in 1..8192");
  if (K.height <= 0 || K.height > kMaxImageSide) fail("camera.height", std::to_string(K.height), "must be in 1..8192");
  check_positive(K.fx, "camera.fx");
  check_positive(K.fy, "camera.fy");
  if (!(K.cx >= -0.5 && K.cx <= K.width - 0.5))
    fail("camera.cx", str(K.cx), "the principal point must lie in the image (-0.5 .. width - 0.5)");
  if (!(K.cy >= -0.5 && K.cy <= K.height - 0.5))
    fail("camera.cy", str(K.cy), "the principal point must lie in the image (-0.5 .. height - 0.5)");
  const perception::Distortion& D = s.camera.model.distortion;
  for (double c : {D.k1, D.k2, D.p1, D.p2, D.k3})
    if (!std::isfinite(c)) fail("camera.distortion", str(c), "coefficients must be finite");
  validate_camera_model(s.camera.model);
  const Eigen::Matrix3d R = s.camera.T_WC.linear();
  if (!R.allFinite() || (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-6 || R.determinant() < 0)
    fail("camera.T_WC", "(matrix)", "the rotation must be orthonormal and right-handed");
  const Eigen::Vector3d eye = s.camera.T_WC.translation();
  if (!eye.allFinite()) fail("camera.position", "(non-finite)", "must be finite");
  check_positive(s.camera.near_m, "camera.near");
  if (!(s.camera.far_m > s.camera.near_m && std::isfinite(s.camera.far_m)))
    fail("camera.far", str(s.camera.far_m), "must be finite and greater than camera.near");
  if (s.ground.visible && !(eye.z() > 0))
    fail("camera.height", str(eye.z()), "the camera must be above the ground (> 0)");
  if (s.ground.visible) {
    check_positive(s.ground.tile_size, "ground.tile_size");
    check_color(s.ground.color_a, "ground.color_a");
    check_color(s.ground.color_b, "ground.color_b");
  }
  const Lighting& L = s.lighting;
  if (!(L.sun >= 0 && std::isfinite(L.sun))) fail("lighting.sun", str(L.sun), "must be finite and >= 0");
  if (!(L.ambient >= 0 && std::isfinite(L.ambient)))
    fail("lighting.ambient", str(L.ambient), "must be finite and >= 0");
  if (!L.sun_direction_W.allFinite() || L.sun_direction_W.norm() < 1e-9)
    fail("lighting.sun_direction", "(zero or non-finite)", "must be a non-zero direction");
  check_color(L.background, "lighting.background");
  if (!(L.sun_angular_radius >= 0 && L.sun_angular_radius <= 0.2))
    fail("lighting.sun_angular_radius", str(L.sun_angular_radius), "must be in [0, 0.2] rad");

  int targets = 0;
  for (std::size_t i = 0; i < s.cylinders.size(); ++i) {
    const Cylinder& c = s.cylinders[i];
    const std::string name = c.object_id == -1 ? "target" : "robots[" + std::to_string(c.object_id) + "]";
    targets += c.object_id == -1;
    check_positive(c.radius, name + ".radius");
    check_positive(c.height, name + ".height");
    if (!c.center_W.allFinite()) fail(name + ".position", "(non-finite)", "must be finite");
    check_color(c.side_color, name + ".color");
    check_color(c.top_color, name + ".top_color");
    const double eye_distance = (eye.head<2>() - c.center_W).norm();
    if (!(eye_distance > c.radius))
      fail(name + ".radius", str(c.radius),
           "the camera is inside this cylinder (" + str(eye_distance) + " m from its axis): it must be outside");
    if (!(c.gloss >= 0 && c.gloss <= 1)) fail(name + ".gloss", str(c.gloss), "must be in [0, 1]");
    if (!(c.fresnel_f0 >= 0 && c.fresnel_f0 <= 1)) fail(name + ".fresnel_f0", str(c.fresnel_f0), "must be in [0, 1]");
    const TagRing& t = c.tags;
    if (t.ids.empty()) continue;
    if (t.quarter_turns.size() > t.ids.size())
      fail(name + ".tags.quarter_turns", std::to_string(t.quarter_turns.size()) + " turns",
           "at most one per tag id (" + std::to_string(t.ids.size()) + ")");
    if (static_cast<int>(t.ids.size()) > kMaxTagsPerCylinder)
      fail(name + ".tags.ids", std::to_string(t.ids.size()) + " ids", "at most 32 tags per cylinder");
    for (int id : t.ids)
      if (id < 0 || id >= kTag36h11Codes) fail(name + ".tags.ids", std::to_string(id), "tag36h11 ids are 0..586");
    check_positive(t.size, name + ".tags.size");
    const double total = t.size * kTagCells / kTagBlackCells;  // with the white border
    if (t.ids.size() * total > 2 * M_PI * c.radius)
      fail(name + ".tags.size", str(t.size),
           std::to_string(t.ids.size()) + " tags with their white borders do not fit around the circumference");
    if (!(t.center_height - total / 2 >= 0 && t.center_height + total / 2 <= c.height))
      fail(name + ".tags.center_height", str(t.center_height), "the tags must lie between the ground and the top");
  }
  if (targets > 1) fail("cylinders", std::to_string(targets) + " targets", "at most one cylinder may be the target");
  for (std::size_t i = 0; i < s.boxes.size(); ++i) {
    const Box& b = s.boxes[i];
    const std::string name = "boxes[" + std::to_string(i) + "]";
    for (int k = 0; k < 3; ++k) check_positive(b.size[k], name + ".size");
    if (!b.center_W.allFinite() || !std::isfinite(b.yaw)) fail(name + ".pose", "(non-finite)", "must be finite");
    if (s.ground.visible && b.center_W.z() - 0.5 * b.size.z() < -1e-9)
      fail(name + ".center.z", str(b.center_W.z()),
           "the box's bottom (center.z - size.z / 2) must be >= 0: boxes stand on or above the ground");
    check_color(b.color, name + ".color");
  }
}

void validate_camera_model(const perception::CameraModel& model) {
  Camera camera;
  camera.model = model;
  RenderTarget::for_camera(camera);  // throws where the distortion folds the image
}

}  // namespace enclose::render
