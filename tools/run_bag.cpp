#include "run_bag.hpp"

#include <cmath>

#include <opencv2/imgcodecs.hpp>

#include "enclose/jobs/bag_topics.hpp"
#include "output_files.hpp"
#include "render_process.hpp"
#include "enclose/render/world.hpp"
#include "enclose/sim/vision_config.hpp"

namespace enclose::tools {

using jobs::bag_channel;
using jobs::bag_write;
using jobs::robot_odometry;
using jobs::robot_transforms;
using jobs::ros_header;

struct RunBag::Frame {
  sim::VisionMeasurementSource::View view;
  std::vector<perception::Measurement> measured;
  std::vector<cv::Mat> whole;  ///< a camera's whole image where the loop has one
  std::vector<control::LawOutput> law;
};

RunBag::RunBag(const std::filesystem::path& path, const sim::Model& model, const sim::VisionMeasurementSource& source)
    : model_(model), source_(source), bag_(path.string()) {
  for (int i = 0; i < model.n(); ++i) {
    const std::string ns = "/robot" + std::to_string(i + 1);
    topics_.push_back({bag_channel(bag_, ns + "/camera/image_raw/compressed", "sensor_msgs/msg/CompressedImage"),
                       bag_channel(bag_, ns + "/camera/camera_info", "sensor_msgs/msg/CameraInfo"),
                       bag_channel(bag_, ns + "/odom", "nav_msgs/msg/Odometry"),
                       bag_channel(bag_, ns + "/measurement", "enclose_msgs/msg/TargetBearing"),
                       bag_channel(bag_, ns + "/cmd", "enclose_msgs/msg/UnicycleCommand")});
  }
  tf_ = bag_channel(bag_, "/tf", "tf2_msgs/msg/TFMessage");
  worker_.submit([this] { renderer_ = make_side_renderer(model_); });
}

RunBag::~RunBag() {
  try {
    close();
  } catch (const std::exception&) {  // NOLINT(bugprone-empty-catch): close() is how to see errors
  }
}

void RunBag::close() {
  if (closed_) return;
  closed_ = true;
  worker_.submit([this] {
    renderer_.reset();
    try {
      bag_.close();
    } catch (const io::BagError& e) { throw OutputError(e.what()); }
  });
  worker_.wait();
}

void RunBag::observe(const sim::Model& model, const sim::Snapshot& snap) {
  if (closed_ || source_.timings().images == last_images_) return;
  last_images_ = source_.timings().images;
  auto frame = std::make_shared<Frame>();
  frame->view = source_.last_view();
  frame->measured = source_.last_perception();
  frame->law = snap.law;
  frame->whole.resize(model.n());
  for (int i = 0; i < model.n(); ++i)
    if (source_.last_image_whole(i)) frame->whole[i] = source_.last_images()[i].clone();
  worker_.wait_for_room(8);  // the loop waits when the bag is this far behind (and sees its errors)
  worker_.submit([this, frame] { write_frame(*frame); });
}

void RunBag::write_frame(const Frame& f) {
  const sim::VisionMeasurementSource::View& v = f.view;
  const std::int64_t ns = std::llround(v.t * 1e9);
  const Eigen::Vector2d target = model_.target.position(v.t);
  const render::World world = sim::world_at(model_, model_.vision, v.pose, target, 0.0);
  const Eigen::Vector3d offset(model_.sensor_offset, 0, model_.vision.mount.height);
  std::vector<io::RosTransform> tf;
  for (int i = 0; i < model_.n(); ++i) {
    const std::string robot = "robot" + std::to_string(i + 1), optical = robot + "/camera_optical";
    const perception::CameraPose& reported = v.reported[i];
    cv::Mat gray = f.whole[i];
    if (gray.empty()) gray = renderer_->render_gray(render::camera_view(world, i, model_.vision.mount, v.pan[i]));
    std::vector<std::uint8_t> png;
    cv::imencode(".png", gray, png);
    const Topics& t = topics_[i];
    bag_write(bag_, t.image, ns, io::encode_compressed_image(ros_header(ns, optical), "png", png));
    bag_write(bag_, t.info, ns, io::encode_camera_info(ros_header(ns, optical), model_.vision.mount.model));
    const std::vector<io::RosTransform> robot_tf = robot_transforms(
        ns, robot, v.pose[i].x(), v.pose[i].y(), reported.heading, reported.pan, reported.tilt, offset);
    tf.insert(tf.end(), robot_tf.begin(), robot_tf.end());
    bag_write(bag_, t.odom, ns, io::encode_odometry(robot_odometry(robot_tf[0])));
    const perception::Measurement& m = f.measured[i];
    const double beta = m.valid ? m.beta : NAN;
    bag_write(bag_, t.measurement, ns,
              io::encode_target_bearing(ros_header(ns, optical), m.valid ? m.phi : NAN, beta,
                                        m.valid ? model_.target_radius / std::sin(beta) : NAN));
    const control::LawOutput& law = f.law[static_cast<std::size_t>(i)];
    bag_write(bag_, t.command, ns, io::encode_unicycle_command(ros_header(ns, robot + "/base_link"), law.v, law.w));
  }
  io::RosTransform target_tf;
  target_tf.header = ros_header(ns, "odom");
  target_tf.child_frame_id = "target";
  target_tf.translation = Eigen::Vector3d(target.x(), target.y(), 0);
  tf.push_back(target_tf);
  bag_write(bag_, tf_, ns, io::encode_tf_message(tf));
}

}  // namespace enclose::tools
