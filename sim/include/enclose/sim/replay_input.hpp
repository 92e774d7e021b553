#pragma once
/// @file
/// What `enclose replay` reads, opened for replay_footage: the footage (a video, an image
/// folder, a ROS 2 or ROS 1 bag), the camera it was taken with (a calibration file, else
/// the bag's CameraInfo) checked against it, the camera's pose (telemetry, or the bag's TF
/// or odometry), and the open-loop controller. For programs that replay footage without the
/// CLI; the errors name the replay command's flags, which these fields are.

#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "enclose/io/bag.hpp"
#include "enclose/io/frame_source.hpp"
#include "enclose/perception/camera.hpp"
#include "enclose/sim/replay.hpp"

namespace enclose::sim {

struct ReplayInput {
  std::string footage;       ///< a video file, a folder of PNG/JPEG images, or a bag
  std::string calib;         ///< --calib: calibration file (empty: the bag's CameraInfo)
  std::string calib_camera;  ///< --calib-camera: which camera of a Kalibr camchain
  std::string telemetry;     ///< --telemetry: CSV of time, pan, heading [, tilt, x, y]
  std::string times;         ///< --times: an image folder's times
  double fps = 0;            ///< --fps: an image folder's frame rate (or a video's, overridden)
  /// A bag's topics and TF frames (--image-topic, --camera-info-topic, --odom-topic,
  /// --tf-frames); refused for footage that is not a bag.
  io::BagFootageOptions bag;
};

struct OpenedFootage {
  std::unique_ptr<io::FrameSource> source;  ///< with the telemetry's camera pose where given
  const io::BagFrameSource* bag = nullptr;  ///< where the footage is a bag: its topics, pose source, warnings
  perception::CameraModel camera;
  std::string calibration_name;  ///< where the camera came from, in words
  nlohmann::json camera_source;  ///< the same, as summary.json's camera records it
};

/// Opens `input`. Throws std::invalid_argument for options that do not go together (a bag's
/// topic for a video, --calib-camera without --calib, no --calib for footage that is not a
/// bag), std::runtime_error (or io's errors) for footage or files that cannot be read, a bag
/// without CameraInfo and no --calib, or a calibration whose image size is not the footage's.
OpenedFootage open_replay_input(const ReplayInput& input);

/// --controller SCENARIO --robot I [--neighbour measurements.csv]: robot I's law, open loop;
/// none where `scenario` is empty. Throws std::runtime_error for --robot or --neighbour
/// without --controller, --controller without --robot, or a law that cannot run open loop.
std::optional<OpenLoopController> open_loop_controller(const std::string& scenario, int robot,
                                                       const std::string& neighbour);

}  // namespace enclose::sim
