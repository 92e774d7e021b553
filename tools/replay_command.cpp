// enclose replay FOOTAGE [--calib CAMERA.yaml]: perception on recorded footage, and
// optionally the commands one robot's law would issue from it (open loop). The footage is
// opened by sim::open_replay_input and perceived by sim::replay_footage; this file turns
// the flags into their inputs and writes the replay's folder.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "commands.hpp"
#include "draw_measurement.hpp"
#include "h264_writer.hpp"
#include "output_files.hpp"
#include "report_page.hpp"
#include "enclose/config/input_checks.hpp"
#include "enclose/sim/columns.hpp"
#include "enclose/sim/replay.hpp"
#include "enclose/sim/replay_config.hpp"
#include "enclose/sim/replay_input.hpp"
#include "enclose/sim/report.hpp"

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

// A clip's file stem, or an image folder's name ("sample/" as "sample").
std::string footage_name(const std::string& footage) {
  fs::path p = fs::path(footage).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  const std::string stem = p.stem().string();
  return stem.empty() ? "footage" : stem;
}

/// Draws a frame's perception: edges (green if valid), tags, the bearings.
cv::Mat annotate(const cv::Mat& image, const perception::Measurement& m) {
  cv::Mat out;
  if (image.channels() == 1)
    cv::cvtColor(image, out, cv::COLOR_GRAY2BGR);
  else
    out = image.clone();
  draw_measurement(out, m);
  char text[160];
  std::snprintf(text, sizeof text, "t %.3f  %s%s  phi %.4f  beta %.4f  q %.2f", m.time, perception::to_string(m.status),
                m.tracked ? " (tracked)" : "", m.phi, m.beta, m.quality);
  cv::rectangle(out, {0, 0}, {out.cols, 22}, cv::Scalar(0, 0, 0), cv::FILLED);
  cv::putText(out, text, {6, 16}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  return out;
}

/// replay's files: measurements.csv, commands.csv (with a controller), annotated.mp4.
class ReplayFiles final : public sim::ReplaySink {
 public:
  ReplayFiles(const fs::path& out, bool controller, bool video, double video_fps, cv::Size size)
      : measurements_(out / "measurements.csv", 10) {
    measurements_.stream()
        << "time,phi,beta,valid,status,tracked,quality,sigma_phi,sigma_beta,left_u0,left_slope,left_v_ref,right_u0,"
           "right_slope,right_v_ref,tags\n";
    measurements_.flush();
    if (controller) {
      commands_ = std::make_unique<RowFile>(out / "commands.csv", 10);
      commands_->stream() << "time,valid,v,w,vhat,e_beta,e_alpha,phi_next\n";
      commands_->flush();
    }
    if (video) video_ = std::make_unique<H264Writer>(out / "annotated.mp4", video_fps, size);
    video_path_ = out / "annotated.mp4";
  }

  void frame(const perception::Frame& frame, const perception::Measurement& m,
             const sim::OpenLoopCommand* command) override {
    std::string tags;
    for (const perception::TagDetection& t : m.tags) tags += (tags.empty() ? "" : " ") + std::to_string(t.id);
    using sim::csv;
    measurements_.stream() << csv(m.time) << "," << csv(m.phi) << "," << csv(m.beta) << "," << m.valid << ","
                           << perception::to_string(m.status) << "," << m.tracked << "," << csv(m.quality) << ","
                           << csv(m.sigma_phi) << "," << csv(m.sigma_beta) << "," << csv(m.left.u0) << ","
                           << csv(m.left.slope) << "," << csv(m.left.v_ref) << "," << csv(m.right.u0) << ","
                           << csv(m.right.slope) << "," << csv(m.right.v_ref) << "," << tags << "\n";
    if (command) {
      const sim::OpenLoopCommand& c = *command;
      commands_->stream() << csv(m.time) << "," << c.valid << "," << csv(c.v) << "," << csv(c.w) << "," << csv(c.vhat)
                          << "," << csv(c.e_beta) << "," << csv(c.e_alpha) << "," << csv(c.phi_next) << "\n";
    }
    if (video_) video_->write(annotate(frame.image, m));
    if (++frames_ % 30 == 0) flush();
  }

  /// Everything on disk; the video closed and checked (removed when incomplete).
  void finish() {
    if (video_) {
      video_->close();
      check_video_written(video_path_, frames_);
      video_.reset();
    }
    measurements_.close();
    if (commands_) commands_->close();
  }

 private:
  void flush() {
    measurements_.flush();
    if (commands_) commands_->flush();
  }
  RowFile measurements_;
  std::unique_ptr<RowFile> commands_;
  std::unique_ptr<H264Writer> video_;
  fs::path video_path_;
  std::size_t frames_ = 0;
};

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
void add_run_flags(CLI::App* cmd, ReplayFlags& flags) {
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

/// The target, perception and threads (the camera and controller come later).
sim::ReplayOptions replay_options(const sim::ReplayConfig& c, int threads) {
  sim::ReplayOptions options;
  options.target = c.target;
  parse_for("target", [&] { perception::validate(options.target); });
  options.perception.edges.method = c.edge_method;
  options.perception.edges.transfer = c.transfer;
  if (c.coding != sim::ReplayConfig::Coding::automatic) options.lossy = c.coding == sim::ReplayConfig::Coding::lossy;
  options.threads = threads;
  options.perception.acquisition_first_look_every = c.first_look_every;
  return options;
}

/// summary.json: the footage, the camera on record, the cost and the warnings (printed too).
void write_replay_summary(const fs::path& out, const sim::ReplayConfig& config, const sim::OpenedFootage& in,
                          const sim::ReplaySummary& result) {
  nlohmann::json summary{{"footage", config.input.footage},
                         {"calibration", in.calibration_name},
                         {"camera", sim::camera_json(in.camera, in.camera_source)}};
  summary.update(result.to_json());
  summary["warnings"] = nlohmann::json::array();
  if (in.bag) {
    summary["image_topic"] = in.bag->image_topic();
    summary["camera_info_topic"] = in.bag->camera_info_topic();
    summary["times"] = "header.stamp [s] (the log time where a stamp is zero)";
    summary["camera_pose_source"] =
        in.bag->pose_source().empty() ? nlohmann::json() : nlohmann::json(in.bag->pose_source());
    for (const std::string& w : in.bag->warnings()) {
      summary["warnings"].push_back(w);
      std::cerr << "enclose: warning: " << w << "\n";
    }
  }
  if (result.truncated()) {
    const std::string w = config.input.footage + ": read " + std::to_string(result.frames) + " of the " +
                          std::to_string(*result.frames_announced) + " frames the file announces: truncated?";
    summary["warnings"].push_back(w);
    std::cerr << "enclose: warning: " << w << "\n";
  }
  write_text(out / "summary.json", sim::json_text(summary));
}

void write_replay_report(const fs::path& out, const sim::ReplayConfig& config, bool video,
                         const sim::ReplaySummary& result) {
  ReportPage page;
  page.title = "enclose replay: " + config.input.footage;
  page.subtitle = "calibration " + config.input.calib + (result.interrupted ? " (interrupted)" : "");
  const double valid = result.frames ? double(result.valid) / double(result.frames) : NAN;
  page.rows = {{"frames", std::to_string(result.frames), "", std::nullopt},
               {"frames with both edges measured", figure_text(100 * valid, "%"), "", std::nullopt},
               {"frame-to-frame jitter of phi", figure_text(result.jitter_phi, "rad"), "", std::nullopt},
               {"frame-to-frame jitter of beta", figure_text(result.jitter_beta, "rad"), "", std::nullopt}};
  if (result.frames_announced)
    page.rows.push_back({"frames the container announces", std::to_string(*result.frames_announced), "all of them read",
                         result.frames >= *result.frames_announced});
  page.figures = {"measurements.png"};
  if (video) page.video = "annotated.mp4";
  page.table_csv = "measurements.csv";
  page.table_title = "Measurements";
  page.texts = {{"summary.json", "summary.json"}, {"replay.yaml", "replay.yaml"}};
  write_report_page(out, page);
}

int run_replay(const ReplayFlags& flags) {
  const sim::ReplayConfig config = replay_config(flags);
  sim::ReplayOptions options = replay_options(config, flags.threads);
  sim::OpenedFootage in = sim::open_replay_input(config.input);
  options.camera = in.camera;
  options.controller = sim::open_loop_controller(config.controller, config.robot, config.neighbour);

  const std::string out_dir =
      flags.out.empty() ? default_out(footage_name(config.input.footage) + "_replay") : flags.out;
  make_output_dir(out_dir, "--out");
  const fs::path out = fs::absolute(out_dir);
  // Row files: whole rows on disk after any stop, a write error fails the replay at once.
  // commands.csv of an earlier replay with --controller must not survive one without.
  const FolderLock lock(out, "enclose replay");
  clear_outputs(out, {"measurements.csv", "commands.csv", "summary.json", "annotated.mp4", "columns.json",
                      "measurements.png", "report.html", "replay.yaml"});
  // What this replay measured, as a file `enclose replay --config` runs again.
  write_text(out / "replay.yaml", sim::replay_config_yaml(config));
  ReplayFiles files(out, options.controller.has_value(), !flags.no_video,
                    config.input.fps > 0 ? config.input.fps : 30.0, in.source->size());
  sim::write_columns_json(out.string(), {"measurements.csv", "commands.csv"});
  const StopSignals stop;
  options.stop = stop.flag();
  sim::ReplaySummary result = sim::replay_footage(*in.source, options, files);
  files.finish();
  if (result.frames_with_pose < result.frames) {
    // Not every frame had a camera pose: columns.json must not call phi's frame the world.
    nlohmann::ordered_json columns = sim::columns_json(out.string(), {"measurements.csv", "commands.csv"});
    if (columns.contains("measurements.csv") && columns["measurements.csv"].contains("phi"))
      columns["measurements.csv"]["phi"]["meaning"] = "measured bearing, frame: " + result.phi_frame();
    write_text(out / "columns.json", columns.dump(2) + "\n");
  }
  result.interrupted |= stop.requested();  // a signal during the last frame
  write_replay_summary(out, config, in, result);
  if (!flags.no_plots && !stop.requested())
    run_plot_script("plot_replay.py", "ENCLOSE_PLOT_REPLAY", out, "measurements.csv and summary.json");
  write_replay_report(out, config, !flags.no_video, result);
  std::cout << "replayed " << result.frames << " frames: " << result.valid << " valid (" << std::fixed
            << std::setprecision(1) << 100.0 * result.valid / std::max<std::size_t>(1, result.frames) << "%), "
            << std::setprecision(1) << (result.wall_s > 0 ? result.frames / result.wall_s : 0.0) << " frames/s ("
            << result.threads << " perception thread" << (result.threads > 1 ? "s" : "") << ")\n"
            << "wrote " << out.string() << "/{measurements.csv, summary.json, columns.json, replay.yaml, report.html"
            << (options.controller ? ", commands.csv" : "") << (flags.no_video ? "" : ", annotated.mp4") << "}\n";
  if (stop.requested()) return stop.exit_code();
  return result.truncated() && flags.strict ? 3 : 0;
}

}  // namespace

Command add_replay_command(CLI::App& app) {
  auto add_flags = [](CLI::App* cmd, ReplayFlags& flags) {
    add_input_flags(cmd, flags);
    add_perception_flags(cmd, flags);
    add_run_flags(cmd, flags);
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
