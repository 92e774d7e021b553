#include "enclose/sim/vision_config.hpp"

#include <algorithm>
#include <filesystem>
#include <sstream>

#include "enclose/perception/calibration.hpp"
#include "enclose/sim/model.hpp"
#include "config_archive.hpp"
#include "yaml_reader.hpp"

namespace enclose::sim {

namespace detail {

namespace {

Eigen::Vector3d color(const Reader& r, const YAML::Node& map, const std::string& path, const char* key,
                      const Eigen::Vector3d& fallback) {
  const YAML::Node n = map[key];
  if (!n.IsDefined()) return fallback;
  Eigen::Vector3d c = r.vector(n, Reader::join(path, key), 3);
  for (int k = 0; k < 3; ++k)
    if (!(c[k] >= 0 && c[k] <= 1)) r.fail(Reader::join(path, key), show(n), "each channel must be in [0, 1]");
  return c;
}

int integer(const Reader& r, const YAML::Node& map, const std::string& path, const char* key, int fallback, int lo,
            int hi) {
  const YAML::Node n = map[key];
  if (!n.IsDefined()) return fallback;
  const double v = r.number(n, Reader::join(path, key));
  if (v != std::floor(v) || v < lo || v > hi) r.fail(Reader::join(path, key), show(n), whole_from(lo, hi).text());
  return static_cast<int>(v);
}

double positive(const Reader& r, const YAML::Node& map, const std::string& path, const char* key, double fallback) {
  const double v = r.number(map, path, key, fallback);
  if (!(v > 0)) r.fail(Reader::join(path, key), num_str(v), "must be > 0");
  return v;
}

void read_camera(const Reader& r, const YAML::Node& cam, const std::string& base_dir, VisionSpec& v) {
  const std::string p = "camera";
  r.allow_only(cam, p,
               {"width", "height", "hfov", "fx", "fy", "cx", "cy", "distortion", "calibration", "mount_height", "tilt",
                "near", "far", "antialiasing", "backend"});
  perception::CameraModel& m = v.mount.model;
  if (cam["calibration"].IsDefined()) {
    for (const char* k : {"width", "height", "hfov", "fx", "fy", "cx", "cy", "distortion"})
      if (cam[k].IsDefined()) r.fail(p + "." + k, show(cam[k]), "cannot be given together with camera.calibration");
    std::filesystem::path file = r.text(cam, p, "calibration", "");
    if (file.is_relative()) file = std::filesystem::path(base_dir) / file;
    try {
      m = perception::load_calibration(file.string());
    } catch (const std::exception& e) { r.fail(p + ".calibration", "'" + file.string() + "'", e.what()); }
  } else {
    const int width = integer(r, cam, p, "width", 640, 1, 8192);
    const int height = integer(r, cam, p, "height", 480, 1, 8192);
    const bool explicit_k =
        cam["fx"].IsDefined() || cam["fy"].IsDefined() || cam["cx"].IsDefined() || cam["cy"].IsDefined();
    if (explicit_k && cam["hfov"].IsDefined())
      r.fail(p + ".hfov", show(cam["hfov"]), "give either hfov or fx/fy/cx/cy, not both");
    if (explicit_k) {
      m.intrinsics.width = width;
      m.intrinsics.height = height;
      m.intrinsics.fx = positive(r, cam, p, "fx", 0);
      m.intrinsics.fy = positive(r, cam, p, "fy", m.intrinsics.fx);
      m.intrinsics.cx = r.number(cam, p, "cx", 0.5 * width - 0.5);
      m.intrinsics.cy = r.number(cam, p, "cy", 0.5 * height - 0.5);
    } else {
      const double hfov = r.number(cam, p, "hfov", M_PI / 2);
      if (!(hfov > 0 && hfov < M_PI * 170 / 180)) r.fail(p + ".hfov", num_str(hfov), "must be in (0, 170 deg)");
      m.intrinsics = perception::Intrinsics::from_horizontal_fov(width, height, hfov);
    }
    if (cam["distortion"].IsDefined()) {
      const Eigen::VectorXd d = r.vector(cam["distortion"], p + ".distortion", 5);
      m.distortion = {d[0], d[1], d[2], d[3], d[4]};
    }
    const std::string problem = perception::camera_model_problem(m);
    if (!problem.empty()) throw ConfigError(r.file() + ": " + p + "." + problem);
  }
  // The renderer's own check (a distortion that folds the image), at load rather than
  // at the first frame of a run.
  try {
    render::validate_camera_model(m);
  } catch (const std::invalid_argument& e) { throw ConfigError(r.file() + ": " + e.what()); }
  v.mount.height = positive(r, cam, p, "mount_height", v.mount.height);
  v.mount.tilt = r.number(cam, p, "tilt", 0.0);
  if (!(std::abs(v.mount.tilt) < M_PI / 2)) r.fail(p + ".tilt", num_str(v.mount.tilt), "must be within (-90, 90) deg");
  v.mount.near_m = positive(r, cam, p, "near", v.mount.near_m);
  v.mount.far_m = r.number(cam, p, "far", v.mount.far_m);
  if (!(v.mount.far_m > v.mount.near_m)) r.fail(p + ".far", num_str(v.mount.far_m), "must be greater than camera.near");
  try {
    v.renderer.antialiasing = render::parse_antialiasing(r.text(cam, p, "antialiasing", "analytic"));
    v.renderer.backend = render::parse_backend(r.text(cam, p, "backend", "osmesa"));
  } catch (const std::invalid_argument& e) { r.fail(p, "", std::string(e.what())); }
}

render::TagRing read_tags(const Reader& r, const YAML::Node& n, const std::string& p, render::TagRing t) {
  r.allow_only(n, p, {"ids", "size", "center_height", "phase"});
  if (n["ids"].IsDefined()) {
    const YAML::Node ids = n["ids"];
    if (!ids.IsSequence()) r.fail(p + ".ids", show(ids), "must be a list of tag36h11 ids");
    t.ids.clear();
    for (std::size_t i = 0; i < ids.size(); ++i) {
      const double id = r.number(ids[i], p + ".ids[" + std::to_string(i) + "]");
      if (id != std::floor(id) || id < 0 || id > 586)
        r.fail(p + ".ids[" + std::to_string(i) + "]", show(ids[i]), "tag36h11 ids are integers 0..586");
      t.ids.push_back(static_cast<int>(id));
    }
  }
  t.size = positive(r, n, p, "size", t.size);
  t.center_height = positive(r, n, p, "center_height", t.center_height);
  t.phase = r.number(n, p, "phase", t.phase);
  return t;
}

void read_scene(const Reader& r, const YAML::Node& sc, VisionSpec& v) {
  const std::string p = "scene";
  r.allow_only(sc, p, {"target", "robots", "lighting", "ground", "clutter", "degradations"});
  if (const YAML::Node t = sc["target"]; t.IsDefined()) {
    const std::string q = p + ".target";
    r.allow_only(t, q, {"height", "color", "top_color", "tags"});
    v.target.height = positive(r, t, q, "height", v.target.height);
    v.target.color = color(r, t, q, "color", v.target.color);
    v.target.top_color = color(r, t, q, "top_color", v.target.top_color);
    if (t["tags"].IsDefined()) v.target.tags = read_tags(r, t["tags"], q + ".tags", v.target.tags);
  }
  if (const YAML::Node b = sc["robots"]; b.IsDefined()) {
    const std::string q = p + ".robots";
    r.allow_only(
        b, q,
        {"radius", "height", "color", "top_color", "first_tag_id", "tags_per_robot", "tag_size", "tag_center_height"});
    render::RobotAppearance& a = v.robot;
    a.radius = positive(r, b, q, "radius", a.radius);
    a.height = positive(r, b, q, "height", a.height);
    a.color = color(r, b, q, "color", a.color);
    a.top_color = color(r, b, q, "top_color", a.top_color);
    a.first_tag_id = integer(r, b, q, "first_tag_id", a.first_tag_id, 0, 586);
    a.tags_per_robot = integer(r, b, q, "tags_per_robot", a.tags_per_robot, 0, 32);
    a.tag_size = positive(r, b, q, "tag_size", a.tag_size);
    a.tag_center_height = positive(r, b, q, "tag_center_height", a.tag_center_height);
  }
  if (const YAML::Node l = sc["lighting"]; l.IsDefined()) {
    const std::string q = p + ".lighting";
    r.allow_only(l, q, {"sun_direction", "sun", "ambient", "background"});
    if (l["sun_direction"].IsDefined())
      v.lighting.sun_direction_W = r.vector(l["sun_direction"], q + ".sun_direction", 3);
    if (!(v.lighting.sun_direction_W.norm() > 0))
      r.fail(q + ".sun_direction", show(l["sun_direction"]), "must be a non-zero direction");
    v.lighting.sun = r.number(l, q, "sun", v.lighting.sun);
    v.lighting.ambient = r.number(l, q, "ambient", v.lighting.ambient);
    if (!(v.lighting.sun >= 0)) r.fail(q + ".sun", num_str(v.lighting.sun), "must be >= 0");
    if (!(v.lighting.ambient >= 0)) r.fail(q + ".ambient", num_str(v.lighting.ambient), "must be >= 0");
    v.lighting.background = color(r, l, q, "background", v.lighting.background);
  }
  if (const YAML::Node g = sc["ground"]; g.IsDefined()) {
    const std::string q = p + ".ground";
    r.allow_only(g, q, {"visible", "tile_size", "color_a", "color_b"});
    v.ground.visible = r.boolean(g, q, "visible", v.ground.visible);
    v.ground.tile_size = positive(r, g, q, "tile_size", v.ground.tile_size);
    v.ground.color_a = color(r, g, q, "color_a", v.ground.color_a);
    v.ground.color_b = color(r, g, q, "color_b", v.ground.color_b);
  }
  if (const YAML::Node c = sc["clutter"]; c.IsDefined()) {
    if (!c.IsSequence()) r.fail(p + ".clutter", show(c), "must be a list of boxes");
    for (std::size_t i = 0; i < c.size(); ++i) {
      const std::string q = p + ".clutter[" + std::to_string(i) + "]";
      r.allow_only(c[i], q, {"center", "size", "yaw", "color"});
      render::Box b;
      if (!c[i]["center"].IsDefined()) r.fail(q + ".center", "", "missing (required)");
      b.center_W = r.vector(c[i]["center"], q + ".center", 3);
      if (c[i]["size"].IsDefined()) b.size = r.vector(c[i]["size"], q + ".size", 3);
      for (int k = 0; k < 3; ++k)
        if (!(b.size[k] > 0)) r.fail(q + ".size", show(c[i]["size"]), "every extent must be > 0 m");
      if (b.center_W.z() - 0.5 * b.size.z() < -1e-9)
        r.fail(q + ".center", show(c[i]["center"]),
               "the box's bottom (z - size.z / 2) must be >= 0: boxes stand on or above the ground");
      b.yaw = r.number(c[i], q, "yaw", 0.0);
      b.color = color(r, c[i], q, "color", b.color);
      v.clutter.push_back(b);
    }
  }
  if (const YAML::Node d = sc["degradations"]; d.IsDefined()) {
    const std::string q = p + ".degradations";
    render::Degradations& g = v.degradations;
    read_fields(r, d, q, g);
    try {
      render::validate(g);
    } catch (const std::invalid_argument& e) {
      throw ConfigError(r.file() + ": scene." + e.what());  // e.what() names the field, value and rule
    }
  }
}

}  // namespace

VisionSpec read_vision(const Reader& r, const YAML::Node& root, const std::string& base_dir) {
  VisionSpec v;
  if (root["camera"].IsDefined()) read_camera(r, root["camera"], base_dir, v);
  if (root["scene"].IsDefined()) read_scene(r, root["scene"], v);
  return v;
}

}  // namespace detail

render::World world_at(const Model& model, const VisionSpec& vision, const std::vector<Eigen::Vector3d>& poses,
                       const Eigen::Vector2d& target_W, double target_yaw) {
  render::World w;
  w.target_center_W = target_W;
  w.target_radius = model.target_radius;
  w.target_yaw = target_yaw;
  w.target = vision.target;
  w.robot_poses = poses;
  w.sensor_offset = model.sensor_offset;
  w.robot = vision.robot;
  w.clutter = vision.clutter;
  w.lighting = vision.lighting;
  w.ground = vision.ground;
  return w;
}

void check_field_of_view(const Model& model) {
  const double hfov = model.vision.mount.model.intrinsics.horizontal_fov();
  double beta_max = 0;
  for (const RobotSpec& r : model.robots) beta_max = std::max(beta_max, r.radial.max);
  // The whole target at beta_max plus 0.1 rad for the pan servo's lag.
  const double need = 2 * beta_max + 0.1;
  if (!(hfov >= need)) {
    std::ostringstream os;
    os << "horizontal field of view = " << hfov << " rad: must be >= 2 beta_max + 0.1 = " << need
       << " rad (Remark 1: the whole target in view at beta_max, with room for the pan servo)";
    throw std::invalid_argument(os.str());
  }
}

}  // namespace enclose::sim
