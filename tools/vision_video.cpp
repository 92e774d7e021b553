#include "vision_video.hpp"

#include "enclose/jobs/draw_measurement.hpp"
#include "output_files.hpp"
#include "render_process.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "enclose/render/world.hpp"
#include "enclose/sim/dynamics.hpp"
#include "enclose/sim/vision_config.hpp"

namespace enclose::tools {
namespace {

constexpr int kMapPx = 480;  // the top-down view is square
constexpr int kPanelW = 320, kPanelH = 240;
constexpr int kColumns = 3;

// Seven well-separated colours, then hues spread by the golden angle: no two robots share
// a colour, however many there are.
cv::Scalar robot_color(int i) {
  static const cv::Scalar first[] = {{255, 120, 40}, {60, 180, 60},  {40, 40, 230}, {200, 60, 200},
                                     {40, 200, 220}, {150, 150, 40}, {90, 90, 90}};
  if (i < 7) return first[i];
  cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(std::fmod(i * 0.6180339887, 1.0) * 180, 200, 210)), bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  const cv::Vec3b c = bgr.at<cv::Vec3b>(0, 0);
  return {double(c[0]), double(c[1]), double(c[2])};
}

void dashed_line(cv::Mat& img, cv::Point2d a, cv::Point2d b, const cv::Scalar& color) {
  const double length = std::hypot(b.x - a.x, b.y - a.y);
  const int dashes = std::max(1, static_cast<int>(length / 6));
  for (int k = 0; k < dashes; k += 2) {
    const double s0 = double(k) / dashes, s1 = std::min(1.0, double(k + 1) / dashes);
    cv::line(img, a + (b - a) * s0, a + (b - a) * s1, color, 1, cv::LINE_AA);
  }
}

// 1, 2 or 5 times a power of ten: about a fifth of the window.
double nice_length(double width_m) {
  const double target = width_m / 5;
  const double p = std::pow(10.0, std::floor(std::log10(target)));
  for (double m : {1.0, 2.0, 5.0})
    if (m * p >= target * 0.7) return m * p;
  return 10 * p;
}

void text(cv::Mat& img, const std::string& s, cv::Point at, double size, const cv::Scalar& color) {
  cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, size, color, 1, cv::LINE_AA);
}

cv::Size video_size(const sim::Model& model) {
  const int rows = (model.n() + kColumns - 1) / kColumns;
  return {kMapPx + kColumns * kPanelW, std::max(kMapPx, rows * kPanelH)};
}

}  // namespace

/// What one video frame shows, copied on the loop's thread for the worker.
struct VisionVideo::Frame {
  double t = 0;
  std::vector<Eigen::Vector3d> pose;
  Eigen::Vector2d target = Eigen::Vector2d::Zero();
  std::vector<sim::BearingMeasurement> truth;
  std::vector<perception::Measurement> measured;
  sim::VisionMeasurementSource::View view;  ///< the cameras when the frame was taken
  std::vector<cv::Mat> whole;               ///< a camera's whole image where it has one, else empty
  bool tiles_requested = false;             ///< the tile process was asked for this frame's tiles
};

VisionVideo::VisionVideo(const std::filesystem::path& path, const sim::Model& model,
                         const sim::VisionMeasurementSource& source, int frame_every)
    : model_(model),
      source_(source),
      path_(path),
      frame_every_(std::max(1, frame_every)),
      fps_(model.integrator.control_rate / frame_every_),
      size_(video_size(model)),
      writer_(path, fps_, size_),
      tile_mount_(scaled_mount(model.vision.mount, kPanelW, kPanelH)),
      tile_process_(tiles_drawn_here() ? nullptr : std::make_unique<TileProcess>(model, tile_mount_)) {
  // Without a process of their own the tiles are drawn on the worker's thread, where the
  // renderer's GL context is current.
  tile_process_ready_ = tile_process_ && tile_process_->ok();
  if (tile_process_ && !tile_process_ready_) start_tiles_here(tile_process_->why(), true);
  if (!tile_process_) start_tiles_here("ENCLOSE_VIDEO_TILES=here", false);
}

bool VisionVideo::tiles_drawn_here() {
  const char* where = std::getenv("ENCLOSE_VIDEO_TILES");
  return where && std::string(where) == "here";
}

