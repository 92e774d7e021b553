#pragma once
// run --bag: a vision run recorded as the ROS 2 bag its robots would have written
// (bag.mcap): per robot and camera frame its image (grey PNG, the whole frame perception
// read from, lossless), CameraInfo, Odometry, the measured bearing
// (enclose_msgs/msg/TargetBearing, NaN when not valid) and the command it drove with
// (enclose_msgs/msg/UnicycleCommand); on /tf every robot's base and camera as its compass
// and pan encoder reported them (what perception used), and the target. Replaying a
// robot's images from it (`enclose replay bag.mcap --image-topic /robot1/... --odom-topic
// /robot1/odom --tf-frames odom`) measures what the run measured.
//
// The whole frames are drawn by a renderer of its own on a worker thread (the loop's
// cameras render only where perception reads), as the video's tiles are.
#include <filesystem>
#include <memory>

#include "enclose/io/mcap.hpp"
#include "enclose/render/renderer.hpp"
#include "enclose/sim/background_worker.hpp"
#include "enclose/sim/simulator.hpp"
#include "enclose/sim/vision_source.hpp"

namespace enclose::tools {

class RunBag final : public sim::Observer {
 public:
  RunBag(const std::filesystem::path& path, const sim::Model& model, const sim::VisionMeasurementSource& source);
  ~RunBag() override;
  RunBag(const RunBag&) = delete;
  RunBag& operator=(const RunBag&) = delete;
  void observe(const sim::Model& model, const sim::Snapshot& snap) override;
  /// Writes what is queued and finishes the file; OutputError on a failed write.
  void close();

 private:
  struct Frame;
  void write_frame(const Frame& frame);  // on the worker

  const sim::Model& model_;
  const sim::VisionMeasurementSource& source_;
  io::McapWriter bag_;
  struct Topics {
    std::uint16_t image, info, odom, measurement, command;
  };
  std::vector<Topics> topics_;
  std::uint16_t tf_ = 0;
  std::int64_t last_images_ = 0;
  bool closed_ = false;
  std::unique_ptr<render::Renderer> renderer_;  ///< made and destroyed on the worker
  sim::BackgroundWorker worker_;                ///< last: its jobs use the rest
};

}  // namespace enclose::tools
