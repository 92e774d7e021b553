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
#include <memory>
#include <ostream>
#include <random>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "enclose/perception/target.hpp"
#include "enclose/render/renderer.hpp"
#include "enclose/render/world.hpp"
#include "enclose/sim/bearing_estimator.hpp"
#include "enclose/sim/measurement_source.hpp"

namespace enclose::sim {

class BackgroundWorker;

/// Per robot: what the camera loop saw and did.
struct VisionRobotStats {
  std::int64_t frames = 0;
  std::int64_t valid = 0;             ///< perception gave a measurement that was used
  std::int64_t tracked = 0;           ///< ... followed from the last frame, no tag read
  std::int64_t held = 0;              ///< no usable measurement: predicted from the last target estimate
  std::int64_t outliers = 0;          ///< measurements rejected against the prediction
  std::int64_t unavailable = 0;       ///< held too long: the law got no measurement
  std::int64_t blind_frames = 0;      ///< injected: frames without an image
  std::int64_t wrong_detections = 0;  ///< injected: measurements moved off the target
  std::int64_t inside_target = 0;     ///< frames with the camera inside the target or a robot (no image)
  std::array<std::int64_t, perception::kMeasurementStatusCount> status{};  ///< per perception::MeasurementStatus
  // Measured - true, over the frames whose measurement was used.
  double sum_phi = 0, sum2_phi = 0, max_phi = 0;
  double sum_beta = 0, sum2_beta = 0, max_beta = 0;
  std::int64_t error_samples = 0;
};

struct VisionTimings {
  double render_s = 0, perception_s = 0;  ///< render_s: the main thread's, waits for remote frames included
  std::int64_t remote_images = 0;         ///< drawn by the FrameRenderer
  double measure_s = 0;    ///< wall time inside measure() (render, waiting on perception, estimator, link)
  double estimator_s = 0;  ///< of that: the outlier gate, hold and predict, the pan servo and the link
  std::int64_t images = 0;
  std::int64_t region_images = 0;   ///< of those, rendered only where perception reads
  std::int64_t full_rerenders = 0;  ///< ... whose tags put an edge outside: rendered again whole
};

/// Everything the camera loop carries from one frame to the next, stage by stage: the pan
/// servos' angles (servo_pan), each camera's track (the perceiver's, passed to it), the
/// estimator's target estimates (estimate_bearing), the neighbour link's queues, the noise
/// generator and the counts. Part of the run's State (State::source).
struct VisionLoopState final : SourceState {
  std::vector<double> pan;                     ///< per robot pan angle [rad]
  std::vector<perception::TrackState> tracks;  ///< per camera
  EstimatorState estimator;                    ///< the outlier gate's and hold's (bearing_estimator.hpp)
  LinkState link;                              ///< the neighbour link's queues and counts (neighbour_link.hpp)
  std::vector<VisionRobotStats> stats;
  std::mt19937_64 rng;
  double last_t = -1;  ///< the last frame's time (none yet: negative)

  std::unique_ptr<SourceState> clone() const override { return std::make_unique<VisionLoopState>(*this); }
};

/// Draws some cameras' frames somewhere else (another process: tools/render_process.hpp),
/// while the loop draws the others. One process's GL contexts take turns in llvmpipe; a
/// second process's do not. The frames must be those the loop's own renderer would draw,
/// byte for byte (loop_renderer_options()).
class FrameRenderer {
 public:
  virtual ~FrameRenderer() = default;
  /// Asks for robot `robot`'s frame at time t, the robots at `pose`, its camera panned by
  /// `pan`, drawn only inside `regions` (not empty); false if it cannot be asked now.
  virtual bool request(double t, const std::vector<Eigen::Vector3d>& pose, int robot, double pan,
                       const std::vector<cv::Rect>& regions) = 0;
  /// The oldest frame asked for and not yet received: grey, the image's size, black
  /// outside its regions; empty if it failed (the loop then draws it itself).
  virtual cv::Mat receive() = 0;
};

/// The vision loop's part of a run's State; std::logic_error when the run is not one.
const VisionLoopState& vision_state(const State& state);

class VisionMeasurementSource final : public MeasurementSource {
 public:
  /// `log` (optional) receives vision.csv: one row per robot and frame, measured and true.
  explicit VisionMeasurementSource(const Model& model, std::ostream* log = nullptr);
  ~VisionMeasurementSource() override;

