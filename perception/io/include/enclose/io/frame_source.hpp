#pragma once
/// @file
/// Where frames come from: one interface, so perception runs the same on a folder of
/// images, a video file, or the renderer (sim::RenderedFrameSource). Each frame has
/// its time and, where the source knows them, the camera's pan-tilt pose (telemetry).

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "enclose/perception/image.hpp"
#include "enclose/perception/target.hpp"
#include "enclose/io/telemetry.hpp"

namespace enclose::io {

using perception::Frame;
using perception::ImageError;

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  /// The next frame; false at the end. Throws ImageError (naming the file or frame)
  /// for an unreadable frame or one whose size differs from the first.
  virtual bool next(Frame& frame) = 0;
  /// Frame size (known from the first frame on, or from the container).
  virtual cv::Size size() const = 0;
  /// Frames in the source when known in advance.
  virtual std::optional<std::size_t> frame_count() const { return std::nullopt; }
  virtual std::string name() const = 0;
};

/// A folder of PNG/JPEG images in name order (numbers in names compared as numbers). Times
/// from `times_file` (one time in seconds per line, one per image, increasing), from the
/// file names when `times_file` is "stamps" (nanoseconds when 16 or more digits, else
/// seconds; the frames then go in time order), or frame index / fps.
class ImageFolderSource final : public FrameSource {
 public:
  ImageFolderSource(const std::string& dir, double fps, const std::string& times_file = "");
  bool next(Frame& frame) override;
  cv::Size size() const override { return size_; }
  std::optional<std::size_t> frame_count() const override { return files_.size(); }
  std::string name() const override { return dir_; }
  const std::vector<std::string>& files() const { return files_; }

 private:
  std::string dir_;
  std::vector<std::string> files_;
  std::vector<double> times_;
  std::size_t index_ = 0;
  cv::Size size_;
  std::string first_file_;
};

/// A video file through cv::VideoCapture (FFmpeg). Times from the container's time of
/// each frame (CAP_PROP_POS_MSEC), or index / `fps` when `fps` > 0.
class VideoFileSource final : public FrameSource {
 public:
  explicit VideoFileSource(const std::string& path, double fps = 0.0);
  ~VideoFileSource() override;
  bool next(Frame& frame) override;
  cv::Size size() const override { return size_; }
  std::optional<std::size_t> frame_count() const override;
  std::string name() const override { return path_; }
  double fps() const { return fps_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string path_;
  double fps_ = 0;
  bool fps_given_ = false;
  double last_time_ = 0;
  cv::Size size_;
  std::size_t index_ = 0;
};

/// Opens `path` as a folder of images or a video file (by what it is).
std::unique_ptr<FrameSource> open_footage(const std::string& path, double fps, const std::string& times_file = "");

/// Adds the telemetry's camera pose (interpolated at the frame time) to each frame.
class WithTelemetry final : public FrameSource {
 public:
  WithTelemetry(std::unique_ptr<FrameSource> source, Telemetry telemetry)
      : source_(std::move(source)), telemetry_(std::move(telemetry)) {}
  bool next(Frame& frame) override;
  cv::Size size() const override { return source_->size(); }
  std::optional<std::size_t> frame_count() const override { return source_->frame_count(); }
  std::string name() const override { return source_->name(); }
  const Telemetry& telemetry() const { return telemetry_; }

 private:
  std::unique_ptr<FrameSource> source_;
  Telemetry telemetry_;
};

/// Frames already in memory (a program's own capture, a test's or benchmark's footage),
/// each handed out as a copy with its own pixels, as a decoder's would be.
class FramesInMemory final : public FrameSource {
 public:
  /// Throws std::invalid_argument for no frames or frames of different sizes.
  explicit FramesInMemory(std::vector<Frame> frames, std::string name = "frames in memory");
  bool next(Frame& frame) override;
  cv::Size size() const override { return frames_.front().image.size(); }
  std::optional<std::size_t> frame_count() const override { return frames_.size(); }
  std::string name() const override { return name_; }

 private:
  std::vector<Frame> frames_;
  std::string name_;
  std::size_t at_ = 0;
};

}  // namespace enclose::io
