#include "render_process.hpp"

#include <poll.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <iostream>

#include "enclose/render/world.hpp"
#include "enclose/sim/scenario.hpp"
#include "enclose/sim/vision_config.hpp"
#include "enclose/sim/vision_readers.hpp"

extern char** environ;

namespace enclose::tools {

namespace {

constexpr std::uint32_t kMagic = 0x54434e45;  // "ENCT"
constexpr int kReplyTimeoutMs = 60000;        // an image takes about a millisecond; a minute is a dead process

/// All of `n` bytes to the socket; false when the other end is gone (no SIGPIPE).
bool send_all(int fd, const void* data, std::size_t n) {
  const char* p = static_cast<const char*>(data);
  while (n > 0) {
    const ssize_t k = ::send(fd, p, n, MSG_NOSIGNAL);
    if (k < 0 && errno == EINTR) continue;
    if (k <= 0) return false;
    p += k;
    n -= static_cast<std::size_t>(k);
  }
  return true;
}

/// All of `n` bytes; false on end of file, an error, or (timeout_ms >= 0) silence that long.
bool read_all(int fd, void* data, std::size_t n, int timeout_ms = -1) {
  char* p = static_cast<char*>(data);
  while (n > 0) {
    if (timeout_ms >= 0) {
      pollfd pfd{fd, POLLIN, 0};
      const int r = ::poll(&pfd, 1, timeout_ms);
      if (r < 0 && errno == EINTR) continue;
      if (r <= 0) return false;
    }
    const ssize_t k = ::read(fd, p, n);
    if (k < 0 && errno == EINTR) continue;
    if (k <= 0) return false;
    p += k;
    n -= static_cast<std::size_t>(k);
  }
  return true;
}

/// The process's side of the start: the scenario and the settings, then "ready".
/// `serve` answers requests until end of file; returns the exit code.
int serve(const std::function<int(const sim::Model&, const std::vector<std::int32_t>&)>& serve_requests) {
  // Standard output carries the images: nothing else may be written there.
  std::cout.setstate(std::ios::failbit);
  std::uint32_t magic = 0, length = 0, count = 0;
  if (!read_all(STDIN_FILENO, &magic, sizeof magic) || magic != kMagic || !read_all(STDIN_FILENO, &length, 4)) {
    std::cerr << "enclose: __render-tiles and __render-frames draw images for enclose itself; not commands\n";
    return 2;
  }
  std::string yaml(length, '\0');
  if (!read_all(STDIN_FILENO, yaml.data(), length) || !read_all(STDIN_FILENO, &count, 4) || count > 64) return 1;
  std::vector<std::int32_t> settings(count);
  if (!read_all(STDIN_FILENO, settings.data(), count * sizeof(std::int32_t))) return 1;
  try {
    sim::Model model = sim::parse_scenario(yaml, "the run's scenario", {}, sim::vision_file_readers());
    // The first setting of every process: the renderer's shader regions (a command-line
    // option, not a key of the file).
    if (settings.empty()) return 1;
    model.vision.renderer.shader_regions = settings[0] != 0;
    return serve_requests(model, std::vector<std::int32_t>(settings.begin() + 1, settings.end()));
  } catch (const std::exception& e) {
    std::cerr << "enclose: warning: a render process: " << e.what() << "\n";
    return 1;
  }
}

bool say_ready() {
  const std::uint8_t ready = 1;
  return send_all(STDOUT_FILENO, &ready, 1);
}

}  // namespace

std::unique_ptr<render::Renderer> make_side_renderer(const sim::Model& model) {
  // Below the loop's threads: this one takes the CPU they leave (the loop waits only when
  // it falls far behind).
  setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 10);
  render::RendererOptions o = model.vision.renderer;
  // llvmpipe's threads as they are: settled by the loop's renderer, made first, in the run's
  // process; llvmpipe's own default in a tile process, which has no other renderer.
  o.rasterizer_threads = -1;
  return std::make_unique<render::Renderer>(o);
}

render::CameraMount scaled_mount(const render::CameraMount& mount, int max_width, int max_height) {
  render::CameraMount m = mount;
  perception::Intrinsics& k = m.model.intrinsics;
  const double s = std::min(double(max_width) / k.width, double(max_height) / k.height);
  k.width = std::max(1, static_cast<int>(std::lround(k.width * s)));
  k.height = std::max(1, static_cast<int>(std::lround(k.height * s)));
  k.fx *= s;
  k.fy *= s;
  k.cx = (k.cx + 0.5) * s - 0.5;
  k.cy = (k.cy + 0.5) * s - 0.5;
  return m;
}

std::vector<cv::Mat> render_tiles(render::Renderer& renderer, const sim::Model& model,
                                  const render::CameraMount& tile_mount, const sim::VisionMeasurementSource::View& v) {
  const render::World world = sim::world_at(model, model.vision, v.pose, model.target.position(v.t), 0.0);
  std::vector<cv::Mat> tiles;
  for (int i = 0; i < model.n(); ++i)
    tiles.push_back(
        renderer.render_gray(render::camera_view(world, i, tile_mount, v.pan[static_cast<std::size_t>(i)])));
  return tiles;
}

