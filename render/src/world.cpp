#include "enclose/render/world.hpp"
#include "enclose/perception/angles.hpp"

#include <cmath>

namespace enclose::render {

namespace {

Eigen::Vector2d sensor_point(const World& w, int robot) {
  const Eigen::Vector3d& q = w.robot_poses.at(static_cast<std::size_t>(robot));
  return q.head<2>() + w.sensor_offset * Eigen::Vector2d(std::cos(q.z()), std::sin(q.z()));
}

}  // namespace

std::vector<int> robot_tag_ids(const RobotAppearance& look, int robot) {
  std::vector<int> ids;
  ids.reserve(static_cast<std::size_t>(std::max(0, look.tags_per_robot)));
  for (int k = 0; k < look.tags_per_robot; ++k) ids.push_back(look.first_tag_id + robot * look.tags_per_robot + k);
  return ids;
}

double pan_towards_target(const World& w, int robot) {
  const Eigen::Vector2d to = w.target_center_W - sensor_point(w, robot);
  const double pan = std::atan2(to.y(), to.x()) - w.robot_poses.at(static_cast<std::size_t>(robot)).z();
  return perception::wrap_pi(pan);
}

Scene camera_view(const World& w, int robot, const CameraMount& mount, double pan_rad) {
  Scene s;
  s.camera.model = mount.model;
  s.camera.near_m = mount.near_m;
  s.camera.far_m = mount.far_m;
  const double yaw = w.robot_poses.at(static_cast<std::size_t>(robot)).z() + pan_rad;
  s.camera.T_WC = perception::camera_to_world(sensor_point(w, robot), mount.height, yaw, mount.tilt);
  s.lighting = w.lighting;
  s.ground = w.ground;
  s.boxes = w.clutter;
  if (w.target_present) {
    Cylinder t;
    t.object_id = -1;
    t.center_W = w.target_center_W;
    t.radius = w.target_radius;
    t.height = w.target.height;
    t.side_color = w.target.color;
    t.top_color = w.target.top_color;
    t.tags = w.target.tags;
    t.gloss = w.target.gloss;
    t.fresnel_f0 = w.target.fresnel_f0;
    t.tags.phase += w.target_yaw;
    s.cylinders.push_back(t);
  }
  for (int j = 0; j < static_cast<int>(w.robot_poses.size()); ++j) {
    if (j == robot) continue;
    Cylinder c;
    c.object_id = j;
    c.center_W = w.robot_poses[static_cast<std::size_t>(j)].head<2>();
    c.radius = w.robot.radius;
    c.height = w.robot.height;
    c.side_color = w.robot.color;
    c.top_color = w.robot.top_color;
    c.tags.ids = robot_tag_ids(w.robot, j);
    c.tags.size = w.robot.tag_size;
    c.tags.center_height = w.robot.tag_center_height;
    c.tags.phase = w.robot_poses[static_cast<std::size_t>(j)].z();
    s.cylinders.push_back(c);
  }
  return s;
}

}  // namespace enclose::render
