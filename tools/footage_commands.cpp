// enclose footage make: rendered footage (video, calibration, telemetry, truth) of one
// robot's camera, for enclose replay.
// enclose replay FOOTAGE --calib CAMERA.yaml: perception on recorded footage, and
// optionally the commands one robot's law would issue from it (open loop).
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>

#include "commands.hpp"
#include "report_page.hpp"
#include "output_files.hpp"
#include "draw_measurement.hpp"
#include "bag_topics.hpp"
#include "h264_writer.hpp"
#include "enclose/io/bag.hpp"
#include "enclose/io/calibration.hpp"
#include "enclose/io/frame_source.hpp"
#include "enclose/io/image_files.hpp"
#include "enclose/perception/image.hpp"
#include "enclose/config/input_checks.hpp"
#include "enclose/sim/vision_readers.hpp"
#include "enclose/sim/columns.hpp"
#include "enclose/sim/rendered_footage.hpp"
#include "enclose/sim/replay.hpp"
#include "enclose/sim/report.hpp"
#include "enclose/sim/scenario.hpp"
#include "enclose/sim/simulator.hpp"

namespace fs = std::filesystem;

namespace enclose::tools {
namespace {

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

/// footage make --format mcap: one robot's camera as a ROS 2 bag that rosbag2 and Foxglove
/// open and `enclose replay clip.mcap --tf-frames odom` measures: per frame its image
/// (lossless PNG), CameraInfo, TF odom -> robotI/base_link -> robotI/camera_optical (the
/// telemetry's heading, pan and tilt), Odometry, and the true bearing.
class FootageBag {
 public:
  FootageBag(const fs::path& path, const sim::Model& model, int robot)
      : bag_(path.string()), camera_(model.vision.mount.model), robot_("robot" + std::to_string(robot)) {
    offset_ = Eigen::Vector3d(model.sensor_offset, 0, model.vision.mount.height);
    const std::string ns = "/" + robot_;
    image_ = bag_channel(bag_, ns + "/camera/image_raw/compressed", "sensor_msgs/msg/CompressedImage");
    info_ = bag_channel(bag_, ns + "/camera/camera_info", "sensor_msgs/msg/CameraInfo");
    tf_ = bag_channel(bag_, "/tf", "tf2_msgs/msg/TFMessage");
    odom_ = bag_channel(bag_, ns + "/odom", "nav_msgs/msg/Odometry");
    truth_ = bag_channel(bag_, ns + "/target_truth", "enclose_msgs/msg/TargetBearing");
  }

  void frame(const perception::Frame& frame, const io::TelemetrySample& s, const render::GroundTruth& truth) {
    const std::int64_t ns = std::llround(frame.time * 1e9);
    const std::string optical = robot_ + "/camera_optical";
    std::vector<std::uint8_t> png;
    cv::imencode(".png", frame.image, png);
    bag_write(bag_, image_, ns, io::encode_compressed_image(ros_header(ns, optical), "png", png));
    bag_write(bag_, info_, ns, io::encode_camera_info(ros_header(ns, optical), camera_));
    const std::vector<io::RosTransform> tf = robot_transforms(ns, robot_, s.x, s.y, s.heading, s.pan, s.tilt, offset_);
    bag_write(bag_, tf_, ns, io::encode_tf_message(tf));
    bag_write(bag_, odom_, ns, io::encode_odometry(robot_odometry(tf[0])));
    bag_write(bag_, truth_, ns, io::encode_target_bearing(ros_header(ns, optical), truth.phi_W, truth.beta, truth.rho));
  }

  void close() {
    try {
      bag_.close();
    } catch (const io::BagError& e) { throw OutputError(e.what()); }  // a write failed: exit 1
  }