// ---- RenderProcess ----

RenderProcess::RenderProcess(const char* subcommand, const sim::Model& model,
                             const std::vector<std::int32_t>& settings) {
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) {
    why_ = "no /proc/self/exe (" + ec.message() + ")";
    return;
  }
  int sv[2];
  if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv) != 0) {
    why_ = std::string("socketpair: ") + std::strerror(errno);
    return;
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, sv[1], STDIN_FILENO);
  posix_spawn_file_actions_adddup2(&actions, sv[1], STDOUT_FILENO);
  const std::string exe = self.string();
  std::string arg0 = "enclose", arg1 = subcommand;
  char* argv[] = {arg0.data(), arg1.data(), nullptr};
  const int rc = ::posix_spawn(&pid_, exe.c_str(), &actions, nullptr, argv, environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(sv[1]);
  if (rc != 0) {
    ::close(sv[0]);
    pid_ = -1;
    why_ = std::string("cannot start ") + exe + " (" + std::strerror(rc) + ")";
    return;
  }
  fd_ = sv[0];
  // The scenario as resolved (every default filled in, --set applied) and the settings the
  // command line gives, not keys of the file.
  const std::string yaml = sim::resolved_scenario_yaml(model);
  const auto length = static_cast<std::uint32_t>(yaml.size());
  const auto count = static_cast<std::uint32_t>(settings.size());
  std::uint8_t ready = 0;
  if (!send(&kMagic, sizeof kMagic) || !send(&length, 4) || !send(yaml.data(), yaml.size()) || !send(&count, 4) ||
      !send(settings.data(), settings.size() * sizeof(std::int32_t)) || !receive(&ready, 1) || ready != 1)
    stop("it did not start (its message, if any, is above)");
}

RenderProcess::~RenderProcess() { stop(""); }

bool RenderProcess::send(const void* data, std::size_t n) {
  const std::lock_guard<std::mutex> lock(send_mutex_);
  return fd_ >= 0 && send_all(fd_, data, n);
}

bool RenderProcess::receive(void* data, std::size_t n) {
  if (fd_ < 0) return false;  // only the receiving thread closes it
  if (read_all(fd_, data, n, kReplyTimeoutMs)) return true;
  stop("it stopped answering");
  return false;
}

void RenderProcess::stop(const std::string& why) {
  {
    const std::lock_guard<std::mutex> lock(send_mutex_);
    if (!why.empty() && why_.empty()) why_ = why;
    if (fd_ >= 0) ::close(fd_);  // end of file: the process exits
    fd_ = -1;
  }
  if (pid_ > 0) {
    int status = 0;
    while (::waitpid(pid_, &status, 0) < 0 && errno == EINTR) {}
  }
  pid_ = -1;
}

// ---- TileProcess: every robot's video tile per request ----

TileProcess::TileProcess(const sim::Model& model, const render::CameraMount& tile_mount)
    : process_("__render-tiles", model,
               {model.vision.renderer.shader_regions ? 1 : 0, tile_mount.model.intrinsics.width,
                tile_mount.model.intrinsics.height}),
      robots_(model.n()),
      tile_(tile_mount.model.intrinsics.width, tile_mount.model.intrinsics.height) {}

bool TileProcess::request(const sim::VisionMeasurementSource::View& view) {
  const auto n = static_cast<std::uint32_t>(robots_);
  std::vector<double> message = {static_cast<double>(n), view.t};
  for (std::uint32_t i = 0; i < n; ++i) {
    const Eigen::Vector3d& p = view.pose[i];
    message.insert(message.end(), {p.x(), p.y(), p.z(), view.pan[i]});
  }
  return process_.send(message.data(), message.size() * sizeof(double));
}

bool TileProcess::receive(std::vector<cv::Mat>& tiles) {
  tiles.assign(static_cast<std::size_t>(robots_), cv::Mat());
  for (cv::Mat& tile : tiles) {
    tile.create(tile_, CV_8UC1);
    if (!process_.receive(tile.data, tile.total())) return false;
  }
  return true;
}

int serve_tiles() {
  return serve([](const sim::Model& model, const std::vector<std::int32_t>& settings) {
    if (settings.size() != 2) return 1;
    const render::CameraMount mount = scaled_mount(model.vision.mount, settings[0], settings[1]);
    if (mount.model.intrinsics.width != settings[0] || mount.model.intrinsics.height != settings[1])
      throw std::runtime_error("the tile's size does not follow from the scenario's camera");
    const std::unique_ptr<render::Renderer> renderer = make_side_renderer(model);
    if (!say_ready()) return 1;
    const auto n = static_cast<std::size_t>(model.n());
    std::vector<double> request(2 + 4 * n);
    sim::VisionMeasurementSource::View view;
    view.pose.resize(n);
    view.pan.resize(n);
    while (read_all(STDIN_FILENO, request.data(), request.size() * sizeof(double))) {
      if (request[0] != static_cast<double>(n)) throw std::runtime_error("a request for another formation");
      view.t = request[1];
      for (std::size_t i = 0; i < n; ++i) {
        view.pose[i] = {request[2 + 4 * i], request[3 + 4 * i], request[4 + 4 * i]};
        view.pan[i] = request[5 + 4 * i];
      }
      for (const cv::Mat& tile : render_tiles(*renderer, model, mount, view))
        if (!send_all(STDOUT_FILENO, tile.data, tile.total())) return 1;
    }
    return 0;  // the video is done: end of file
  });
}

