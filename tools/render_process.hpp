#pragma once
// Camera images drawn in processes of their own. llvmpipe rasterizes every GL context of a
// process under its screen's one lock, so two renderers in one process take turns
// (`BM_RenderRegions` in render_bench: 1106 region images/s on two threads against 1059 on
// one), and the video's tiles drawn beside the loop held up its frames (1.26 against
// 0.80 ms per region image, `enclose run --bench`). A second process has a screen of its
// own. It is this executable again (`enclose __render-tiles` or `__render-frames`, not
// user commands), given the resolved scenario, then requests over a socket pair, answered
// in order:
//  - TileProcess: every robot's video tile of one video frame;
//  - FrameProcess: a camera frame of the loop itself, byte for byte what the loop's own
//    renderer would draw (sim::FrameRenderer), so that the loop renders on both cores.
#include <sys/types.h>

#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "enclose/render/renderer.hpp"
#include "enclose/sim/model.hpp"
#include "enclose/sim/vision_source.hpp"

namespace enclose::tools {

/// For an observer that draws the cameras itself on its worker thread (the video's tiles,
/// run --bag's whole frames) or a render process: call on that thread. Lowers the
/// calling thread's priority, so the loop's threads keep their pace on two busy cores, and
/// makes a renderer of the scenario's options for it (its GL context current on that
/// thread; destroy it there).
std::unique_ptr<render::Renderer> make_side_renderer(const sim::Model& model);

/// The loop's camera at the video tile's size (at most `max_width` x `max_height`): the
/// same view, pixel centres mapped as (u + 1/2) s - 1/2; distortion is in normalised
/// coordinates and stays.
render::CameraMount scaled_mount(const render::CameraMount& mount, int max_width, int max_height);

/// Every robot's tile of one video frame, grey, drawn by `renderer` from the cameras' view.
std::vector<cv::Mat> render_tiles(render::Renderer& renderer, const sim::Model& model,
                                  const render::CameraMount& tile_mount,
                                  const sim::VisionMeasurementSource::View& view);

/// A child process of this executable and the socket to it: started with the resolved
/// scenario and a few integers of settings (the first: the renderer's shader_regions);
/// sends and receives whole messages.
class RenderProcess {
 public:
  /// ok() is false where it cannot start (no /proc/self/exe, spawn refused, the scenario
  /// not read back); why() says why.
  RenderProcess(const char* subcommand, const sim::Model& model, const std::vector<std::int32_t>& settings);
  ~RenderProcess();
  RenderProcess(const RenderProcess&) = delete;
  RenderProcess& operator=(const RenderProcess&) = delete;
  bool ok() const { return fd_ >= 0; }
  const std::string& why() const { return why_; }
  /// Any thread; false if the process is gone (the receiving side then finds it so).
  bool send(const void* data, std::size_t n);
  /// One thread at a time; false (and the process stopped, why() set) if it failed.
  bool receive(void* data, std::size_t n);
  void stop(const std::string& why);

 private:
  std::mutex send_mutex_;  ///< send() against stop(): the socket is not closed under a send
  int fd_ = -1;            ///< our end of the socket pair
  pid_t pid_ = -1;
  std::string why_;
};

class TileProcess {
 public:
  TileProcess(const sim::Model& model, const render::CameraMount& tile_mount);
  bool ok() const { return process_.ok(); }
  const std::string& why() const { return process_.why(); }
  /// Asks for the tiles of `view` (any thread; requests queue up in order, so the process
  /// draws a frame while the video encodes the one before); false if it is gone.
  bool request(const sim::VisionMeasurementSource::View& view);
  /// The tiles of the oldest request not yet received (the video's worker).
  bool receive(std::vector<cv::Mat>& tiles);

 private:
  RenderProcess process_;
  int robots_;
  cv::Size tile_;
};

class FrameProcess final : public sim::FrameRenderer {
 public:
  explicit FrameProcess(const sim::Model& model);
  bool ok() const { return process_.ok(); }
  const std::string& why() const { return process_.why(); }
  bool request(double t, const std::vector<Eigen::Vector3d>& pose, int robot, double pan,
               const std::vector<cv::Rect>& regions) override;
  cv::Mat receive() override;

 private:
  RenderProcess process_;
  cv::Size image_;
  std::deque<std::vector<cv::Rect>> pending_;  ///< the requests' rectangles, oldest first
};

/// The loop's frames drawn in a process of their own unless ENCLOSE_LOOP_RENDER=here (or
/// the process cannot start: then null, with a warning on stderr). For vision runs whose
/// cameras render regions and no degradations; null otherwise.
std::unique_ptr<FrameProcess> start_frame_process(const sim::Model& model);

/// `enclose __render-tiles` / `__render-frames`: the process's side, on standard input
/// and output; returns its exit code.
int serve_tiles();
int serve_frames();

}  // namespace enclose::tools