void VisionVideo::start_tiles_here(const std::string& why, bool warn) {
  if (warn)
    std::cerr << "enclose: warning: the video's tiles are drawn in this process (their own process: " << why
              << "); the loop runs slower\n";
  worker_.submit([this] { tile_renderer_ = make_side_renderer(model_); });
}

VisionVideo::~VisionVideo() {
  try {
    close();
  } catch (const std::exception&) {  // NOLINT(bugprone-empty-catch): close() is how to see errors
  }
}

void VisionVideo::close() {
  if (closed_) return;
  closed_ = true;
  worker_.submit([this] {
    tile_renderer_.reset();
    tile_process_.reset();
    writer_.close();
  });
  worker_.wait();
  check_video_written(path_, static_cast<std::size_t>(writer_.frames()));
}

void VisionVideo::observe(const sim::Model& model, const sim::Snapshot& snap) {
  // One video frame per frame_every camera frames: when the source has perceived new images.
  if (closed_ || source_.timings().images == last_images_) return;
  last_images_ = source_.timings().images;
  if (camera_frames_++ % frame_every_ != 0) return;
  const auto c0 = std::chrono::steady_clock::now();
  auto frame = std::make_shared<Frame>();
  frame->t = snap.t;
  frame->pose = snap.pose;
  frame->target = snap.target;
  frame->truth = snap.truth;
  frame->measured = source_.last_perception();
  frame->view = source_.last_view();
  frame->whole.resize(model.n());
  bool any_drawn = false;
  for (int i = 0; i < model.n(); ++i) {
    if (source_.last_image_whole(i))
      frame->whole[i] = source_.last_images()[i].clone();
    else
      any_drawn = true;
  }
  // Asked now, so that the process draws them while the worker finishes earlier frames.
  frame->tiles_requested = any_drawn && tile_process_ready_ && tile_process_->request(frame->view);
  // Up to about a second of frames may wait; beyond that the loop waits for the video.
  // Either way an error of an earlier frame's writing comes out here.
  const auto c1 = std::chrono::steady_clock::now();
  worker_.wait_for_room(std::max(2, static_cast<int>(fps_)));
  costs_.loop_copy_s += std::chrono::duration<double>(c1 - c0).count();
  costs_.loop_wait_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - c1).count();
  worker_.submit([this, frame] { draw_and_write(*frame); });
}

void VisionVideo::draw_and_write(const Frame& frame) {
  using Clock = std::chrono::steady_clock;
  auto seconds = [](Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); };
  const auto t0 = Clock::now();
  cv::Mat canvas(size_, CV_8UC3, cv::Scalar(30, 30, 30));
  top_down(frame).copyTo(canvas(cv::Rect(0, 0, kMapPx, kMapPx)));
  const auto t1 = Clock::now();
  const std::vector<cv::Mat> drawn = drawn_tiles(frame);
  for (int i = 0; i < model_.n(); ++i) {
    const cv::Rect where(kMapPx + (i % kColumns) * kPanelW, (i / kColumns) * kPanelH, kPanelW, kPanelH);
    camera_panel(frame, i, drawn.empty() ? cv::Mat() : drawn[static_cast<std::size_t>(i)]).copyTo(canvas(where));
  }
  const auto t2 = Clock::now();
  writer_.write(canvas);
  costs_.map_s += seconds(t0, t1);
  costs_.tiles_s += seconds(t1, t2);
  costs_.encode_s += seconds(t2, Clock::now());
}

void VisionVideo::follow(const Frame& frame) {
  const sim::Model& model = model_;
  Eigen::Vector2d lo = frame.target.array() - model.target_radius, hi = frame.target.array() + model.target_radius;
  for (const Eigen::Vector3d& p : frame.pose) {
    lo = lo.cwiseMin(p.head<2>());
    hi = hi.cwiseMax(p.head<2>());
  }
  const Eigen::Vector2d centre = 0.5 * (lo + hi);
  const double half = std::max(3.0, 0.5 * (hi - lo).maxCoeff() + 1.5);
  if (window_half_width_ == 0) {
    window_centre_ = centre;
    window_half_width_ = half;
    return;
  }
  // Eased over about a second of frames; widening at once keeps every robot in view.
  const double k = 1.0 / std::max(1.0, fps_);
  window_centre_ += k * (centre - window_centre_);
  window_half_width_ = std::max(half, window_half_width_ + k * (half - window_half_width_));
}

