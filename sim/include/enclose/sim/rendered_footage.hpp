#pragma once
/// @file
/// The renderer as a frame source: one robot's camera over a scenario run with ideal
/// measurements, frame by frame at a fixed rate, with its telemetry (pan, tilt,
/// heading, position) and ground truth. `enclose footage make` writes such footage
/// as a video with calibration, telemetry and truth files, for `enclose replay`.

#include <vector>

#include "enclose/io/frame_source.hpp"
#include "enclose/render/ground_truth.hpp"
#include "enclose/render/renderer.hpp"
#include "enclose/sim/model.hpp"

namespace enclose::sim {

struct FootageOptions {
  int robot = 0;  ///< 0-based
  double fps = 30.0;
  double duration = 10.0;  ///< [s]
  /// The pan servo's tracking error, a sinusoid [rad] at pan_wobble_hz, so the target
  /// moves in the image as it does behind a real servo.
  double pan_wobble = 0.08;
  double pan_wobble_hz = 0.4;
};

class RenderedFrameSource final : public io::FrameSource {
 public:
  /// Simulates the scenario with ideal measurements first (cheap), then renders on demand.
  RenderedFrameSource(const Model& model, const FootageOptions& options);
  bool next(perception::Frame& frame) override;
  cv::Size size() const override;
  std::optional<std::size_t> frame_count() const override { return times_.size(); }
  std::string name() const override { return model_.name + " robot " + std::to_string(options_.robot + 1); }

  /// Of the frame last returned by next().
  const render::GroundTruth& truth() const { return truth_; }
  io::TelemetrySample telemetry() const;

 private:
  const Model& model_;
  FootageOptions options_;
  render::Renderer renderer_;
  std::vector<double> times_;
  std::vector<std::vector<Eigen::Vector3d>> poses_;
  std::vector<Eigen::Vector2d> targets_;
  std::size_t index_ = 0;
  double pan_ = 0;
  render::GroundTruth truth_;
};

}  // namespace enclose::sim
