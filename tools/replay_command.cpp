// enclose replay FOOTAGE [--calib CAMERA.yaml]: perception on recorded footage, and
// optionally the commands one robot's law would issue from it (open loop). The replay and
// its folder are the job's (enclose/jobs/replay.hpp); this file turns the flags into its
// config.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "commands.hpp"
#include "output_files.hpp"
#include "enclose/config/input_checks.hpp"
#include "enclose/jobs/replay.hpp"
#include "enclose/sim/replay_config.hpp"
#include "enclose/sim/replay_input.hpp"

namespace fs = std::filesystem;

namespace enclose::tools {
namespace {

struct ReplayFlags {
  /// What the replay measures: the flags are bound to its fields (those given as text,
  /// the tags, methods and --tf-frames, are parsed into it by replay_config()).
  sim::ReplayConfig config;
  std::string config_file;  ///< --config replay.yaml: all of `config` from a file instead
  std::string out = "replay", target_tags, method = "area";
  std::string tf_frames, transfer = "linear", coding = "auto";
  int threads = 0;
  bool no_video = false, strict = false, no_plots = false;
};

/// The options that say what a replay measures: given with --config, they are refused
/// (the file says it), not merged.
const char* const kMeasurementOptions[] = {
    "footage",           "--calib",         "--calib-camera",  "--image-topic", "--camera-info-topic",
    "--odom-topic",      "--tf-frames",     "--telemetry",     "--fps",         "--times",
    "--target-tags",     "--target-radius", "--target-height", "--tag-size",    "--tag-height",
    "--rim-reflectance", "--edge-method",   "--transfer",      "--coding",      "--first-look-every",
    "--controller",      "--robot",         "--neighbour"};

/// The footage, its camera and the camera's pose.
void add_input_flags(CLI::App* cmd, ReplayFlags& flags) {
  cmd->add_option("footage", flags.config.input.footage,
                  "A video file, a folder of PNG/JPEG images, or a ROS 2 bag (a rosbag2 folder, a .mcap or .db3 file); "
                  "required unless --config gives it");
  cmd->add_option("--calib", flags.config.input.calib,
                  "Camera calibration (ROS camera_info or OpenCV FileStorage YAML); a bag's CameraInfo when absent");
  cmd->add_option("--calib-camera", flags.config.input.calib_camera,
                  "With --calib: which camera of a Kalibr camchain (cam0, cam1, ...; default cam0)");
  cmd->add_option("--image-topic", flags.config.input.bag.image_topic,
                  "Bag: the image topic (default: the bag's only one)");
  cmd->add_option("--camera-info-topic", flags.config.input.bag.camera_info_topic,
                  "Bag: the CameraInfo topic (default: the image topic's sibling camera_info, or the only one)");
  cmd->add_option("--odom-topic", flags.config.input.bag.odom_topic,
                  "Bag: nav_msgs/msg/Odometry giving the robot's heading");
  cmd->add_option("--tf-frames", flags.tf_frames,
                  "Bag: WORLD[:CAMERA], the camera's optical frame (default: the images' frame_id) in WORLD from "
                  "/tf and /tf_static, interpolated to each image's stamp (default: the root of the camera frame's "
                  "tree where the bag's TF holds it; 'none': ignore TF)");
  cmd->add_option("--telemetry", flags.config.input.telemetry,
                  "CSV: time, pan, heading [, tilt, x, y] (datasets/README.md)");
  cmd->add_option("--fps", flags.config.input.fps, "Frame rate of an image folder (or override a video's)")
      ->check(finite_in(0, 1000, true, "Hz"));
  cmd->add_option("--times", flags.config.input.times,
                  "Image folder: a file of one time [s] per image, per line; or 'stamps': each image's name is its "
                  "time (nanoseconds when 16+ digits, else seconds)");
}

/// The target and how its edges are read.
void add_perception_flags(CLI::App* cmd, ReplayFlags& flags) {
  cmd->add_option("--target-tags", flags.target_tags, "Target tag ids, comma-separated (default 0-5)");
  cmd->add_option("--target-radius", flags.config.target.radius, "r0 [m]")->check(finite_in(0, 1000, true, "m"));
  cmd->add_option("--target-height", flags.config.target.height, "[m]")->check(finite_in(0, 1000, true, "m"));
  cmd->add_option("--tag-size", flags.config.target.tag_size, "Black-square edge of the target's tags [m]")
      ->check(finite_in(0, 100, true, "m"));
  cmd->add_option("--tag-height", flags.config.target.tag_center_height, "Height of the tags' centres [m]")
      ->check(finite_in(0, 1000, false, "m"));
  cmd->add_option("--rim-reflectance", flags.config.target.rim_reflectance,
                  "The target's clear coat: the fraction of the environment it mirrors at grazing incidence, 0 "
                  "(matte) to 1 (a smooth coat)")
      ->check(finite_in(0, 1));
  cmd->add_option("--edge-method", flags.method,
                  "Edge method: canny, gradient, area or model (measurement.edge_method)");
  cmd->add_option("--transfer", flags.transfer,
                  "How the footage encodes light: linear, or srgb (most cameras' and video codecs' curve); edges "
                  "are located in linear light");
  cmd->add_option("--coding", flags.coding,
                  "How the footage's pixels were coded: lossy (a video codec, JPEG: ringing beside edges, colour at "
                  "half resolution), lossless (a camera's raw frames, PNG), or auto (from the container: a video "
                  "or DCT-coded JPEG is lossy); the edge refinements that need exact pixels stand down on lossy ones")
      ->check(CLI::IsMember({"auto", "lossy", "lossless"}));
}

/// Outputs, threads, the tag search's schedule, the open-loop controller.
void add_replay_run_flags(CLI::App* cmd, ReplayFlags& flags) {
  cmd->add_option("--out", flags.out,
                  "Output folder (default: runs/<footage name>_replay; an earlier replay's files there are removed "
                  "first)");
  cmd->add_flag("--no-video", flags.no_video, "skip annotated.mp4");
  cmd->add_flag("--no-plots", flags.no_plots, "skip measurements.png");
  cmd->add_flag("--strict", flags.strict,
                "exit 3 when the footage ends before the frames its container announces (a truncated video)");
  cmd->add_option("--threads", flags.threads,
                  "Perception threads for the frames no track chains (acquiring); the measurements are the same for "
                  "any number (0: the machine's cores)")
      ->check(integer_in(0, 64));
  cmd->add_option("--first-look-every", flags.config.first_look_every,
                  "Acquiring, a complete tag search (the first look) every this many frames and a coarse one between; "
                  "a coarse one the next first look overturns is looked at again (1: a first look on every frame)")
      ->check(integer_in(1, 1000));
  cmd->add_option("--controller", flags.config.controller, "Scenario whose law to run open loop on the measurements");
  cmd->add_option("--robot", flags.config.robot, "With --controller: which robot's law (1-based)")
      ->check(integer_in(1, 1000, "1-based"));
  cmd->add_option("--neighbour", flags.config.neighbour,
                  "With --controller: measurements.csv of robot I+1 (else from the scenario)");
}

/// What the replay measures: --config's file, else the flags, their text parsed (the tags,
/// the methods, --tf-frames WORLD[:CAMERA]).
sim::ReplayConfig replay_config(const ReplayFlags& flags) {
  if (!flags.config_file.empty()) return sim::load_replay_config(flags.config_file);
  sim::ReplayConfig c = flags.config;
  if (c.input.footage.empty())
    throw std::invalid_argument("footage: required: a video, a folder of images or a bag (or --config replay.yaml)");
  if (!flags.tf_frames.empty()) {
    const std::size_t colon = flags.tf_frames.find(':');
    c.input.bag.tf_world = flags.tf_frames.substr(0, colon);
    if (colon != std::string::npos) c.input.bag.tf_camera = flags.tf_frames.substr(colon + 1);
    if (c.input.bag.tf_world.empty())
      throw std::invalid_argument("--tf-frames '" + flags.tf_frames + "': WORLD[:CAMERA]");
  }
  if (!flags.target_tags.empty()) c.target.tag_ids = parse_tag_ids(flags.target_tags, "--target-tags");
  c.edge_method = parse_for("--edge-method", [&] { return perception::parse_edge_method(flags.method); });
  c.transfer = parse_for("--transfer", [&] { return perception::parse_transfer(flags.transfer); });
  if (flags.coding != "auto")
    c.coding = flags.coding == "lossy" ? sim::ReplayConfig::Coding::lossy : sim::ReplayConfig::Coding::lossless;
  return c;
}

int run_replay(const ReplayFlags& flags) {
  const sim::ReplayConfig config = replay_config(flags);
  jobs::ReplayRun run;
  run.out = flags.out;
  run.threads = flags.threads;
  run.video = !flags.no_video;
  run.plots = !flags.no_plots;
  const StopSignals stop;
  const jobs::ReplayReport report = jobs::replay(config, run, stop.flag());
  const sim::ReplaySummary& result = report.summary;
  std::cout << "replayed " << result.frames << " frames: " << result.valid << " valid (" << std::fixed
            << std::setprecision(1) << 100.0 * result.valid / std::max<std::size_t>(1, result.frames) << "%), "
            << std::setprecision(1) << (result.wall_s > 0 ? result.frames / result.wall_s : 0.0) << " frames/s ("
            << result.threads << " perception thread" << (result.threads > 1 ? "s" : "") << ")\n"
            << "wrote " << report.out << "/{measurements.csv, summary.json, columns.json, replay.yaml, report.html"
            << (report.controller ? ", commands.csv" : "") << (flags.no_video ? "" : ", annotated.mp4") << "}\n";
  if (stop.requested()) return stop.exit_code();
  return result.truncated() && flags.strict ? 3 : 0;
}

}  // namespace

Command add_replay_command(CLI::App& app) {
  auto add_flags = [](CLI::App* cmd, ReplayFlags& flags) {
    add_input_flags(cmd, flags);
    add_perception_flags(cmd, flags);
    add_replay_run_flags(cmd, flags);
    CLI::Option* config = cmd->add_option("--config", flags.config_file,
                                          "replay.yaml (what a replay writes in its folder): the footage, camera, "
                                          "target, perception and controller from the file, run again");
    for (const char* name : kMeasurementOptions) config->excludes(cmd->get_option(name));
  };
  return flags_command<ReplayFlags>(
      app.add_subcommand("replay", "Perception on recorded footage (and the commands a law would issue)"), add_flags,
      run_replay);
}

}  // namespace enclose::tools