cv::Mat VisionVideo::top_down(const Frame& frame) {
  const sim::Model& model = model_;
  follow(frame);
  cv::Mat img(kMapPx, kMapPx, CV_8UC3, cv::Scalar(245, 245, 245));
  const double half = window_half_width_, scale = kMapPx / (2 * half);
  const Eigen::Vector2d c = window_centre_;
  auto px = [&](const Eigen::Vector2d& p) {
    return cv::Point2d(kMapPx / 2.0 + (p.x() - c.x()) * scale, kMapPx / 2.0 - (p.y() - c.y()) * scale);
  };
  // A grid fixed in the world (the motion shows), at the scale bar's spacing.
  const double step = nice_length(2 * half);
  for (double g = std::floor((c.x() - half) / step) * step; g <= c.x() + half; g += step)
    cv::line(img, px({g, c.y() - half}), px({g, c.y() + half}), cv::Scalar(228, 228, 228), 1);
  for (double g = std::floor((c.y() - half) / step) * step; g <= c.y() + half; g += step)
    cv::line(img, px({c.x() - half, g}), px({c.x() + half, g}), cv::Scalar(228, 228, 228), 1);
  const Eigen::Vector2d target = frame.target;
  cv::circle(img, px(target), static_cast<int>(model.target_radius * scale), cv::Scalar(56, 128, 217), cv::FILLED,
             cv::LINE_AA);
  cv::circle(img, px(target), static_cast<int>((model.target_radius + model.robot_radius) * scale),
             cv::Scalar(150, 150, 150), 1, cv::LINE_AA);
  const int n = model.n();
  const double r0 = model.target_radius;
  auto ray = [&](const Eigen::Vector2d& from, double angle, double length) {
    return Eigen::Vector2d(from + length * Eigen::Vector2d(std::cos(angle), std::sin(angle)));
  };
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d& pose = frame.pose[i];
    const Eigen::Vector2d p_s = sim::sensor_point(pose, model.sensor_offset);
    // True bearing's tangent lines (dashed grey), to the tangent points.
    const sim::BearingMeasurement& truth = frame.truth[i];
    if (truth.valid) {
      const double to_tangent = std::sqrt(std::max(0.0, truth.rho * truth.rho - r0 * r0));
      for (double side : {-1.0, 1.0})
        dashed_line(img, px(p_s), px(ray(p_s, truth.phi + side * truth.beta, to_tangent)), cv::Scalar(120, 120, 120));
    }
    // What the camera measured (solid, the robot's colour): the bearing to the measured
    // centre and both tangent lines the laws use.
    const perception::Measurement& m = frame.measured[i];
    if (m.valid && m.beta > 0) {
      const double rho = r0 / std::sin(m.beta), to_tangent = rho * std::cos(m.beta);
      cv::line(img, px(p_s), px(ray(p_s, m.phi, rho)), robot_color(i), 2, cv::LINE_AA);
      for (double side : {-1.0, 1.0})
        cv::line(img, px(p_s), px(ray(p_s, m.phi + side * m.beta, to_tangent)), robot_color(i), 1, cv::LINE_AA);
    }
    const Eigen::Vector2d next = frame.pose[(i + 1) % n].head<2>();
    cv::line(img, px(pose.head<2>()), px(next), cv::Scalar(190, 190, 190), 1, cv::LINE_AA);
    cv::circle(img, px(pose.head<2>()), std::max(3, static_cast<int>(0.25 * scale)), robot_color(i), cv::FILLED,
               cv::LINE_AA);
    cv::line(img, px(pose.head<2>()), px(ray(pose.head<2>(), pose.z(), 0.45)), cv::Scalar(0, 0, 0), 2, cv::LINE_AA);
    text(img, std::to_string(i + 1), px(pose.head<2>()) + cv::Point2d(8, -8), 0.5, cv::Scalar(0, 0, 0));
  }
  // Scale bar, bottom left.
  const double bar = nice_length(2 * half);
  const cv::Point a(14, kMapPx - 44), b(14 + static_cast<int>(bar * scale), kMapPx - 44);
  cv::line(img, a, b, cv::Scalar(0, 0, 0), 2);
  cv::line(img, a + cv::Point(0, -4), a + cv::Point(0, 4), cv::Scalar(0, 0, 0), 2);
  cv::line(img, b + cv::Point(0, -4), b + cv::Point(0, 4), cv::Scalar(0, 0, 0), 2);
  char label[64];
  std::snprintf(label, sizeof label, "%g m", bar);
  text(img, label, a + cv::Point(0, -8), 0.45, cv::Scalar(0, 0, 0));
  std::snprintf(label, sizeof label, "t = %.2f s", frame.t);
  text(img, label, {10, 22}, 0.6, cv::Scalar(0, 0, 0));
  // Legend.
  cv::rectangle(img, {0, kMapPx - 26}, {kMapPx, kMapPx}, cv::Scalar(255, 255, 255), cv::FILLED);
  cv::line(img, {8, kMapPx - 13}, {28, kMapPx - 13}, robot_color(0), 2, cv::LINE_AA);
  text(img, "measured bearing, tangent lines", {32, kMapPx - 9}, 0.38, cv::Scalar(0, 0, 0));
  dashed_line(img, {250, kMapPx - 13}, {272, kMapPx - 13}, cv::Scalar(120, 120, 120));
  text(img, "true tangent lines", {276, kMapPx - 9}, 0.38, cv::Scalar(0, 0, 0));
  return img;
}

