#include "enclose/sim/image_set.hpp"
#include "enclose/sim/vision_readers.hpp"
#include "enclose/perception/edges.hpp"

#include <algorithm>
#include <functional>
#include <limits>
#include <array>
#include <cmath>
#include <filesystem>
#include <random>

#include "enclose/render/geometry.hpp"
#include "enclose/sim/archive.hpp"

namespace enclose::sim {

namespace {

/// The object id of a scene's shadow-casting post (lighting: shadow_across): neither the
/// target (-1) nor a robot (>= 0).
constexpr int kPostObjectId = -2;

const char* object_kind(int object_id) {
  return object_id == -1 ? "target" : object_id == kPostObjectId ? "post" : "robot";
}

using detail::num_str;
using detail::Reader;

/// The rules between the groups and the spec around them: at least one group, and every
/// distance outside the target and the robot and within half the far plane.
void check_groups(const Reader& r, const ImageSetSpec& s) {
  if (s.groups.empty()) r.fail("groups", "[]", "must be a non-empty list of image groups");
  const double min_distance = s.target_radius + s.vision.robot.radius;
  for (std::size_t k = 0; k < s.groups.size(); ++k)
    for (std::size_t i = 0; i < s.groups[k].distance.size(); ++i) {
      const double d = s.groups[k].distance[i];
      if (!(d > min_distance && d < 0.5 * s.vision.mount.far_m))
        r.fail("groups[" + std::to_string(k) + "].distance[" + std::to_string(i) + "]", num_str(d),
               "the camera must stand outside the target: distance > target_radius + robot radius (" +
                   num_str(min_distance) + " m) and within half the far plane");
    }
}

ImageSetSpec build_image_set_spec(const YAML::Node& root, const Reader& r) {
  r.require_map(root, "");
  ImageSetSpec s;
  s.source_file = r.file();
  detail::read_fields(r, root, "", s);
  check_groups(r, s);
  return s;
}

/// `lighting: shadow_across`: the sun's azimuth from the camera's (seen from the target),
/// and the post that casts the shadow: 2.5 m sunward of the target's axis, 3 m tall.
constexpr double kShadowPostAzimuth = 1.25;

render::Cylinder shadow_post(double camera_azimuth) {
  render::Cylinder post;
  post.object_id = kPostObjectId;
  const double a = camera_azimuth + kShadowPostAzimuth;
  post.center_W = 2.5 * Eigen::Vector2d(std::cos(a), std::sin(a));
  post.radius = 0.12;
  post.height = 3.0;
  post.side_color = post.top_color = Eigen::Vector3d(0.55, 0.55, 0.52);
  post.tags.ids.clear();
  return post;
}

render::Lighting lighting_preset(const std::string& name, const render::Lighting& base, double camera_azimuth,
                                 const Eigen::Vector3d& target_color) {
  render::Lighting l = base;
  if (name == "dim") {
    l.sun *= 0.3;
    l.ambient *= 0.45;
  } else if (name == "flat_sky") {
    // An overcast sky as bright (in grey) as the side the sun lights: only colour, or
    // nothing, tells the target from it there.
    const Eigen::Vector3d lit = target_color * (l.ambient + l.sun * 0.7);
    const double grey = 0.299 * lit.z() + 0.587 * lit.y() + 0.114 * lit.x();
    l.background = Eigen::Vector3d::Constant(std::min(1.0, grey));
  } else if (name == "low_sun") {
    // A low sun from the camera's side: every cylinder casts a long, soft-edged shadow
    // across the ground behind it, beside the silhouette in the image.
    const double a = camera_azimuth + 2.0;
    l.sun_direction_W = Eigen::Vector3d(std::cos(a), std::sin(a), 0.45);
    l.shadows = true;
    l.sun_angular_radius = 0.01;
  } else if (name == "shadow_across") {
    // A low sun from beside the camera, 1.25 rad round from it: a post standing sunward
    // (shadow_post) casts a vertical shadow band across the target's lit side, a pixel
    // or two inside one silhouette edge and parallel to it.
    const double a = camera_azimuth + kShadowPostAzimuth;
    l.sun_direction_W = Eigen::Vector3d(std::cos(a), std::sin(a), 0.36);
    l.shadows = true;
    l.sun_angular_radius = 0.01;
  } else if (name == "backlit") {
    // The sun low behind the target: the side the camera sees gets only ambient light.
    const double a = camera_azimuth + M_PI;
    l.sun_direction_W = Eigen::Vector3d(std::cos(a), std::sin(a), 0.35);
    l.ambient *= 0.7;
  }
  return l;
}

}  // namespace

ImageSetSpec parse_image_set_spec(const std::string& yaml_text, const std::string& file) {
  return detail::parse_document(yaml_text, file, build_image_set_spec, &vision_file_readers());
}

ImageSetSpec load_image_set_spec(const std::string& path) {
  return parse_image_set_spec(detail::read_config_file(path, "image-set spec"), path);
}

namespace {

/// One combination of a group's lists.
struct ImageParams {
  double distance, offset, tilt, height, noise, blur, motion;
  std::string lighting, shading, encoding;
  int tag_turns, occluders, others;
};

/// The world, camera and degradations of one image (random choices from rng).
/// A wall behind the target (seen from direction `psi`) and two crates beside it.
void add_wall_and_crates(render::World& w, double target_radius, double psi, std::mt19937_64& rng) {
  // A distribution keeps no state between draws: the same values as the caller's would give.
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  const Eigen::Vector2d back = -Eigen::Vector2d(std::cos(psi), std::sin(psi));
  const Eigen::Vector2d side(-back.y(), back.x());
  const double far = target_radius + 2.5 + 3 * uni(rng);
  w.clutter.push_back({Eigen::Vector3d(far * back.x(), far * back.y(), 1.0), Eigen::Vector3d(0.2, 8.0, 2.0),
                       std::atan2(back.y(), back.x()), Eigen::Vector3d(0.70, 0.68, 0.62)});
  for (int sgn : {-1, 1}) {
    const Eigen::Vector2d c = (target_radius + 1.2 + uni(rng)) * (sgn * side) + 0.8 * back;
    w.clutter.push_back({Eigen::Vector3d(c.x(), c.y(), 0.3), Eigen::Vector3d(0.6, 0.6, 0.6), uni(rng) * M_PI,
                         Eigen::Vector3d(0.35, 0.45, 0.60)});
  }
}

ImageItem make_item(const ImageSetSpec& spec, const ImageGroup& g, const ImageParams& params, std::mt19937_64& rng) {
  const double hfov = spec.vision.mount.model.intrinsics.horizontal_fov();
  const double robot_r = spec.vision.robot.radius;
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  const double psi = 2 * M_PI * uni(rng);  // direction target -> camera
  const Eigen::Vector2d eye = params.distance * Eigen::Vector2d(std::cos(psi), std::sin(psi));
  const double bearing = psi + M_PI;
  const double yaw = bearing + params.offset * 0.5 * hfov;
  render::World w;
  w.target_present = g.target;
  w.target_radius = spec.target_radius;
  w.target_yaw = 2 * M_PI * uni(rng);
  w.target = spec.vision.target;
  w.sensor_offset = spec.sensor_offset;
  w.robot = spec.vision.robot;
  w.ground = spec.vision.ground;
  w.lighting = lighting_preset(params.lighting, spec.vision.lighting, psi, spec.vision.target.color);
  if (params.shading == "glossy") w.target.gloss = 1.0;
  if (params.tag_turns != 0) w.target.tags.quarter_turns.assign(w.target.tags.ids.size(), params.tag_turns);
  w.clutter = spec.vision.clutter;
  const Eigen::Vector2d heading(std::cos(yaw), std::sin(yaw));
  w.robot_poses.emplace_back(eye.x() - spec.sensor_offset * heading.x(), eye.y() - spec.sensor_offset * heading.y(),
                             yaw);
  auto free_spot = [&](const Eigen::Vector2d& p) {
    if ((p - eye).norm() < robot_r + 0.35) return false;
    if (g.target && p.norm() < spec.target_radius + robot_r + 0.1) return false;
    for (std::size_t j = 1; j < w.robot_poses.size(); ++j)
      if ((p - w.robot_poses[j].head<2>()).norm() < 2 * robot_r + 0.05) return false;
    return true;
  };
  // Occluders: part-way to a tangent point, pushed outwards so
  // they cover part of that silhouette edge.
  const render::Tangents tan = render::tangent_points(Eigen::Vector2d::Zero(), spec.target_radius, eye);
  for (int k = 0; k < params.occluders; ++k) {
    const Eigen::Vector2d tp = k % 2 == 0 ? tan.left : tan.right;
    for (int attempt = 0; attempt < 50; ++attempt) {
      const double f = 0.3 + 0.4 * uni(rng);
      const Eigen::Vector2d dir = (tp - eye).normalized();
      const Eigen::Vector2d out_normal = (k % 2 == 0 ? 1.0 : -1.0) * Eigen::Vector2d(-dir.y(), dir.x());
      const Eigen::Vector2d p = eye + f * (tp - eye) + (uni(rng) - 0.3) * robot_r * out_normal;
      if (free_spot(p)) {
        w.robot_poses.emplace_back(p.x(), p.y(), 2 * M_PI * uni(rng));
        break;
      }
    }
  }
  for (int k = 0; k < params.others; ++k)
    for (int attempt = 0; attempt < 100; ++attempt) {
      const double a = yaw + (uni(rng) - 0.5) * 0.85 * hfov;
      const double dist = 1.5 + 6.5 * uni(rng);
      const Eigen::Vector2d p = eye + dist * Eigen::Vector2d(std::cos(a), std::sin(a));
      if (free_spot(p)) {
        w.robot_poses.emplace_back(p.x(), p.y(), 2 * M_PI * uni(rng));
        break;
      }
    }
  if (g.clutter) add_wall_and_crates(w, spec.target_radius, psi, rng);
  render::CameraMount mount = spec.vision.mount;
  mount.height = params.height;
  mount.tilt = params.tilt;
  ImageItem item;
  item.group = g.name;
  item.scene = render::camera_view(w, 0, mount, 0.0);
  if (params.lighting == "shadow_across") item.scene.cylinders.push_back(shadow_post(psi));
  item.degradations = spec.vision.degradations;
  item.degradations.gaussian_noise = params.noise;
  item.degradations.defocus_px = params.blur;
  item.degradations.motion_blur_px = params.motion;
  item.degradations.motion_blur_angle = M_PI * uni(rng);
  if (params.encoding == "srgb") {
    item.degradations.srgb = true;
    item.degradations.gamma = 1.0;
  }
  item.seed = rng();
  item.params = {{"distance", params.distance},
                 {"image_offset", params.offset},
                 {"tilt", params.tilt},
                 {"camera_height", params.height},
                 {"noise", params.noise},
                 {"blur", params.blur},
                 {"motion_blur", params.motion},
                 {"lighting", params.lighting},
                 {"shading", params.shading},
                 {"encoding", params.encoding},
                 {"tag_turns", params.tag_turns},
                 {"occluders", params.occluders},
                 {"robots_in_view", params.others},
                 {"target", g.target},
                 {"clutter", g.clutter}};
  return item;
}

}  // namespace

namespace {

/// The sizes of a group's Cartesian product, in the order the lists are declared.
std::array<std::size_t, 14> product_sizes(const ImageGroup& g) {
  return {g.distance.size(),       g.image_offset.size(),
          g.tilt.size(),           g.camera_height.size(),
          g.noise.size(),          g.blur.size(),
          g.motion_blur.size(),    g.lighting.size(),
          g.shading.size(),        g.encoding.size(),
          g.tag_turns.size(),      g.occluders.size(),
          g.robots_in_view.size(), static_cast<std::size_t>(g.count)};
}

}  // namespace

std::size_t image_set_size(const ImageSetSpec& spec) {
  constexpr std::size_t kMax = std::numeric_limits<std::size_t>::max();
  std::size_t total = 0;
  for (const ImageGroup& g : spec.groups) {
    std::size_t n = 1;
    for (std::size_t s : product_sizes(g)) n = (s != 0 && n > kMax / s) ? kMax : n * s;
    total = total > kMax - n ? kMax : total + n;
  }
  return total;
}

void for_each_image_item(const ImageSetSpec& spec, std::size_t limit,
                         const std::function<bool(std::size_t, const ImageItem&)>& visit) {
  std::size_t produced = 0;
  for (std::size_t gi = 0; gi < spec.groups.size(); ++gi) {
    const ImageGroup& g = spec.groups[gi];
    // The Cartesian product, the last list varying fastest. Each image's random choices
    // come from its own seed, so an image is the same however many are made before it.
    const std::array<std::size_t, 14> sizes = product_sizes(g);
    std::array<std::size_t, 14> at{};
    for (std::size_t index = 0;; ++index) {
      if (produced >= limit) return;
      const ImageParams params{g.distance[at[0]],       g.image_offset[at[1]], g.tilt[at[2]],
                               g.camera_height[at[3]],  g.noise[at[4]],        g.blur[at[5]],
                               g.motion_blur[at[6]],    g.lighting[at[7]],     g.shading[at[8]],
                               g.encoding[at[9]],       g.tag_turns[at[10]],   g.occluders[at[11]],
                               g.robots_in_view[at[12]]};
      std::mt19937_64 rng(spec.seed * 1000003ull + gi * 7919ull + index);
      if (!visit(produced++, make_item(spec, g, params, rng))) return;
      int k = static_cast<int>(sizes.size()) - 1;
      while (k >= 0 && ++at[static_cast<std::size_t>(k)] == sizes[static_cast<std::size_t>(k)])
        at[static_cast<std::size_t>(k--)] = 0;
      if (k < 0) break;
    }
  }
}

std::vector<ImageItem> expand_image_set(const ImageSetSpec& spec) {
  std::vector<ImageItem> items;
  for_each_image_item(spec, std::numeric_limits<std::size_t>::max(), [&items](std::size_t, const ImageItem& item) {
    items.push_back(item);
    return true;
  });
  return items;
}

nlohmann::json image_set_header(const std::string& name, const nlohmann::json& extra) {
  nlohmann::json h = {{"format", "enclose-image-set"}, {"version", 1}, {"name", name}};
  for (auto it = extra.begin(); it != extra.end(); ++it) h[it.key()] = it.value();
  return h;
}

namespace {

nlohmann::json vec(const Eigen::VectorXd& v) {
  nlohmann::json a = nlohmann::json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v[i]);
  return a;
}

/// A pose as its 4 x 4 matrix's rows.
nlohmann::json matrix_rows(const Eigen::Isometry3d& T) {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) rows.push_back(vec(T.matrix().row(r).transpose()));
  return rows;
}