 private:
  io::McapWriter bag_;
  perception::CameraModel camera_;
  std::string robot_;
  Eigen::Vector3d offset_;
  std::uint16_t image_ = 0, info_ = 0, tf_ = 0, odom_ = 0, truth_ = 0;
};

/// The frames' poses are simulated before the first is rendered: how many is bounded.
void check_clip_length(double duration, double fps) {
  constexpr double kMaxFrames = 1e6;
  if (duration * fps <= kMaxFrames) return;
  std::ostringstream msg;
  msg << "--duration " << duration << " s at --fps " << fps << " is " << duration * fps << " frames: at most "
      << kMaxFrames << " in one clip";
  throw std::runtime_error(msg.str());
}

/// footage make's summary.json: what was made, and the camera on record (camera.yaml's
/// values, recorded as a replay's summary records its camera).
void write_footage_summary(const fs::path& out, const perception::CameraModel& camera, nlohmann::json made) {
  made["camera"] = sim::camera_json(camera, {{"scenario", made["scenario"]}, {"written", "camera.yaml"}});
  write_text(out / "summary.json", sim::json_text(made));
}

}  // namespace

Command add_footage_command(CLI::App& app) {
  struct Options {
    std::string scenario = data_path("datasets/footage/sample_clip.yaml");
    std::string out;
    int robot = 1;
    double duration = 10;
    double fps = 30;
    std::string format = "mp4";
  };
  auto opt = std::make_shared<Options>();
  CLI::App* footage = app.add_subcommand("footage", "Rendered footage for enclose replay");
  footage->require_subcommand(1);
  CLI::App* make =
      footage->add_subcommand("make", "Render one robot's camera over a scenario as a video with telemetry");
  make->add_option("scenario", opt->scenario, "Scenario YAML (camera, scene and degradations from it)");
  make->add_option("--out", opt->out,
                   "Output folder (default: runs/<scenario name>_robot<I>_footage; its parent must exist; an earlier "
                   "clip's files there are removed)");
  make->add_option("--robot", opt->robot, "Robot number (1-based)")->check(integer_in(1, 1000, "1-based"));
  make->add_option("--duration", opt->duration, "Seconds of footage")->check(finite_in(0, 86400, true, "seconds"));
  make->add_option("--fps", opt->fps, "Frame rate")->check(finite_in(0, 1000, true, "Hz"));
  make->add_option("--format", opt->format,
                   "mp4: clip.mp4 (MPEG-4 Part 2); mcap: clip.mcap, a ROS 2 bag (PNG CompressedImage, CameraInfo, "
                   "/tf, Odometry and the true bearing per frame)")
      ->check(CLI::IsMember({"mp4", "mcap"}));
  return [opt]() {
    check_clip_length(opt->duration, opt->fps);
    const sim::Model model = sim::load_scenario(opt->scenario, {}, sim::vision_file_readers());
    sim::FootageOptions fo;
    fo.robot = opt->robot - 1;
    fo.fps = opt->fps;
    fo.duration = opt->duration;
    sim::RenderedFrameSource source(model, fo);
    const std::string out_dir =
        opt->out.empty() ? default_out(model.name + "_robot" + std::to_string(opt->robot) + "_footage") : opt->out;
    make_output_dir(out_dir, "--out");
    const fs::path out = fs::absolute(out_dir);
    const FolderLock lock(out, "enclose footage make");
    clear_outputs(
        out, {"clip.mp4", "clip.mcap", "camera.yaml", "telemetry.csv", "truth.csv", "columns.json", "summary.json"});
    write_text(out / "camera.yaml",
               io::ros_camera_info_yaml(model.vision.mount.model, model.name + "_robot" + std::to_string(opt->robot)));
    RowFile telemetry(out / "telemetry.csv", 10);
    telemetry.stream() << "time,pan,tilt,heading,x,y\n";
    telemetry.flush();
    RowFile truth(out / "truth.csv", 10);
    truth.stream() << "time,phi,beta,phi_C,rho,visible_fraction\n";
    truth.flush();
    sim::write_columns_json(out.string(), {"telemetry.csv", "truth.csv"});
    const bool bag = opt->format == "mcap";
    cv::VideoWriter video;
    std::unique_ptr<FootageBag> mcap;
    if (bag)
      mcap = std::make_unique<FootageBag>(out / "clip.mcap", model, opt->robot);
    else
      video = open_mp4v_writer(out / "clip.mp4", opt->fps, source.size());
    perception::Frame frame;
    std::size_t frames = 0;
    // Ctrl-C or SIGTERM stops at the next frame; the container is closed, so the clip
    // stays playable, and both CSVs end on whole rows.
    const StopSignals stop;
    while (!stop.requested() && source.next(frame)) {
      const io::TelemetrySample s = source.telemetry();
      if (mcap)
        mcap->frame(frame, s, source.truth());
      else
        video.write(frame.image);
      using sim::csv;
      telemetry.stream() << csv(s.time) << "," << csv(s.pan) << "," << csv(s.tilt) << "," << csv(s.heading) << ","
                         << csv(s.x) << "," << csv(s.y) << "\n";
      const render::GroundTruth& g = source.truth();
      truth.stream() << csv(frame.time) << "," << csv(g.phi_W) << "," << csv(g.beta) << "," << csv(g.phi_C) << ","
                     << csv(g.rho) << "," << csv(g.visible_fraction) << "\n";
      if (++frames % 30 == 0) {
        telemetry.flush();
        truth.flush();
      }
    }
    if (mcap) {
      mcap->close();
    } else {
      video.release();
      check_video_written(out / "clip.mp4", frames);
    }
    telemetry.close();
    truth.close();
    write_footage_summary(out, model.vision.mount.model,
                          {{"scenario", opt->scenario},
                           {"robot", opt->robot},
                           {"format", opt->format},
                           {"fps", opt->fps},
                           {"frames", frames},
                           {"duration_s", double(frames) / opt->fps},
                           {"interrupted", stop.requested()}});
    std::cout << "wrote " << frames << " frames of robot " << opt->robot << " to " << out.string() << "/{"
              << (bag ? "clip.mcap" : "clip.mp4")
              << ", camera.yaml, telemetry.csv, truth.csv, columns.json, summary.json}"
              << (stop.requested() ? ", interrupted" : "") << "\n";
    return stop.requested() ? stop.exit_code() : 0;
  };
}

Command add_replay_command(CLI::App& app) {
  struct Options {
    std::string footage, calib, calib_camera, telemetry, times, out = "replay", target_tags, controller, neighbour,
                                                                method = "area";
    std::string image_topic, camera_info_topic, odom_topic, tf_frames, transfer = "linear", coding = "auto";
    double fps = 0, target_radius = 1.0, target_height = 1.2, tag_size = 0.3, tag_height = 0.6, rim_reflectance = 0;
    int robot = 0, threads = 0, first_look_every = perception::PerceptionOptions{}.acquisition_first_look_every;
    bool no_video = false, strict = false, no_plots = false;
  };
  auto opt = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand("replay", "Perception on recorded footage (and the commands a law would issue)");
  cmd->add_option("footage", opt->footage,
                  "A video file, a folder of PNG/JPEG images, or a ROS 2 bag (a rosbag2 folder, a .mcap or .db3 file)")
      ->required();
  cmd->add_option("--calib", opt->calib,
                  "Camera calibration (ROS camera_info or OpenCV FileStorage YAML); a bag's CameraInfo when absent");
  cmd->add_option("--calib-camera", opt->calib_camera,
                  "With --calib: which camera of a Kalibr camchain (cam0, cam1, ...; default cam0)");
  cmd->add_option("--image-topic", opt->image_topic, "Bag: the image topic (default: the bag's only one)");
  cmd->add_option("--camera-info-topic", opt->camera_info_topic,
                  "Bag: the CameraInfo topic (default: the image topic's sibling camera_info, or the only one)");
  cmd->add_option("--odom-topic", opt->odom_topic, "Bag: nav_msgs/msg/Odometry giving the robot's heading");
  cmd->add_option("--tf-frames", opt->tf_frames,
                  "Bag: WORLD[:CAMERA], the camera's optical frame (default: the images' frame_id) in WORLD from "
                  "/tf and /tf_static, interpolated to each image's stamp (default: the root of the camera frame's "
                  "tree where the bag's TF holds it; 'none': ignore TF)");
  cmd->add_option("--telemetry", opt->telemetry, "CSV: time, pan, heading [, tilt, x, y] (datasets/README.md)");
  cmd->add_option("--fps", opt->fps, "Frame rate of an image folder (or override a video's)")
      ->check(finite_in(0, 1000, true, "Hz"));
  cmd->add_option("--times", opt->times,
                  "Image folder: a file of one time [s] per image, per line; or 'stamps': each image's name is its "
                  "time (nanoseconds when 16+ digits, else seconds)");
  cmd->add_option("--target-tags", opt->target_tags, "Target tag ids, comma-separated (default 0-5)");
  cmd->add_option("--target-radius", opt->target_radius, "r0 [m]")->check(finite_in(0, 1000, true, "m"));
  cmd->add_option("--target-height", opt->target_height, "[m]")->check(finite_in(0, 1000, true, "m"));
  cmd->add_option("--tag-size", opt->tag_size, "Black-square edge of the target's tags [m]")
      ->check(finite_in(0, 100, true, "m"));
  cmd->add_option("--tag-height", opt->tag_height, "Height of the tags' centres [m]")
      ->check(finite_in(0, 1000, false, "m"));
  cmd->add_option("--rim-reflectance", opt->rim_reflectance,
                  "The target's clear coat: the fraction of the environment it mirrors at grazing incidence, 0 "
                  "(matte) to 1 (a smooth coat)")
      ->check(finite_in(0, 1));
  cmd->add_option("--edge-method", opt->method,
                  "Edge method: canny, gradient, area or model (measurement.edge_method)");
  cmd->add_option("--transfer", opt->transfer,
                  "How the footage encodes light: linear, or srgb (most cameras' and video codecs' curve); edges "
                  "are located in linear light");
  cmd->add_option("--coding", opt->coding,
                  "How the footage's pixels were coded: lossy (a video codec, JPEG: ringing beside edges, colour at "
                  "half resolution), lossless (a camera's raw frames, PNG), or auto (from the container: a video "
                  "or DCT-coded JPEG is lossy); the edge refinements that need exact pixels stand down on lossy ones")
      ->check(CLI::IsMember({"auto", "lossy", "lossless"}));
  cmd->add_option("--out", opt->out,
                  "Output folder (default: runs/<footage name>_replay; an earlier replay's files there are removed "
                  "first)");
  cmd->add_flag("--no-video", opt->no_video, "skip annotated.mp4");
  cmd->add_flag("--no-plots", opt->no_plots, "skip measurements.png");
  cmd->add_flag("--strict", opt->strict,
                "exit 3 when the footage ends before the frames its container announces (a truncated video)");
  cmd->add_option("--threads", opt->threads,
                  "Perception threads for the frames no track chains (acquiring); the measurements are the same for "
                  "any number (0: the machine's cores)")
      ->check(integer_in(0, 64));
  cmd->add_option("--first-look-every", opt->first_look_every,
                  "Acquiring, a complete tag search (the first look) every this many frames and a coarse one between; "
                  "a coarse one the next first look overturns is looked at again (1: a first look on every frame)")
      ->check(integer_in(1, 1000));
  cmd->add_option("--controller", opt->controller, "Scenario whose law to run open loop on the measurements");
  cmd->add_option("--robot", opt->robot, "With --controller: which robot's law (1-based)")
      ->check(integer_in(1, 1000, "1-based"));
  cmd->add_option("--neighbour", opt->neighbour,
                  "With --controller: measurements.csv of robot I+1 (else from the scenario)");
  return [opt]() {
    sim::ReplayOptions options;
    if (!opt->calib_camera.empty() && opt->calib.empty())
      throw std::invalid_argument("--calib-camera '" + opt->calib_camera + "': goes with --calib");
    if (!opt->calib.empty()) options.camera = io::load_calibration(opt->calib, opt->calib_camera);
    nlohmann::json camera_source = {{"file", opt->calib}};
    if (!opt->calib_camera.empty()) camera_source["camera"] = opt->calib_camera;
    perception::TargetSpec& target = options.target;
    target.radius = opt->target_radius;
    target.height = opt->target_height;
    target.tag_size = opt->tag_size;
    target.tag_center_height = opt->tag_height;
    target.rim_reflectance = opt->rim_reflectance;
    if (!opt->target_tags.empty()) target.tag_ids = parse_tag_ids(opt->target_tags, "--target-tags");
    parse_for("target", [&] { perception::validate(target); });
    options.perception.edges.method =
        parse_for("--edge-method", [&] { return perception::parse_edge_method(opt->method); });
    options.perception.edges.transfer =
        parse_for("--transfer", [&] { return perception::parse_transfer(opt->transfer); });
    if (opt->coding != "auto") options.lossy = opt->coding == "lossy";
    options.threads = opt->threads;
    options.perception.acquisition_first_look_every = opt->first_look_every;
    std::unique_ptr<io::FrameSource> source;
    io::BagFrameSource* bag = nullptr;
    std::string calibration_name = opt->calib;
    if (io::is_bag(opt->footage)) {
      io::BagFootageOptions b;
      b.image_topic = opt->image_topic;
      b.camera_info_topic = opt->camera_info_topic;
      b.odom_topic = opt->odom_topic;
      if (!opt->tf_frames.empty()) {
        const std::size_t colon = opt->tf_frames.find(':');
        b.tf_world = opt->tf_frames.substr(0, colon);
        if (colon != std::string::npos) b.tf_camera = opt->tf_frames.substr(colon + 1);
        if (b.tf_world.empty()) throw std::invalid_argument("--tf-frames '" + opt->tf_frames + "': WORLD[:CAMERA]");
      }
      auto s = std::make_unique<io::BagFrameSource>(opt->footage, b);
      bag = s.get();
      source = std::move(s);
      if (opt->calib.empty()) {
        if (!bag->camera_info())
          throw std::runtime_error(opt->footage + ": topic " + bag->image_topic() +
                                   ": the bag has no CameraInfo for it; give the calibration with --calib");
        options.camera = *bag->camera_info();
        calibration_name = opt->footage + " " + bag->camera_info_topic();
        camera_source = {{"bag", opt->footage}, {"camera_info_topic", bag->camera_info_topic()}};
      }
    } else {
      for (const auto& [name, value] : {std::pair<const char*, const std::string*>{"--image-topic", &opt->image_topic},
                                        {"--camera-info-topic", &opt->camera_info_topic},
                                        {"--odom-topic", &opt->odom_topic},
                                        {"--tf-frames", &opt->tf_frames}})
        if (!value->empty()) throw std::invalid_argument(std::string(name) + ": goes with a bag, not " + opt->footage);
      if (opt->calib.empty()) throw std::invalid_argument("--calib is required (the footage is not a bag)");
      source = io::open_footage(opt->footage, opt->fps, opt->times);
    }
    const perception::Intrinsics& K = options.camera.intrinsics;
    if (source->size() != cv::Size(K.width, K.height))
      throw std::runtime_error(calibration_name + ": image size " + std::to_string(K.width) + "x" +
                               std::to_string(K.height) + " differs from the footage's " +
                               std::to_string(source->size().width) + "x" + std::to_string(source->size().height) +
                               " (" + source->name() + ")");
    if (!opt->telemetry.empty())
      source = std::make_unique<io::WithTelemetry>(std::move(source), io::load_telemetry(opt->telemetry));
    // The controller, open loop: robot I's law on these measurements.
    if (!opt->controller.empty()) {
      if (opt->robot == 0)
        throw std::runtime_error("--controller " + opt->controller +
                                 ": needs --robot I, the robot (1-based) whose law runs on the footage");
      sim::OpenLoopController c{sim::load_scenario(opt->controller, {}, sim::vision_file_readers()), opt->robot,
                                std::nullopt};
      sim::check_controller(c);
      if (!opt->neighbour.empty()) c.neighbour = sim::read_bearing_track(opt->neighbour);
      options.controller = std::move(c);
    } else if (opt->robot != 0 || !opt->neighbour.empty()) {
      throw std::runtime_error("--robot and --neighbour go with --controller");
    }

    const std::string out_dir = opt->out.empty() ? default_out(footage_name(opt->footage) + "_replay") : opt->out;
    make_output_dir(out_dir, "--out");
    const fs::path out = fs::absolute(out_dir);
    // Row files: whole rows on disk after any stop, a write error fails the replay at once.
    // commands.csv of an earlier replay with --controller must not survive one without.
    const FolderLock lock(out, "enclose replay");
    clear_outputs(out, {"measurements.csv", "commands.csv", "summary.json", "annotated.mp4", "columns.json",
                        "measurements.png", "report.html"});
    ReplayFiles files(out, options.controller.has_value(), !opt->no_video, opt->fps > 0 ? opt->fps : 30.0,
                      source->size());
    sim::write_columns_json(out.string(), {"measurements.csv", "commands.csv"});
    const StopSignals stop;
    options.stop = stop.flag();
    sim::ReplaySummary result = sim::replay_footage(*source, options, files);
    files.finish();
    if (result.frames_with_pose < result.frames) {
      // Not every frame had a camera pose: columns.json must not call phi's frame the world.
      nlohmann::ordered_json columns = sim::columns_json(out.string(), {"measurements.csv", "commands.csv"});
      if (columns.contains("measurements.csv") && columns["measurements.csv"].contains("phi"))
        columns["measurements.csv"]["phi"]["meaning"] = "measured bearing, frame: " + result.phi_frame();
      write_text(out / "columns.json", columns.dump(2) + "\n");
    }
    result.interrupted |= stop.requested();  // a signal during the last frame

    nlohmann::json summary{{"footage", opt->footage},
                           {"calibration", calibration_name},
                           {"camera", sim::camera_json(options.camera, camera_source)}};
    summary.update(result.to_json());
    summary["warnings"] = nlohmann::json::array();
    if (bag) {
      summary["image_topic"] = bag->image_topic();
      summary["camera_info_topic"] = bag->camera_info_topic();
      summary["times"] = "header.stamp [s] (the log time where a stamp is zero)";
      summary["camera_pose_source"] =
          bag->pose_source().empty() ? nlohmann::json() : nlohmann::json(bag->pose_source());
      for (const std::string& w : bag->warnings()) {
        summary["warnings"].push_back(w);
        std::cerr << "enclose: warning: " << w << "\n";
      }
    }
    if (result.truncated()) {
      const std::string w = opt->footage + ": read " + std::to_string(result.frames) + " of the " +
                            std::to_string(*result.frames_announced) + " frames the file announces: truncated?";
      summary["warnings"].push_back(w);
      std::cerr << "enclose: warning: " << w << "\n";
    }
    write_text(out / "summary.json", sim::json_text(summary));
    if (!opt->no_plots && !stop.requested())
      run_plot_script("plot_replay.py", "ENCLOSE_PLOT_REPLAY", out, "measurements.csv and summary.json");
    ReportPage page;
    page.title = "enclose replay: " + opt->footage;
    page.subtitle = "calibration " + opt->calib + (result.interrupted ? " (interrupted)" : "");
    const double valid = result.frames ? double(result.valid) / double(result.frames) : NAN;
    page.rows = {{"frames", std::to_string(result.frames), "", std::nullopt},
                 {"frames with both edges measured", figure_text(100 * valid, "%"), "", std::nullopt},
                 {"frame-to-frame jitter of phi", figure_text(result.jitter_phi, "rad"), "", std::nullopt},
                 {"frame-to-frame jitter of beta", figure_text(result.jitter_beta, "rad"), "", std::nullopt}};
    if (result.frames_announced)
      page.rows.push_back({"frames the container announces", std::to_string(*result.frames_announced),
                           "all of them read", result.frames >= *result.frames_announced});
    page.figures = {"measurements.png"};
    if (!opt->no_video) page.video = "annotated.mp4";
    page.table_csv = "measurements.csv";
    page.table_title = "Measurements";
    page.texts = {{"summary.json", "summary.json"}};
    write_report_page(out, page);
    std::cout << "replayed " << result.frames << " frames: " << result.valid << " valid (" << std::fixed
              << std::setprecision(1) << 100.0 * result.valid / std::max<std::size_t>(1, result.frames) << "%), "
              << std::setprecision(1) << (result.wall_s > 0 ? result.frames / result.wall_s : 0.0) << " frames/s ("
              << result.threads << " perception thread" << (result.threads > 1 ? "s" : "") << ")\n"
              << "wrote " << out.string() << "/{measurements.csv, summary.json, columns.json, report.html"
              << (options.controller ? ", commands.csv" : "") << (opt->no_video ? "" : ", annotated.mp4") << "}\n";
    if (stop.requested()) return stop.exit_code();
    return result.truncated() && opt->strict ? 3 : 0;
  };
}

namespace {

/// `rosbag info`'s sizes: 1024-based, one decimal.
std::string ros1_size(double bytes) {
  const char* units[] = {"B", "KB", "MB", "GB", "TB"};
  int u = 0;
  while (bytes >= 1024 && u < 4) bytes /= 1024, ++u;
  char t[32];
  std::snprintf(t, sizeof t, "%.1f %s", bytes, units[u]);
  return t;
}

/// `rosbag info`'s times: local calendar time to the hundredth, then the seconds.
std::string ros1_time(double seconds) {
  const long long hundredths = std::llround(seconds * 100);
  const std::time_t whole = static_cast<std::time_t>(hundredths / 100);
  std::tm local{};
  localtime_r(&whole, &local);
  char day[64], t[96];
  std::strftime(day, sizeof day, "%b %d %Y %H:%M:%S", &local);
  std::snprintf(t, sizeof t, "%s.%02d (%.2f)", day, static_cast<int>(hundredths % 100), seconds);
  return t;
}

/// What `rosbag info` prints for a ROS 1 bag, in its layout.
void print_ros1_info(const io::BagInfo& b) {
  const double start = double(b.start_ns) * 1e-9, end = double(b.end_ns) * 1e-9, duration = end - start;
  const int minutes = static_cast<int>(duration / 60), hours = minutes / 60;
  char d[64];
  if (hours > 0)
    std::snprintf(d, sizeof d, "%dhr %d:%02ds (%ds)", hours, minutes % 60, static_cast<int>(std::fmod(duration, 60)),
                  static_cast<int>(duration));
  else if (minutes > 0)
    std::snprintf(d, sizeof d, "%d:%02ds (%ds)", minutes, static_cast<int>(std::fmod(duration, 60)),
                  static_cast<int>(duration));
  else
    std::snprintf(d, sizeof d, "%.1fs", duration);
  std::cout << "path:         " << b.path << "\nversion:      2.0\nduration:     " << d
            << "\nstart:        " << ros1_time(start) << "\nend:          " << ros1_time(end)
            << "\nsize:         " << ros1_size(double(fs::file_size(b.path))) << "\nmessages:     " << b.messages
            << "\ncompression:  ";
  if (b.chunk_compressions.empty()) {
    std::cout << (b.from_summary ? "none" : "(no index: not counted)") << "\n";
  } else {
    std::string c;
    for (const auto& [name, n] : b.chunk_compressions) {
      char t[96];
      if (name == "none")
        std::snprintf(t, sizeof t, "none [%u/%u chunks]", n, b.chunks);
      else
        std::snprintf(t, sizeof t, "%s [%u/%u chunks; %.2f%%]", name.c_str(), n, b.chunks,
                      100.0 * double(b.compressed_bytes) / double(std::max<std::uint64_t>(1, b.uncompressed_bytes)));
      c += (c.empty() ? "" : ", ") + std::string(t);
    }
    std::cout << c << "\n";
    if (b.compressed_bytes != b.uncompressed_bytes)
      std::cout << "uncompressed: " << ros1_size(double(b.uncompressed_bytes))
                << "\ncompressed:   " << ros1_size(double(b.compressed_bytes)) << "\n";
  }
  std::size_t type_width = 0, topic_width = 0, count_width = 0;
  for (const auto& [type, md5] : b.md5sums) type_width = std::max(type_width, type.size());
  for (const io::BagTopic& t : b.topics) {
    topic_width = std::max(topic_width, t.name.size());
    count_width = std::max(count_width, std::to_string(t.count).size());
  }
  bool first = true;
  for (const auto& [type, md5] : b.md5sums) {
    std::cout << (first ? "types:        " : "              ") << type << std::string(type_width - type.size(), ' ')
              << " [" << md5 << "]\n";
    first = false;
  }
  first = true;
  for (const io::BagTopic& t : b.topics) {
    const std::string n = std::to_string(t.count);
    std::cout << (first ? "topics:       " : "              ") << t.name
              << std::string(topic_width - t.name.size(), ' ') << "   " << std::string(count_width - n.size(), ' ') << n
              << (t.count == 1 ? " msg " : " msgs") << "    : " << t.type << "\n";
    first = false;
  }
  std::cout << "read from:    " << (b.from_summary ? "the index section" : "a pass over every chunk (no index)")
            << "\n";
}

}  // namespace

Command add_bag_command(CLI::App& app) {
  auto path = std::make_shared<std::string>();
  CLI::App* bag = app.add_subcommand("bag", "ROS 2 bags (MCAP or sqlite3 storage) and ROS 1 bags");
  bag->require_subcommand(1);
  CLI::App* info = bag->add_subcommand(
      "info", "Topics, types, message counts and time span of a bag (as ros2 bag info; a ROS 1 bag as rosbag info)");
  info->add_option("bag", *path, "A rosbag2 folder (metadata.yaml), a .mcap, .db3 or ROS 1 .bag file")->required();
  return [path]() {
    const io::BagInfo b = io::bag_info(*path);
    if (b.storage == "ros1") {
      print_ros1_info(b);
      for (const std::string& w : b.warnings) std::cerr << "enclose: warning: " << w << "\n";
      return 0;
    }
    std::uintmax_t bytes = 0;
    for (const std::string& f : b.files) bytes += fs::file_size(f);
    auto seconds = [](std::int64_t ns) {
      char t[64];
      std::snprintf(t, sizeof t, "%.9f", double(ns) * 1e-9);
      return std::string(t);
    };
    std::cout << "Files:             ";
    for (std::size_t i = 0; i < b.files.size(); ++i) std::cout << (i ? "\n                   " : "") << b.files[i];
    std::cout << "\nBag size:          " << figure_text(double(bytes) / (1 << 20), "MiB") << "\n"
              << "Storage id:        " << b.storage << "\n";
    if (!b.compressions.empty()) {
      std::string c;
      for (const std::string& x : b.compressions) c += (c.empty() ? "" : ", ") + (x.empty() ? "none" : x);
      std::cout << "Chunk compression: " << c << "\n";
    }
    std::cout << "Duration:          " << seconds(b.end_ns - b.start_ns) << " s\n"
              << "Start:             " << seconds(b.start_ns) << " s (log time)\n"
              << "End:               " << seconds(b.end_ns) << " s\n"
              << "Messages:          " << b.messages << "\n"
              << "Attachments:       " << b.attachments << "\n"
              << "Metadata:          " << b.metadata << "\n"
              << "Read from:         " << (b.from_summary ? "the summary sections" : "a pass over every message")
              << "\nTopic information: ";
    std::size_t width = 0;
    for (const io::BagTopic& t : b.topics) width = std::max(width, t.name.size());
    for (std::size_t i = 0; i < b.topics.size(); ++i) {
      const io::BagTopic& t = b.topics[i];
      std::cout << (i ? "                   " : "") << "Topic: " << t.name << std::string(width - t.name.size(), ' ')
                << " | Type: " << t.type << " | Count: " << t.count
                << " | Serialization Format: " << t.serialization_format << "\n";
    }
    if (b.topics.empty()) std::cout << "(none)\n";
    for (const std::string& w : b.warnings) std::cerr << "enclose: warning: " << w << "\n";
    return 0;
  };
}

}  // namespace enclose::tools
