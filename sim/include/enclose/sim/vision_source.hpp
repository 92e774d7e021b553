#pragma once
/// @file
/// The vision measurement source: every robot's pan-tilt camera is rendered at the
/// camera rate, perception turns each image into phi and beta, and the controllers
/// act on those measured angles (sampled-data loop). Also models the pan servo,
/// pan-encoder and compass noise, the neighbour link (latency, loss), and the faults
/// it must survive: frames without the target (hold the last target estimate and
/// predict from odometry), outliers (rejected against that prediction), lost
/// neighbour messages (the last received bearing stays in use).

#include <array>
#include <chrono>
#include <deque>
#include <memory>
#include <ostream>
#include <random>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "enclose/perception/target.hpp"
#include "enclose/render/renderer.hpp"
#include "enclose/sim/dynamics.hpp"

namespace enclose::sim {

class BackgroundWorker;

/// Per robot: what the camera loop saw and did.
struct VisionRobotStats {
  std::int64_t frames = 0;
  std::int64_t valid = 0;         ///< perception gave a measurement that was used
  std::int64_t tracked = 0;       ///< ... followed from the last frame, no tag read
  std::int64_t held = 0;          ///< no usable measurement: predicted from the last target estimate
  std::int64_t outliers = 0;      ///< measurements rejected against the prediction
  std::int64_t unavailable = 0;   ///< held too long: the law got no measurement
  std::int64_t blind_frames = 0;  ///< injected: frames without an image
  std::int64_t wrong_detections = 0;  ///< injected: measurements moved off the target
  std::int64_t messages_lost = 0;     ///< this robot's bearings lost on the link
  std::int64_t messages_stale = 0;    ///< frames its neighbour had only a bearing older than link.timeout
  std::int64_t inside_target = 0;     ///< frames with the camera inside the target or a robot (no image)
  std::array<std::int64_t, 7> status{};  ///< perception::MeasurementStatus counts
  // Measured - true, over the frames whose measurement was used.
  double sum_phi = 0, sum2_phi = 0, max_phi = 0;
  double sum_beta = 0, sum2_beta = 0, max_beta = 0;
  std::int64_t error_samples = 0;
};

struct VisionTimings {
  double render_s = 0, perception_s = 0;
  std::int64_t images = 0;
  std::int64_t region_images = 0;  ///< of those, rendered only where perception reads
  std::int64_t full_rerenders = 0; ///< ... whose tags put an edge outside: rendered again whole
};

class VisionMeasurementSource final : public MeasurementSource {
 public:
  /// `log` (optional) receives vision.csv: one row per robot and frame, measured and true.
  /// `full_frames`: every camera renders whole images, whatever measurement.render says
  /// (for a video of what the cameras see).
  explicit VisionMeasurementSource(const Model& model, std::ostream* log = nullptr, bool full_frames = false);
  ~VisionMeasurementSource() override;

  void measure(const Model& model, const State& state, std::vector<Measurement>& out) override;
  /// The neighbours' bearings as received, extrapolated to t with the rate each
  /// message carries (link.compensate), at most link.timeout past the measurement.
  const std::vector<Measurement>* communicated(double t) override;

  const std::vector<VisionRobotStats>& stats() const { return stats_; }
  const VisionTimings& timings() const { return timings_; }
  /// The last frame of each robot (grey) and its perception result, for video.
  const std::vector<cv::Mat>& last_images() const { return images_; }
  const std::vector<perception::Measurement>& last_perception() const { return perceived_; }
  const std::vector<double>& pan() const { return pan_; }

 private:
  struct Sent {
    double deliver_at;
    double measured_at;
    double phi_rate;  ///< the sender's bearing rate estimate [rad/s]
    Measurement m;
  };
  const Model& model_;
  bool full_frames_;
  render::Renderer renderer_;
  std::vector<std::unique_ptr<perception::TargetPerception>> perception_;  // one tracker per camera
  std::vector<double> pan_;
  std::vector<bool> has_anchor_;
  std::vector<Eigen::Vector2d> anchor_;  ///< last target position each robot measured
  std::vector<int> held_frames_;
  std::vector<Measurement> received_;    ///< the neighbours' bearings as received
  std::vector<double> sent_at_;          ///< when the bearing in received_ was measured
  std::vector<Measurement> delivered_;   ///< the last message as delivered (before extrapolation)
  std::vector<double> delivered_rate_;
  std::vector<double> phi_rate_;         ///< each robot's own bearing rate estimate [rad/s]
  std::vector<std::deque<std::pair<double, double>>> rate_history_;  ///< (t, unwrapped phi) per robot
  std::vector<std::deque<Sent>> in_flight_;
  std::vector<VisionRobotStats> stats_;
  VisionTimings timings_;
  std::vector<cv::Mat> images_;
  std::vector<perception::Measurement> perceived_;
  std::mt19937_64 rng_;
  std::ostream* log_;
  double last_t_ = -1;
  /// Perceives robot i's frame while robot i + 1's renders; declared last, so that its
  /// thread is gone before anything a job uses.
  std::unique_ptr<BackgroundWorker> worker_;
};

/// summary.json's "vision" block: per robot measurement errors (bias, RMS, max of phi
/// and beta, against the truth) and fault counts; where the wall time went.
nlohmann::json vision_summary_json(const VisionMeasurementSource& source, double wall_time_s);

/// The model's measurement source with its defaults: the cameras (no log, regions as the
/// model says) for measurement.source: vision, exact geometry otherwise.
std::unique_ptr<MeasurementSource> make_measurement_source(const Model& model);


}  // namespace enclose::sim