std::vector<cv::Mat> VisionVideo::drawn_tiles(const Frame& frame) {
  bool any = false;
  for (const cv::Mat& w : frame.whole) any |= w.empty();
  if (!any) return {};
  std::vector<cv::Mat> tiles;
  if (frame.tiles_requested && tile_process_->receive(tiles)) return tiles;
  if (!tile_renderer_) {  // tiles_requested was true once: the process exists
    // The process stopped mid-run: the rest of the video is drawn here (on this worker).
    std::cerr << "enclose: warning: the video's tile process failed (" << tile_process_->why()
              << "); drawing its tiles in this process\n";
    tile_process_ready_ = false;
    tile_renderer_ = make_side_renderer(model_);
  }
  return render_tiles(*tile_renderer_, model_, tile_mount_, frame.view);
}

cv::Mat VisionVideo::camera_panel(const Frame& frame, int robot, const cv::Mat& drawn) {
  const perception::Measurement& m = frame.measured[robot];
  const cv::Size tile(tile_mount_.model.intrinsics.width, tile_mount_.model.intrinsics.height);
  cv::Mat gray;
  double scale = 1;
  if (!frame.whole[robot].empty()) {
    // A whole image (degraded, blank, or re-rendered for tags): what the camera saw, shrunk.
    scale = double(tile.width) / frame.whole[robot].cols;
    cv::resize(frame.whole[robot], gray, tile, 0, 0, cv::INTER_AREA);
  } else {
    // The loop drew only where perception read: the same view, drawn at the tile's size.
    gray = drawn;
    scale = double(tile.width) / model_.vision.mount.model.intrinsics.width;
  }
  cv::Mat bgr;
  cv::cvtColor(gray, bgr, cv::COLOR_GRAY2BGR);
  jobs::draw_measurement(bgr, m, scale);
  cv::Mat panel(kPanelH, kPanelW, CV_8UC3, cv::Scalar(0, 0, 0));
  bgr.copyTo(panel(cv::Rect((kPanelW - tile.width) / 2, (kPanelH - tile.height) / 2, tile.width, tile.height)));
  char line[112];
  std::snprintf(line, sizeof line, "robot %d %s%s  phi %.3f  beta %.4f rad", robot + 1, perception::to_string(m.status),
                m.tracked ? " (tracked)" : "", m.phi, m.beta);
  cv::rectangle(panel, {0, 0}, {kPanelW, 18}, cv::Scalar(0, 0, 0), cv::FILLED);
  text(panel, line, {4, 13}, 0.33, robot_color(robot));
  // What the marks are: fitted edges green (red: not a valid measurement), tags orange.
  cv::rectangle(panel, {0, kPanelH - 14}, {kPanelW, kPanelH}, cv::Scalar(0, 0, 0), cv::FILLED);
  text(panel, "edges: green valid, red not; orange: AprilTags", {4, kPanelH - 4}, 0.33, cv::Scalar(220, 220, 220));
  cv::rectangle(panel, {0, 0}, {kPanelW - 1, kPanelH - 1}, robot_color(robot), 1);
  return panel;
}

}  // namespace enclose::tools
