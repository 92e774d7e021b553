#include "enclose/sim/replay_input.hpp"

#include <stdexcept>
#include <utility>

#include "enclose/io/calibration.hpp"
#include "enclose/io/telemetry.hpp"
#include "enclose/sim/scenario.hpp"
#include "enclose/sim/vision_readers.hpp"

namespace enclose::sim {
namespace {

/// A bag's own options are refused for footage that is not a bag, by the flag's name.
void check_no_bag_options(const ReplayInput& input) {
  const io::BagFootageOptions& b = input.bag;
  for (const auto& [flag, given] : {std::pair<const char*, bool>{"--image-topic", !b.image_topic.empty()},
                                    {"--camera-info-topic", !b.camera_info_topic.empty()},
                                    {"--odom-topic", !b.odom_topic.empty()},
                                    {"--tf-frames", !b.tf_world.empty() || !b.tf_camera.empty()}})
    if (given) throw std::invalid_argument(std::string(flag) + ": goes with a bag, not " + input.footage);
}

}  // namespace

OpenedFootage open_replay_input(const ReplayInput& input) {
  if (!input.calib_camera.empty() && input.calib.empty())
    throw std::invalid_argument("--calib-camera '" + input.calib_camera + "': goes with --calib");
  OpenedFootage out;
  if (!input.calib.empty()) out.camera = io::load_calibration(input.calib, input.calib_camera);
  out.calibration_name = input.calib;
  out.camera_source = {{"file", input.calib}};
  if (!input.calib_camera.empty()) out.camera_source["camera"] = input.calib_camera;
  if (io::is_bag(input.footage)) {
    auto bag = std::make_unique<io::BagFrameSource>(input.footage, input.bag);
    out.bag = bag.get();
    if (input.calib.empty()) {
      if (!bag->camera_info())
        throw std::runtime_error(input.footage + ": topic " + bag->image_topic() +
                                 ": the bag has no CameraInfo for it; give the calibration with --calib");
      out.camera = *bag->camera_info();
      out.calibration_name = input.footage + " " + bag->camera_info_topic();
      out.camera_source = {{"bag", input.footage}, {"camera_info_topic", bag->camera_info_topic()}};
    }
    out.source = std::move(bag);
  } else {
    check_no_bag_options(input);
    if (input.calib.empty()) throw std::invalid_argument("--calib is required (the footage is not a bag)");
    out.source = io::open_footage(input.footage, input.fps, input.times);
  }
  const perception::Intrinsics& K = out.camera.intrinsics;
  const cv::Size size = out.source->size();
  if (size != cv::Size(K.width, K.height))
    throw std::runtime_error(out.calibration_name + ": image size " + std::to_string(K.width) + "x" +
                             std::to_string(K.height) + " differs from the footage's " + std::to_string(size.width) +
                             "x" + std::to_string(size.height) + " (" + out.source->name() + ")");
  if (!input.telemetry.empty())
    out.source = std::make_unique<io::WithTelemetry>(std::move(out.source), io::load_telemetry(input.telemetry));
  return out;
}

std::optional<OpenLoopController> open_loop_controller(const std::string& scenario, int robot,
                                                       const std::string& neighbour) {
  if (scenario.empty()) {
    if (robot != 0 || !neighbour.empty()) throw std::runtime_error("--robot and --neighbour go with --controller");
    return std::nullopt;
  }
  if (robot == 0)
    throw std::runtime_error("--controller " + scenario +
                             ": needs --robot I, the robot (1-based) whose law runs on the footage");
  OpenLoopController c{load_scenario(scenario, {}, vision_file_readers()), robot, std::nullopt};
  check_controller(c);
  if (!neighbour.empty()) c.neighbour = read_bearing_track(neighbour);
  return c;
}

}  // namespace enclose::sim
