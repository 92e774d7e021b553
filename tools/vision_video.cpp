#include "vision_video.hpp"

#include "draw_measurement.hpp"
#include "output_files.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "enclose/sim/dynamics.hpp"

namespace enclose::tools {
namespace {

constexpr int kMapPx = 480;             // the top-down view is square
constexpr double kMapHalfWidthM = 8.0;  // around the target
constexpr int kPanelW = 320, kPanelH = 240;
constexpr int kColumns = 3;

const cv::Scalar kRobotColors[] = {{255, 120, 40}, {60, 180, 60},  {40, 40, 230}, {200, 60, 200},
                                   {40, 200, 220}, {150, 150, 40}, {90, 90, 90}};

cv::Scalar robot_color(int i) { return kRobotColors[i % 7]; }

}  // namespace

VisionVideo::VisionVideo(const std::filesystem::path& path, const sim::Model& model,
                         const sim::VisionMeasurementSource& source)
    : source_(source), path_(path) {
  const int rows = (model.n() + kColumns - 1) / kColumns;
  size_ = cv::Size(kMapPx + kColumns * kPanelW, std::max(kMapPx, rows * kPanelH));
  writer_ = open_mp4_writer(path, model.integrator.control_rate, size_);
}

void VisionVideo::close() {
  if (!writer_.isOpened()) return;
  writer_.release();
  check_video_written(path_, static_cast<std::size_t>(frames_));
}

void VisionVideo::observe(const sim::Model& model, const sim::Snapshot& snap) {
  // One video frame per camera frame: when the source has perceived new images.
  if (source_.timings().images == last_images_ || !writer_.isOpened()) return;
  last_images_ = source_.timings().images;
  cv::Mat canvas(size_, CV_8UC3, cv::Scalar(30, 30, 30));
  top_down(model, snap).copyTo(canvas(cv::Rect(0, 0, kMapPx, kMapPx)));
  for (int i = 0; i < model.n(); ++i) {
    const cv::Rect where(kMapPx + (i % kColumns) * kPanelW, (i / kColumns) * kPanelH, kPanelW, kPanelH);
    camera_panel(i).copyTo(canvas(where));
  }
  writer_.write(canvas);
  ++frames_;
}

cv::Mat VisionVideo::top_down(const sim::Model& model, const sim::Snapshot& snap) const {
  cv::Mat img(kMapPx, kMapPx, CV_8UC3, cv::Scalar(245, 245, 245));
  const double scale = kMapPx / (2 * kMapHalfWidthM);
  const Eigen::Vector2d c = snap.target;
  auto px = [&](const Eigen::Vector2d& p) {
    return cv::Point2d(kMapPx / 2.0 + (p.x() - c.x()) * scale, kMapPx / 2.0 - (p.y() - c.y()) * scale);
  };
  // A 1 m grid fixed in the world, so the motion shows.
  for (double g = std::floor(c.x() - kMapHalfWidthM); g <= c.x() + kMapHalfWidthM; g += 1.0)
    cv::line(img, px({g, c.y() - kMapHalfWidthM}), px({g, c.y() + kMapHalfWidthM}), cv::Scalar(225, 225, 225), 1);
  for (double g = std::floor(c.y() - kMapHalfWidthM); g <= c.y() + kMapHalfWidthM; g += 1.0)
    cv::line(img, px({c.x() - kMapHalfWidthM, g}), px({c.x() + kMapHalfWidthM, g}), cv::Scalar(225, 225, 225), 1);
  cv::circle(img, px(c), static_cast<int>(model.target_radius * scale), cv::Scalar(56, 128, 217), cv::FILLED,
             cv::LINE_AA);
  cv::circle(img, px(c), static_cast<int>((model.target_radius + model.robot_radius) * scale),
             cv::Scalar(150, 150, 150), 1, cv::LINE_AA);
  const int n = model.n();
  const double hfov = model.vision.mount.model.intrinsics.horizontal_fov();
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d& pose = snap.pose[i];
    const Eigen::Vector2d p_s = sim::sensor_point(pose, model.sensor_offset);
    // The camera's field of view, 3 m long.
    const double yaw = pose.z() + source_.last_pan()[i];
    for (double side : {-0.5, 0.5}) {
      const Eigen::Vector2d far = p_s + 3.0 * Eigen::Vector2d(std::cos(yaw + side * hfov), std::sin(yaw + side * hfov));
      cv::line(img, px(p_s), px(far), robot_color(i), 1, cv::LINE_AA);
    }
    const Eigen::Vector2d next = snap.pose[(i + 1) % n].head<2>();
    cv::line(img, px(pose.head<2>()), px(next), cv::Scalar(180, 180, 180), 1, cv::LINE_AA);
    cv::circle(img, px(pose.head<2>()), static_cast<int>(0.25 * scale), robot_color(i), cv::FILLED, cv::LINE_AA);
    cv::line(img, px(pose.head<2>()),
             px(pose.head<2>() + 0.45 * Eigen::Vector2d(std::cos(pose.z()), std::sin(pose.z()))), cv::Scalar(0, 0, 0),
             2, cv::LINE_AA);
    cv::putText(img, std::to_string(i + 1), px(pose.head<2>()) + cv::Point2d(8, -8), cv::FONT_HERSHEY_SIMPLEX, 0.5,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  char text[64];
  std::snprintf(text, sizeof text, "t = %.2f s", snap.t);
  cv::putText(img, text, {10, 22}, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  return img;
}

cv::Mat VisionVideo::camera_panel(int robot) const {
  const cv::Mat& gray = source_.last_images()[robot];
  cv::Mat bgr;
  if (gray.empty()) return cv::Mat(kPanelH, kPanelW, CV_8UC3, cv::Scalar(0, 0, 0));
  cv::cvtColor(gray, bgr, cv::COLOR_GRAY2BGR);
  const perception::Measurement& m = source_.last_perception()[robot];
  draw_measurement(bgr, m);
  cv::Mat panel;
  cv::resize(bgr, panel, cv::Size(kPanelW, kPanelH), 0, 0, cv::INTER_AREA);
  char text[96];
  std::snprintf(text, sizeof text, "robot %d  %s%s  phi %.3f beta %.4f", robot + 1, perception::to_string(m.status),
                m.tracked ? " (tracked)" : "", m.phi, m.beta);
  cv::rectangle(panel, {0, 0}, {kPanelW, 18}, cv::Scalar(0, 0, 0), cv::FILLED);
  cv::putText(panel, text, {4, 13}, cv::FONT_HERSHEY_SIMPLEX, 0.38, robot_color(robot), 1, cv::LINE_AA);
  cv::rectangle(panel, {0, 0}, {kPanelW - 1, kPanelH - 1}, robot_color(robot), 1);
  return panel;
}

}  // namespace enclose::tools