nlohmann::json edge_json(const render::EdgeTruth& e) {
  return {{"bottom_W", vec(e.bottom_W)},
          {"top_W", vec(e.top_W)},
          {"azimuth_W", e.azimuth_W},
          {"line_px", vec(e.line_px)},
          {"visible_fraction", e.visible_fraction}};
}

}  // namespace

nlohmann::json image_record(const render::Scene& scene, const render::GroundTruth& t) {
  const perception::CameraModel& m = scene.camera.model;
  const nlohmann::json T_rows = matrix_rows(scene.camera.T_WC);
  nlohmann::json rec;
  rec["camera"] = {{"width", m.intrinsics.width},
                   {"height", m.intrinsics.height},
                   {"fx", m.intrinsics.fx},
                   {"fy", m.intrinsics.fy},
                   {"cx", m.intrinsics.cx},
                   {"cy", m.intrinsics.cy},
                   {"distortion", m.distortion.coefficients()},
                   {"T_WC", T_rows},
                   {"position_W", vec(scene.camera.T_WC.translation())},
                   {"yaw", t.camera_yaw},
                   {"tilt", t.camera_tilt}};
  // plumb_bob, the default, is left unsaid (the labels of earlier sets read the same).
  if (m.distortion.model != perception::DistortionModel::plumb_bob)
    rec["camera"]["distortion_model"] = perception::to_string(m.distortion.model);
  nlohmann::json objects = nlohmann::json::array();
  for (const render::Cylinder& c : scene.cylinders) {
    nlohmann::json o = {{"object_id", c.object_id},    {"kind", object_kind(c.object_id)},
                        {"center_W", vec(c.center_W)}, {"radius", c.radius},
                        {"height", c.height},          {"tag_ids", c.tags.ids},
                        {"tag_size", c.tags.size},     {"tag_center_height", c.tags.center_height}};
    // A matte side, the default, is left unsaid (earlier sets' labels read the same).
    if (c.gloss > 0) {
      o["rim_reflectance"] = perception::coat_rim_reflectance(c.gloss, c.fresnel_f0);
      o["coat_f0"] = c.fresnel_f0;
    }
    objects.push_back(o);
  }
  rec["objects"] = objects;
  nlohmann::json truth = {{"target_present", t.target_present}};
  if (t.target_present) {
    truth["phi_W"] = t.phi_W;
    truth["phi_C"] = t.phi_C;
    truth["beta"] = t.beta;
    truth["rho"] = t.rho;
    truth["left"] = edge_json(t.left);
    truth["right"] = edge_json(t.right);
    truth["visible_fraction"] = t.visible_fraction;
    truth["occluding_robots"] = t.occluding_robots;
  }
  nlohmann::json tags = nlohmann::json::array();
  for (const render::TagTruth& g : t.tags) {
    nlohmann::json corners = nlohmann::json::array();
    for (const auto& c : g.corners_px) corners.push_back(vec(c));
    tags.push_back({{"id", g.id},
                    {"object_id", g.object_id},
                    {"corners_px", corners},
                    {"center_px", vec(g.center_px)},
                    {"view_angle", g.view_angle}});
  }
  truth["tags"] = tags;
  rec["truth"] = truth;
  return rec;
}

