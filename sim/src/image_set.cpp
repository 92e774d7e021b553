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
#include "yaml_reader.hpp"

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
using detail::show;

template <typename T>
std::vector<T> list(const Reader& r, const YAML::Node& map, const std::string& path, const char* key,
                    std::vector<T> fallback) {
  const YAML::Node n = map[key];
  if (!n.IsDefined()) return fallback;
  const std::string p = Reader::join(path, key);
  YAML::Node seq = n.IsSequence() ? n : YAML::Node(YAML::NodeType::Sequence);
  if (!n.IsSequence()) seq.push_back(n);
  if (seq.size() == 0) r.fail(p, show(n), "must not be empty");
  std::vector<T> out;
  for (std::size_t i = 0; i < seq.size(); ++i) {
    const std::string pi = p + "[" + std::to_string(i) + "]";
    if constexpr (std::is_same_v<T, std::string>) {
      if (!seq[i].IsScalar()) r.fail(pi, show(seq[i]), "must be a name");
      out.push_back(seq[i].Scalar());
    } else {
      const double v = r.number(seq[i], pi);
      if constexpr (std::is_same_v<T, int>) {
        if (v != std::floor(v) || v < 0 || v > 8) r.fail(pi, show(seq[i]), "must be an integer in 0..8");
        out.push_back(static_cast<int>(v));
      } else {
        out.push_back(v);
      }
    }
  }
  return out;
}

void check_all(const Reader& r, const std::string& path, const std::vector<double>& v, double lo, double hi,
               const std::string& rule) {
  for (std::size_t i = 0; i < v.size(); ++i)
    if (!(v[i] >= lo && v[i] <= hi)) r.fail(path + "[" + std::to_string(i) + "]", num_str(v[i]), rule);
}

