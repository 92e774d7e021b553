#pragma once
// The --video of a vision run (H.264 MP4, at --video-fps): a top-down map that follows the
// formation, with each robot's measured bearing and tangent lines (solid, its colour) over
// the true ones (dashed grey) and a scale bar, beside every robot's camera image with its
// fitted edges, tags and status drawn, and a legend.
//
// What it costs the loop: a copy of what a frame shows, on the loop's thread. The camera
// tiles are drawn at their display size in a process of their own (render_process.hpp: in
// this one llvmpipe would make the loop's frames wait for them), and the map and the
// encoding run on a worker thread, at most a few frames behind the loop (`enclose run
// --bench` reports the real-time factor with and without the video, and each stage's cost).
#include <atomic>
#include <filesystem>
#include <memory>

#include "enclose/render/renderer.hpp"
#include "enclose/sim/background_worker.hpp"
#include "enclose/sim/simulator.hpp"
#include "enclose/sim/vision_source.hpp"
#include "enclose/jobs/h264_writer.hpp"

namespace enclose::tools {

class TileProcess;  // render_process.hpp

class VisionVideo final : public sim::Observer {
 public:
  /// Throws OutputError naming the file when it cannot be opened for writing. One video
  /// frame per `frame_every` camera frames.
  VisionVideo(const std::filesystem::path& path, const sim::Model& model, const sim::VisionMeasurementSource& source,
              int frame_every = 1);
  ~VisionVideo() override;
  VisionVideo(const VisionVideo&) = delete;
  VisionVideo& operator=(const VisionVideo&) = delete;
  /// Rethrows (as OutputError) a failure of an earlier frame's writing.
  void observe(const sim::Model& model, const sim::Snapshot& snap) override;
  /// Writes the frames still queued and finishes the file (also done on destruction,
  /// errors swallowed there); what was written before a failure stays playable.
  void close();
  std::int64_t frames() const { return writer_.frames(); }
  /// Where the video's time went (read after close()): on its worker, the camera tiles
  /// (drawn there, or the wait for the tile process's answer), the map with the
  /// composition, the encoding; on the loop's thread, the copies of what a frame shows and
  /// the waits for the worker to catch up.
  struct Costs {
    double tiles_s = 0, map_s = 0, encode_s = 0;
    double loop_copy_s = 0, loop_wait_s = 0;
  };
  const Costs& costs() const { return costs_; }

 private:
  struct Frame;
  void draw_and_write(const Frame& frame);  // on the worker
  cv::Mat top_down(const Frame& frame);
  /// Every robot's tile drawn from the frame's view (from the tile process, or here if it
  /// has stopped); empty when every robot has a whole image of its own.
  std::vector<cv::Mat> drawn_tiles(const Frame& frame);
  cv::Mat camera_panel(const Frame& frame, int robot, const cv::Mat& drawn);
  /// ENCLOSE_VIDEO_TILES=here: no tile process (where processes cannot be started, or to
  /// compare the two).
  static bool tiles_drawn_here();
  void start_tiles_here(const std::string& why, bool warn);
  /// The map's window: centred on the formation and wide enough for all of it, eased from
  /// frame to frame so that it follows without jumping.
  void follow(const Frame& frame);

  const sim::Model& model_;
  const sim::VisionMeasurementSource& source_;
  std::filesystem::path path_;
  int frame_every_;
  double fps_;
  cv::Size size_;
  jobs::H264Writer writer_;
  render::CameraMount tile_mount_;  ///< the loop's camera scaled to the tile
  std::int64_t last_images_ = 0;
  std::int64_t camera_frames_ = 0;
  bool closed_ = false;
  Costs costs_;  ///< tiles, map and encode written by the worker's jobs, the rest by observe()
  // Touched only by the worker's jobs:
  std::unique_ptr<render::Renderer> tile_renderer_;  ///< made and destroyed on the worker (its GL context's thread)
  std::unique_ptr<TileProcess> tile_process_;        ///< the tiles' own process
  /// Whether frames ask the process for their tiles: false once it has failed (the worker
  /// then draws them itself; frames asked for before that are drawn here too).
  std::atomic<bool> tile_process_ready_{false};
  Eigen::Vector2d window_centre_ = Eigen::Vector2d::Zero();
  double window_half_width_ = 0;  ///< [m]; 0 until the first frame
  /// Declared last: its destructor runs the jobs still queued while the rest is alive.
  sim::BackgroundWorker worker_;
};

}  // namespace enclose::tools
