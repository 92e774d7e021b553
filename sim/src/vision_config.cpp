#include "enclose/sim/vision_config.hpp"

#include <algorithm>
#include <filesystem>
#include <sstream>

#include "enclose/render/scene_checks.hpp"
#include "enclose/sim/archive.hpp"
#include "enclose/sim/yaml_reader.hpp"

namespace enclose::sim {

namespace detail {

namespace {

double positive(const Reader& r, const YAML::Node& map, const std::string& path, const char* key, double fallback) {
  const double v = r.number(map, path, key, fallback);
  if (!(v > 0)) r.fail(Reader::join(path, key), num_str(v), "must be > 0");
  return v;
}

int whole_number(const Reader& r, const YAML::Node& map, const std::string& path, const char* key, int fallback) {
  int v = fallback;
  ReadArchive(r, map, path).whole(key, v, 1, 8192);
  return v;
}

}  // namespace

// describe_camera then reads the resolved fields, the mount and the renderer: the explicit
// intrinsics again (the same values), with their rules.
void read_intrinsics(const Reader& r, const YAML::Node& cam, VisionSpec& v) {
  const std::string p = "camera";
  perception::CameraModel& m = v.mount.model;
  if (cam["calibration"].IsDefined()) {
    for (const char* k : {"width", "height", "hfov", "fx", "fy", "cx", "cy", "distortion", "distortion_model"})
      if (cam[k].IsDefined()) r.fail(p + "." + k, show(cam[k]), "cannot be given together with camera.calibration");
    std::filesystem::path file = r.text(cam, p, "calibration", "");
    if (file.is_relative()) file = std::filesystem::path(r.file()).parent_path() / file;
    if (!r.readers() || !r.readers()->calibration)
      r.fail(p + ".calibration", "'" + file.string() + "'",
             "this program reads no calibration files (it links the simulation core without enclose::io): give "
             "width, height and fx, fy, cx, cy");
    try {
      m = r.readers()->calibration(file.string());
    } catch (const std::exception& e) { r.fail(p + ".calibration", "'" + file.string() + "'", e.what()); }
    return;
  }
  const int width = whole_number(r, cam, p, "width", 640);
  const int height = whole_number(r, cam, p, "height", 480);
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
}

void check_camera_model(const Reader& r, const VisionSpec& v) {
  const perception::CameraModel& m = v.mount.model;
  const std::string problem = perception::camera_model_problem(m);
  if (!problem.empty()) throw ConfigError(r.file() + ": camera." + problem);
  try {
    render::validate_camera_model(m);
  } catch (const std::invalid_argument& e) { throw ConfigError(r.file() + ": " + e.what()); }
}

VisionSpec read_vision(const Reader& r, const YAML::Node& root) {
  VisionSpec v;
  ReadArchive::read(r, root["camera"], "camera", [&](auto& a) { describe_camera(a, v); });
  ReadArchive::read(r, root["scene"], "scene", [&](auto& a) { describe_scene(a, v); });
  return v;
}

}  // namespace detail

}  // namespace enclose::sim