// ---- FrameProcess: the loop's own frames ----

FrameProcess::FrameProcess(const sim::Model& model)
    : process_("__render-frames", model, {model.vision.renderer.shader_regions ? 1 : 0}),
      image_(model.vision.mount.model.intrinsics.width, model.vision.mount.model.intrinsics.height) {}

bool FrameProcess::request(double t, const std::vector<Eigen::Vector3d>& pose, int robot, double pan,
                           const std::vector<cv::Rect>& regions) {
  // The rectangles as the renderer reads them back: each clipped to the image.
  const cv::Rect image(0, 0, image_.width, image_.height);
  std::vector<cv::Rect> clipped;
  for (const cv::Rect& r : regions)
    if ((r & image).area() > 0) clipped.push_back(r & image);
  std::vector<double> message = {static_cast<double>(pose.size()), t, static_cast<double>(robot), pan,
                                 static_cast<double>(clipped.size())};
  for (const Eigen::Vector3d& p : pose) message.insert(message.end(), {p.x(), p.y(), p.z()});
  for (const cv::Rect& r : clipped)
    message.insert(message.end(), {double(r.x), double(r.y), double(r.width), double(r.height)});
  if (clipped.empty() || !process_.send(message.data(), message.size() * sizeof(double))) return false;
  pending_.push_back(clipped);
  return true;
}

cv::Mat FrameProcess::receive() {
  if (pending_.empty()) return {};
  const std::vector<cv::Rect> rects = pending_.front();
  pending_.pop_front();
  cv::Mat out(image_, CV_8UC1, cv::Scalar(0));
  std::vector<std::uint8_t> buffer;
  for (const cv::Rect& r : rects) {
    buffer.resize(static_cast<std::size_t>(r.area()));
    if (!process_.receive(buffer.data(), buffer.size())) {
      pending_.clear();  // the process is stopped: nothing more will come
      return {};
    }
    cv::Mat(r.height, r.width, CV_8UC1, buffer.data()).copyTo(out(r));
  }
  return out;
}

std::unique_ptr<FrameProcess> start_frame_process(const sim::Model& model) {
  if (model.measurement != sim::MeasurementKind::vision || model.vision.loop.geometric_perception ||
      !model.vision.loop.render_regions || model.vision.degradations.any() || model.n() < 2)
    return nullptr;
  const char* where = std::getenv("ENCLOSE_LOOP_RENDER");
  if (where && std::string(where) == "here") return nullptr;
  auto p = std::make_unique<FrameProcess>(model);
  if (p->ok()) return p;
  std::cerr << "enclose: warning: every camera frame is drawn in this process (a second render process: " << p->why()
            << "); the loop runs slower\n";
  return nullptr;
}

int serve_frames() {
  return serve([](const sim::Model& model, const std::vector<std::int32_t>& settings) {
    if (!settings.empty()) return 1;
    // The loop's own renderer settings: its frames, byte for byte.
    render::Renderer renderer(sim::loop_renderer_options(model));
    if (!say_ready()) return 1;
    const auto n = static_cast<std::size_t>(model.n());
    std::vector<double> head(5);
    std::vector<Eigen::Vector3d> pose(n);
    while (read_all(STDIN_FILENO, head.data(), head.size() * sizeof(double))) {
      const std::size_t rects = static_cast<std::size_t>(head[4]);
      if (head[0] != static_cast<double>(n) || rects > 64) throw std::runtime_error("a malformed frame request");
      std::vector<double> body(3 * n + 4 * rects);
      if (!read_all(STDIN_FILENO, body.data(), body.size() * sizeof(double))) return 1;
      for (std::size_t i = 0; i < n; ++i) pose[i] = {body[3 * i], body[3 * i + 1], body[3 * i + 2]};
      std::vector<cv::Rect> regions;
      for (std::size_t k = 0; k < rects; ++k) {
        const double* r = &body[3 * n + 4 * k];
        regions.emplace_back(static_cast<int>(r[0]), static_cast<int>(r[1]), static_cast<int>(r[2]),
                             static_cast<int>(r[3]));
      }
      const double t = head[1];
      const int robot = static_cast<int>(head[2]);
      const render::World world = sim::world_at(model, model.vision, pose, model.target.position(t), 0.0);
      const cv::Mat gray =
          renderer.render_gray(render::camera_view(world, robot, model.vision.mount, head[3]), regions);
      for (const cv::Rect& r : regions) {
        const cv::Mat part = gray(r).clone();
        if (!send_all(STDOUT_FILENO, part.data, part.total())) return 1;
      }
    }
    return 0;
  });
}

}  // namespace enclose::tools
