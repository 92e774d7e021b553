#pragma once
// The --video of a vision run: a top-down view of robots, target and formation beside
// every robot's camera image with its detected edges and tags drawn, one video frame
// per camera frame, written as MP4 (OpenCV's FFmpeg backend).
#include <filesystem>
#include <opencv2/videoio.hpp>

#include "enclose/sim/simulator.hpp"
#include "enclose/sim/vision_source.hpp"

namespace enclose::tools {

class VisionVideo final : public sim::Observer {
 public:
  /// Throws std::runtime_error naming the file when it cannot be opened for writing.
  VisionVideo(const std::filesystem::path& path, const sim::Model& model, const sim::VisionMeasurementSource& source);
  void observe(const sim::Model& model, const sim::Snapshot& snap) override;
  /// Finishes the file (also done on destruction); frames written so far stay playable.
  void close();
  std::int64_t frames() const { return frames_; }

 private:
  cv::Mat top_down(const sim::Model& model, const sim::Snapshot& snap) const;
  cv::Mat camera_panel(int robot) const;

  const sim::VisionMeasurementSource& source_;
  cv::VideoWriter writer_;
  std::filesystem::path path_;
  std::int64_t last_images_ = 0;
  std::int64_t frames_ = 0;
  cv::Size size_;
};

}  // namespace enclose::tools
