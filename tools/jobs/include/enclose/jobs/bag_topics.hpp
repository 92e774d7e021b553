#pragma once
// What the bags enclose writes have in common (footage make --format mcap, run --bag): the
// topics' types with their schemas, headers, and the TF of a robot and its pan-tilt camera.
#include <cmath>
#include <string>
#include <vector>

#include "enclose/io/mcap.hpp"
#include "enclose/io/ros_messages.hpp"
#include "enclose/jobs/output_files.hpp"

namespace enclose::jobs {

inline io::RosHeader ros_header(std::int64_t ns, const std::string& frame_id) {
  io::RosHeader h;
  h.stamp.sec = static_cast<std::int32_t>(ns / 1000000000);
  h.stamp.nanosec = static_cast<std::uint32_t>(ns % 1000000000);
  h.frame_id = frame_id;
  return h;
}

/// A topic of `type` (its ros2msg schema recorded with it).
inline std::uint16_t bag_channel(io::McapWriter& bag, const std::string& topic, const std::string& type) {
  return bag.add_channel(topic, bag.add_schema(type, "ros2msg", io::ros2msg_definition(type)), "cdr");
}

/// One message; a failed write (a full disk) is an OutputError: exit 1, what was
/// written before stays readable.
inline void bag_write(io::McapWriter& bag, std::uint16_t channel, std::int64_t ns,
                      const std::vector<std::uint8_t>& data) {
  try {
    bag.write(channel, static_cast<std::uint64_t>(ns), data.data(), data.size());
  } catch (const io::BagError& e) { throw OutputError(e.what()); }
}

/// odom -> ROBOT/base_link (position, heading) and ROBOT/base_link -> ROBOT/camera_optical:
/// the optical frame (z forward, x right, y down) on a pan-tilt head, pan about the body's
/// z and tilt (positive down) about its y, at `offset` on the body.
inline std::vector<io::RosTransform> robot_transforms(std::int64_t ns, const std::string& robot, double x, double y,
                                                      double heading, double pan, double tilt,
                                                      const Eigen::Vector3d& offset) {
  Eigen::Matrix3d optical_axes;
  optical_axes << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  io::RosTransform base, camera;
  base.header = ros_header(ns, "odom");
  base.child_frame_id = robot + "/base_link";
  base.translation = Eigen::Vector3d(x, y, 0);
  base.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(heading, Eigen::Vector3d::UnitZ()));
  camera.header = ros_header(ns, robot + "/base_link");
  camera.child_frame_id = robot + "/camera_optical";
  camera.translation = offset;
  camera.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(pan, Eigen::Vector3d::UnitZ()) *
                                       Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitY()) * optical_axes);
  return {base, camera};
}

inline io::RosOdometry robot_odometry(const io::RosTransform& base) {
  io::RosOdometry odom;
  odom.header = base.header;
  odom.child_frame_id = base.child_frame_id;
  odom.position = base.translation;
  odom.orientation = base.rotation;
  return odom;
}

}  // namespace enclose::jobs