ImageGroup read_group(const Reader& r, const YAML::Node& n, const std::string& p, const ImageSetSpec& spec) {
  r.allow_only(n, p,
               {"name", "count", "distance", "image_offset", "tilt", "camera_height", "noise", "blur", "motion_blur",
                "lighting", "shading", "encoding", "tag_turns", "occluders", "robots_in_view", "target", "clutter"});
  ImageGroup g;
  g.name = r.text(n, p, "name", "group");
  const double count = r.number(n, p, "count", 1);
  if (count != std::floor(count) || count < 1 || count > 10000)
    r.fail(p + ".count", num_str(count), "must be an integer in 1..10000");
  g.count = static_cast<int>(count);
  g.distance = list<double>(r, n, p, "distance", g.distance);
  const double min_distance = spec.target_radius + spec.vision.robot.radius;
  for (std::size_t i = 0; i < g.distance.size(); ++i)
    if (!(g.distance[i] > min_distance && g.distance[i] < 0.5 * spec.vision.mount.far_m))
      r.fail(p + ".distance[" + std::to_string(i) + "]", num_str(g.distance[i]),
             "the camera must stand outside the target: distance > target_radius + robot radius (" +
                 num_str(min_distance) + " m) and within half the far plane");
  g.image_offset = list<double>(r, n, p, "image_offset", g.image_offset);
  check_all(r, p + ".image_offset", g.image_offset, -1.5, 1.5, "must be in [-1.5, 1.5] (fractions of half the hfov)");
  g.tilt = list<double>(r, n, p, "tilt", g.tilt);
  check_all(r, p + ".tilt", g.tilt, -1.2, 1.2, "must be within +-1.2 rad");
  g.camera_height = list<double>(r, n, p, "camera_height", g.camera_height);
  check_all(r, p + ".camera_height", g.camera_height, 0.01, 50, "must be in (0, 50] m");
  g.noise = list<double>(r, n, p, "noise", g.noise);
  check_all(r, p + ".noise", g.noise, 0, 1, "must be in [0, 1] (fraction of full scale)");
  g.blur = list<double>(r, n, p, "blur", g.blur);
  check_all(r, p + ".blur", g.blur, 0, 50, "must be in [0, 50] px");
  g.motion_blur = list<double>(r, n, p, "motion_blur", g.motion_blur);
  check_all(r, p + ".motion_blur", g.motion_blur, 0, 100, "must be in [0, 100] px");
  g.lighting = list<std::string>(r, n, p, "lighting", g.lighting);
  for (std::size_t i = 0; i < g.lighting.size(); ++i)
    if (g.lighting[i] != "normal" && g.lighting[i] != "dim" && g.lighting[i] != "backlit" &&
        g.lighting[i] != "flat_sky" && g.lighting[i] != "low_sun" && g.lighting[i] != "shadow_across")
      r.fail(p + ".lighting[" + std::to_string(i) + "]", "'" + g.lighting[i] + "'",
             "must be normal, dim, backlit, flat_sky, low_sun or shadow_across");
  auto names = [&](const char* key, std::vector<std::string> fallback, const std::vector<std::string>& allowed,
                   const char* rule) {
    std::vector<std::string> v = list<std::string>(r, n, p, key, std::move(fallback));
    for (std::size_t i = 0; i < v.size(); ++i)
      if (std::find(allowed.begin(), allowed.end(), v[i]) == allowed.end())
        r.fail(p + "." + key + "[" + std::to_string(i) + "]", "'" + v[i] + "'", rule);
    return v;
  };
  g.shading = names("shading", g.shading, {"matte", "glossy"}, "must be matte or glossy");
  g.encoding = names("encoding", g.encoding, {"linear", "srgb"}, "must be linear or srgb");
  g.tag_turns = list<int>(r, n, p, "tag_turns", g.tag_turns);
  for (std::size_t i = 0; i < g.tag_turns.size(); ++i)
    if (g.tag_turns[i] > 3)
      r.fail(p + ".tag_turns[" + std::to_string(i) + "]", num_str(g.tag_turns[i]), "must be 0..3");
  g.occluders = list<int>(r, n, p, "occluders", g.occluders);
  g.robots_in_view = list<int>(r, n, p, "robots_in_view", g.robots_in_view);
  g.target = r.boolean(n, p, "target", true);
  g.clutter = r.boolean(n, p, "clutter", false);
  return g;
}

ImageSetSpec build_spec(const YAML::Node& root, const Reader& r) {
  r.allow_only(root, "", {"name", "seed", "target_radius", "sensor_offset", "color", "camera", "scene", "groups"});
  ImageSetSpec s;
  s.source_file = r.file();
  s.name = r.text(root, "", "name", s.name);
  const double seed = r.number(root, "", "seed", 1);
  // Seeds are integers a double holds exactly (up to 2^53), so they also convert safely.
  if (seed != std::floor(seed) || seed < 0 || seed > 9007199254740992.0)
    r.fail("seed", num_str(seed), "must be an integer 0 .. 2^53");
  s.seed = static_cast<std::uint64_t>(seed);
  s.target_radius = r.number(root, "", "target_radius", s.target_radius);
  if (!(s.target_radius > 0)) r.fail("target_radius", num_str(s.target_radius), "must be > 0 m");
  s.sensor_offset = r.number(root, "", "sensor_offset", s.sensor_offset);
  s.color = r.boolean(root, "", "color", true);
  s.vision = detail::read_vision(r, root);
  const YAML::Node groups = root["groups"];
  if (!groups.IsDefined() || !groups.IsSequence() || groups.size() == 0)
    r.fail("groups", show(groups), "must be a non-empty list of image groups");
  for (std::size_t i = 0; i < groups.size(); ++i)
    s.groups.push_back(read_group(r, groups[i], "groups[" + std::to_string(i) + "]", s));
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
  return detail::parse_document(yaml_text, file, build_spec, &vision_file_readers());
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
    if (c.gloss > 0) o["rim_reflectance"] = perception::coat_rim_reflectance(c.gloss, c.fresnel_f0);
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
