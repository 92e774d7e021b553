#pragma once
// The --video of a vision run, one video frame per camera frame (H.264 MP4): a top-down
// map that follows the formation, with each robot's measured bearing and tangent lines
// (solid, its colour) over the true ones (dashed grey) and a scale bar, beside every
// robot's camera image with its fitted edges, tags and status drawn, and a legend.
#include <filesystem>
#include <opencv2/videoio.hpp>

#include "enclose/sim/simulator.hpp"
#include "enclose/sim/vision_source.hpp"

namespace enclose::tools {

class VisionVideo final : public sim::Observer {
 public:
  /// Throws std::runtime_error naming the file when it cannot be opened for writing.
  /// One video frame per `frame_every` camera frames (the source renders those whole).
  VisionVideo(const std::filesystem::path& path, const sim::Model& model, const sim::VisionMeasurementSource& source,
              int frame_every = 1);
  void observe(const sim::Model& model, const sim::Snapshot& snap) override;
  /// Finishes the file (also done on destruction); frames written so far stay playable.
  void close();
  std::int64_t frames() const { return frames_; }

 private:
  cv::Mat top_down(const sim::Model& model, const sim::Snapshot& snap);
  cv::Mat camera_panel(int robot) const;
  /// The map's window: centred on the formation and wide enough for all of it, eased from
  /// frame to frame so that it follows without jumping.
  void follow(const sim::Model& model, const sim::Snapshot& snap);

  const sim::VisionMeasurementSource& source_;
  cv::VideoWriter writer_;
  std::filesystem::path path_;
  std::int64_t last_images_ = 0;
  std::int64_t frames_ = 0;
  cv::Size size_;
  Eigen::Vector2d window_centre_ = Eigen::Vector2d::Zero();
  double window_half_width_ = 0;  ///< [m]; 0 until the first frame
};

}  // namespace enclose::tools