nlohmann::json scene_record(const render::Scene& scene) {
  const nlohmann::json T_rows = matrix_rows(scene.camera.T_WC);
  const perception::Intrinsics& k = scene.camera.model.intrinsics;
  const render::Lighting& l = scene.lighting;
  nlohmann::json rec;
  rec["camera"] = {{"width", k.width},
                   {"height", k.height},
                   {"fx", k.fx},
                   {"fy", k.fy},
                   {"cx", k.cx},
                   {"cy", k.cy},
                   {"T_WC", T_rows},
                   {"near", scene.camera.near_m},
                   {"far", scene.camera.far_m}};
  rec["lighting"] = {{"sun_direction_W", vec(l.sun_direction_W.normalized())},
                     {"sun", l.sun},
                     {"ambient", l.ambient},
                     {"shadows", l.shadows},
                     {"sun_angular_radius", l.sun_angular_radius},
                     {"background", vec(l.background)}};
  rec["ground"] = {{"visible", scene.ground.visible},
                   {"tile_size", scene.ground.tile_size},
                   {"color_a", vec(scene.ground.color_a)},
                   {"color_b", vec(scene.ground.color_b)}};
  nlohmann::json cylinders = nlohmann::json::array();
  for (const render::Cylinder& c : scene.cylinders) {
    std::vector<int> turns;
    for (std::size_t i = 0; i < c.tags.ids.size(); ++i) turns.push_back(c.tags.turns_of(i));
    cylinders.push_back({{"object_id", c.object_id},
                         {"kind", object_kind(c.object_id)},
                         {"center_W", vec(c.center_W)},
                         {"radius", c.radius},
                         {"height", c.height},
                         {"side_color", vec(c.side_color)},
                         {"top_color", vec(c.top_color)},
                         {"gloss", c.gloss},
                         {"fresnel_f0", c.fresnel_f0},
                         {"tags",
                          {{"ids", c.tags.ids},
                           {"size", c.tags.size},
                           {"center_height", c.tags.center_height},
                           {"phase", c.tags.phase},
                           {"quarter_turns", turns},
                           {"cells", render::kTagCells},
                           {"black_cells", render::kTagBlackCells}}}});
  }
  rec["cylinders"] = cylinders;
  nlohmann::json boxes = nlohmann::json::array();
  for (const render::Box& b : scene.boxes)
    boxes.push_back({{"center_W", vec(b.center_W)}, {"size", vec(b.size)}, {"yaw", b.yaw}, {"color", vec(b.color)}});
  rec["boxes"] = boxes;
  return rec;
}

}  // namespace enclose::sim