  std::unique_ptr<SourceState> initial_state(const Model& model) const override;
  void measure(const Model& model, double t, const std::vector<Eigen::Vector3d>& pose, SourceState* state,
               std::vector<BearingMeasurement>& out) override;
  /// The neighbours' bearings as received, extrapolated to t with the rate each
  /// message carries (link.compensate), at most link.timeout past the measurement.
  const std::vector<BearingMeasurement>* communicated(double t, const SourceState* state) override;

  /// Where the wall time went (not state: it differs between identical runs).
  const VisionTimings& timings() const { return timings_; }
  /// Region frames of the first `robots` robots (a share of the cameras) are drawn by
  /// `frames` from now on, in parallel with the loop's own (asked for before the loop
  /// draws the others); a frame it fails is drawn here.
  void set_frame_renderer(std::unique_ptr<FrameRenderer> frames, int robots);
  /// The last frame of each robot (grey) and its perception result, for video. A tracking
  /// camera's image holds only the regions its perception read (black elsewhere) unless
  /// last_image_whole(): a video draws its own view of such a frame from last_view().
  const std::vector<cv::Mat>& last_images() const { return images_; }
  const std::vector<perception::Measurement>& last_perception() const { return perceived_; }
  bool last_image_whole(int robot) const { return whole_[static_cast<std::size_t>(robot)] != 0; }
  /// Where the cameras were when the last frame was taken: its time, the robots' true
  /// poses, each camera's true pan (as rendered, before the servo moved it), and the
  /// camera pose perception was given (the compass and pan encoder readings, with their noise).
  struct View {
    double t = 0;
    std::vector<Eigen::Vector3d> pose;
    std::vector<double> pan;
    std::vector<perception::CameraPose> reported;
  };
  const View& last_view() const { return view_; }

 private:
  /// The frame of every robot, perceived (phase 1 of measure()).
  struct Job;
  void render_and_perceive(const Model& model, double t, const std::vector<Eigen::Vector3d>& pose, VisionLoopState& vs,
                           std::vector<Job>& jobs);
  /// Robot i's frame drawn here (only `regions` unless empty; blank: nothing in view).
  void draw_frame(const Model& model, double t, const render::World& world, const VisionLoopState& vs, int i,
                  const std::vector<cv::Rect>& regions, bool blank, Job& job);
  /// Robot i's frame perceived (on the worker), from its track in the run's state.
  void perceive_frame(double t, VisionLoopState& vs, int i, Job& job);

  const Model& model_;
  render::Renderer renderer_;
  std::vector<std::unique_ptr<perception::TargetPerception>> perception_;  // one per camera; state in VisionLoopState
  std::vector<BearingMeasurement> received_;                               ///< communicated()'s answer
  VisionTimings timings_;
  std::vector<cv::Mat> images_;
  std::vector<perception::Measurement> perceived_;
  std::vector<char> whole_;
  View view_;
  std::ostream* log_;
  /// Perceives robot i's frame while robot i + 1's renders; declared last, so that its
  /// thread is gone before anything a job uses.
  std::unique_ptr<BackgroundWorker> worker_;
  std::unique_ptr<FrameRenderer> remote_;  ///< draws the frames of robots < remote_robots_
  int remote_robots_ = 0;
};

/// The renderer settings of the loop's own cameras (region frames rasterized on the
/// calling thread).
render::RendererOptions loop_renderer_options(const Model& model);

/// summary.json's "vision" block: per robot measurement errors (bias, RMS, max of phi
/// and beta, against the truth) and fault counts; where the wall time went.
nlohmann::json vision_summary_json(const State& state, const VisionMeasurementSource& source, double wall_time_s);

/// The model's measurement source with its defaults: the cameras (no log, regions as the
/// model says) for measurement.source: vision, exact geometry otherwise.
std::unique_ptr<MeasurementSource> make_measurement_source(const Model& model);

}  // namespace enclose::sim
