#include "enclose/sim/rendered_footage.hpp"

#include <cmath>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "enclose/render/degrade.hpp"
#include "enclose/render/world.hpp"
#include "enclose/sim/simulator.hpp"
#include "enclose/sim/vision_config.hpp"

namespace enclose::sim {
namespace {

/// Keeps the snapshots on the output grid (one per frame).
struct FrameGrid : Observer {
  std::vector<double>* times;
  std::vector<std::vector<Eigen::Vector3d>>* poses;
  std::vector<Eigen::Vector2d>* targets;
  void observe(const Model&, const Snapshot& snap) override {
    if (!snap.is_output) return;
    times->push_back(snap.t);
    poses->push_back(snap.pose);
    targets->push_back(snap.target);
  }
};

}  // namespace

RenderedFrameSource::RenderedFrameSource(const Model& model, const FootageOptions& options)
    : model_(model), options_(options), renderer_(model.vision.renderer) {
  if (options.robot < 0 || options.robot >= model.n())
    throw std::invalid_argument("robot = " + std::to_string(options.robot + 1) + ": the scenario has robots 1.." +
                                std::to_string(model.n()));
  if (!(options.fps > 0)) throw std::invalid_argument("fps must be > 0");
  if (!(options.duration > 0)) throw std::invalid_argument("duration must be > 0 s");
  Model m = model;
  m.duration = options.duration;
  m.integrator.output_rate = options.fps;
  m.measurement = MeasurementKind::ideal;
  IdealMeasurementSource ideal(m);
  FrameGrid grid;
  grid.times = &times_;
  grid.poses = &poses_;
  grid.targets = &targets_;
  simulate(m, ideal, grid);
}

cv::Size RenderedFrameSource::size() const {
  const perception::Intrinsics& K = model_.vision.mount.model.intrinsics;
  return {K.width, K.height};
}

io::TelemetrySample RenderedFrameSource::telemetry() const {
  const std::size_t k = index_ - 1;
  const Eigen::Vector3d& pose = poses_[k][options_.robot];
  io::TelemetrySample s;
  s.time = times_[k];
  s.pan = pan_;
  s.tilt = model_.vision.mount.tilt;
  s.heading = pose.z();
  s.x = pose.x();
  s.y = pose.y();
  return s;
}

bool RenderedFrameSource::next(perception::Frame& frame) {
  if (index_ >= times_.size()) return false;
  const std::size_t k = index_++;
  const render::World world = world_at(model_, model_.vision, poses_[k], targets_[k], 0.0);
  pan_ = render::pan_towards_target(world, options_.robot) +
         options_.pan_wobble * std::sin(2 * M_PI * options_.pan_wobble_hz * times_[k]);
  const render::Scene scene = render::camera_view(world, options_.robot, model_.vision.mount, pan_);
  cv::Mat image = renderer_.render(scene);
  if (model_.vision.degradations.any()) image = render::degrade(image, model_.vision.degradations, model_.seed + k);
  truth_ = render::compute_ground_truth(scene);
  frame = perception::Frame{};
  frame.image = image;
  frame.time = times_[k];
  frame.pose = perception::CameraPose::of(poses_[k][options_.robot].z(), pan_, model_.vision.mount.tilt,
                                          model_.vision.mount.height);
  return true;
}

}  // namespace enclose::sim
