#pragma once
/// @file
/// Recorded footage through perception, and optionally the commands one robot's law
/// would issue from it (open loop): the pipeline behind `enclose replay`, for programs
/// that replay footage without the CLI.

#include <array>
#include <atomic>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "enclose/io/frame_source.hpp"
#include "enclose/perception/target.hpp"
#include "enclose/sim/model.hpp"

namespace enclose::sim {

/// A neighbour's bearing by time (its valid measurements), for a follower's phi_next.
struct BearingTrack {
  std::vector<double> t, phi;
  /// phi at `time`, interpolated; false outside the track (0.1 s of slack each end).
  bool at(double time, double* phi_out) const;
};

/// A measurements.csv of `enclose replay` (columns time, phi, valid) as a BearingTrack.
/// Throws std::runtime_error naming the file, line and column for bad input.
BearingTrack read_bearing_track(const std::string& path);

/// The open-loop controller: robot `robot` (1-based) of `scenario` runs its law on the
/// footage's measurements; its neighbour's bearing comes from `neighbour` when given,
/// else from the scenario itself run with ideal measurements.
struct OpenLoopController {
  Model scenario;
  int robot = 1;
  std::optional<BearingTrack> neighbour;
};

/// Throws std::runtime_error naming --robot when the robot is not one of the scenario's
/// (replay_footage checks it too; the CLI checks before it touches its output folder).
void check_controller(const OpenLoopController& controller);

/// What the law issued at one frame.
struct OpenLoopCommand {
  bool valid = false;  ///< a valid measurement and a neighbour bearing: the law ran
  double v = 0, w = 0, vhat = 0;
  double e_beta = 0, e_alpha = 0;  ///< NaN when not valid
  double phi_next = 0;
};

struct ReplayOptions {
  perception::CameraModel camera;
  perception::TargetSpec target;
  perception::PerceptionOptions perception;
  std::optional<OpenLoopController> controller;
  const std::atomic<bool>* stop = nullptr;  ///< set (e.g. from SIGINT): stop after the frame
  /// Whether the footage was coded lossily (perception::Frame::lossy), overriding what its
  /// source says (a video or JPEG is, a raw or PNG image is not): a bag of raw frames
  /// decoded from a video still carries the video's ringing and half-resolution colour.
  std::optional<bool> lossy;
  /// Perception threads. Frames perceived while no track chains them (acquiring: most of a
  /// real recording, where the target is absent or far) are perceived this many at once,
  /// each from the track state the one before it left; where a frame does start a track,
  /// the frames perceived ahead of it are perceived again from it, so the measurements are
  /// those of one thread, in the frames' order. 0: the machine's cores (at most 8).
  int threads = 0;
};

/// Receives every frame as it is replayed (the CLI writes its CSV rows and video here).
class ReplaySink {
 public:
  virtual ~ReplaySink() = default;
  /// `command` is null without a controller.
  virtual void frame(const perception::Frame& frame, const perception::Measurement& m,
                     const OpenLoopCommand* command) = 0;
};

struct ReplaySummary {
  std::size_t frames = 0, valid = 0, tracked = 0;
  /// Frames whose camera pose (yaw, tilt) the source knew (TF, odometry, telemetry): their
  /// phi is in the world frame; the others' in the camera's own level frame.
  std::size_t frames_with_pose = 0;
  double jitter_phi = 0, jitter_beta = 0;  ///< std. dev. of the change between consecutive valid frames [rad]
  double decode_s = 0;                     ///< decoding the frames (the reading thread's wall time)
  /// Perceiving them (the perception threads' CPU time): the frames perceived with no track
  /// (the tag search, the silhouette acquisition) and with one (the predicted edges, the
  /// tags every tag_interval frames).
  double acquisition_s = 0, tracking_s = 0;
  double perception_s() const { return acquisition_s + tracking_s; }
  std::size_t frames_acquiring = 0, frames_tracking = 0;
  /// Frames perceived ahead of a frame that started a track, perceived again from it.
  std::size_t frames_perceived_again = 0;
  std::size_t coarse_looks_redone = 0;  ///< coarse tag looks a first look after them overturned
  /// Frames by the tag search they got (perception::TagLook: none, coarse, first, full).
  std::array<std::size_t, 4> tag_looks{};
  int threads = 1;
  double wall_s = 0;  ///< replay_footage's own wall time, first frame's decoding to the last sink call
  bool interrupted = false;
  std::optional<std::size_t> frames_announced;  ///< what the container says it holds
  /// The container announced more frames than it gave (a copy cut short, a recorder that died).
  bool truncated() const { return !interrupted && frames_announced && frames < *frames_announced; }
  /// summary.json's fields (the CLI adds the file names and warnings).
  nlohmann::json to_json() const;
  /// The frame measurements.csv's phi is in, in words: "world", "camera" (no pose on any
  /// frame: from the optical axis, tilt unknown) or both, with the counts.
  std::string phi_frame() const;
};

/// Replays `source` to its end (or the stop flag). Throws std::runtime_error for a
/// controller robot outside the scenario, perception::ImageError for a bad frame.
ReplaySummary replay_footage(io::FrameSource& source, const ReplayOptions& options, ReplaySink& sink);

}  // namespace enclose::sim
