#include "enclose/jobs/footage_make.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include <cmath>
#include <filesystem>
#include <memory>
#include <sstream>

#include <nlohmann/json.hpp>

#include "enclose/io/calibration.hpp"
#include "enclose/io/frame_source.hpp"
#include "enclose/jobs/bag_topics.hpp"
#include "enclose/jobs/output_files.hpp"
#include "enclose/sim/columns.hpp"
#include "enclose/sim/rendered_footage.hpp"
#include "enclose/sim/replay.hpp"
#include "enclose/sim/report.hpp"
#include "enclose/sim/scenario.hpp"
#include "enclose/sim/vision_readers.hpp"

namespace fs = std::filesystem;

namespace enclose::jobs {
namespace {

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

/// footage make's telemetry.csv and truth.csv, whole rows on disk every 30 frames.
class FootageTables {
 public:
  explicit FootageTables(const fs::path& out) : telemetry_(out / "telemetry.csv", 10), truth_(out / "truth.csv", 10) {
    telemetry_.stream() << "time,pan,tilt,heading,x,y\n";
    telemetry_.flush();
    truth_.stream() << "time,phi,beta,phi_C,rho,visible_fraction\n";
    truth_.flush();
  }
  void write(double time, const io::TelemetrySample& s, const render::GroundTruth& g) {
    using sim::csv;
    telemetry_.stream() << csv(s.time) << "," << csv(s.pan) << "," << csv(s.tilt) << "," << csv(s.heading) << ","
                        << csv(s.x) << "," << csv(s.y) << "\n";
    truth_.stream() << csv(time) << "," << csv(g.phi_W) << "," << csv(g.beta) << "," << csv(g.phi_C) << ","
                    << csv(g.rho) << "," << csv(g.visible_fraction) << "\n";
    if (++rows_ % 30 == 0) {
      telemetry_.flush();
      truth_.flush();
    }
  }
  void close() {
    telemetry_.close();
    truth_.close();
  }

 private:
  RowFile telemetry_, truth_;
  std::size_t rows_ = 0;
};

}  // namespace

FootageReport make_footage(const FootageConfig& opt, const std::atomic<bool>* stop) {
  check_clip_length(opt.duration, opt.fps);
  const sim::Model model = sim::load_scenario(opt.scenario, {}, sim::vision_file_readers());
  sim::FootageOptions fo;
  fo.robot = opt.robot - 1;
  fo.fps = opt.fps;
  fo.duration = opt.duration;
  sim::RenderedFrameSource source(model, fo);
  const std::string out_dir =
      opt.out.empty() ? default_out(model.name + "_robot" + std::to_string(opt.robot) + "_footage") : opt.out;
  make_output_dir(out_dir, "--out");
  const fs::path out = fs::absolute(out_dir);
  const FolderLock lock(out, "enclose footage make");
  clear_outputs(out,
                {"clip.mp4", "clip.mcap", "camera.yaml", "telemetry.csv", "truth.csv", "columns.json", "summary.json"});
  write_text(out / "camera.yaml",
             io::ros_camera_info_yaml(model.vision.mount.model, model.name + "_robot" + std::to_string(opt.robot)));
  FootageTables tables(out);
  sim::write_columns_json(out.string(), {"telemetry.csv", "truth.csv"});
  const bool bag = opt.format == "mcap";
  cv::VideoWriter video;
  std::unique_ptr<FootageBag> mcap;
  if (bag)
    mcap = std::make_unique<FootageBag>(out / "clip.mcap", model, opt.robot);
  else
    video = open_mp4v_writer(out / "clip.mp4", opt.fps, source.size());
  perception::Frame frame;
  std::size_t frames = 0;
  // Ctrl-C or SIGTERM stops at the next frame; the container is closed, so the clip
  // stays playable, and both CSVs end on whole rows.
  const auto stopped = [stop] { return stop && stop->load(); };
  while (!stopped() && source.next(frame)) {
    const io::TelemetrySample s = source.telemetry();
    if (mcap)
      mcap->frame(frame, s, source.truth());
    else
      video.write(frame.image);
    tables.write(frame.time, s, source.truth());
    ++frames;
  }
  if (mcap) {
    mcap->close();
  } else {
    video.release();
    check_video_written(out / "clip.mp4", frames);
  }
  tables.close();
  write_footage_summary(out, model.vision.mount.model,
                        {{"scenario", opt.scenario},
                         {"robot", opt.robot},
                         {"format", opt.format},
                         {"fps", opt.fps},
                         {"frames", frames},
                         {"duration_s", double(frames) / opt.fps},
                         {"interrupted", stopped()}});
  return {out.string(), frames, stopped()};
}

}  // namespace enclose::jobs
