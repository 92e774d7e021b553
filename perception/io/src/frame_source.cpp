#include "enclose/io/frame_source.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <opencv2/videoio.hpp>

#include "enclose/io/image_files.hpp"
#include "enclose/config/input_checks.hpp"

namespace fs = std::filesystem;

namespace enclose::io {

// The names this file takes from perception and config.
using config::parse_finite_number;
using perception::CameraPose;

namespace {

std::string size_text(const cv::Size& s) { return std::to_string(s.width) + "x" + std::to_string(s.height); }

bool is_image_file(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg";
}

/// Natural order: runs of digits compare by value, everything else byte by byte.
bool natural_less(const std::string& a, const std::string& b) {
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (std::isdigit(static_cast<unsigned char>(a[i])) && std::isdigit(static_cast<unsigned char>(b[j]))) {
      std::size_t ie = i, je = j;
      while (ie < a.size() && std::isdigit(static_cast<unsigned char>(a[ie]))) ++ie;
      while (je < b.size() && std::isdigit(static_cast<unsigned char>(b[je]))) ++je;
      // Compare the numbers without converting them (any length): skip leading zeros,
      // then the longer run is the larger, then digit by digit.
      std::size_t is = i, js = j;
      while (is + 1 < ie && a[is] == '0') ++is;
      while (js + 1 < je && b[js] == '0') ++js;
      if (ie - is != je - js) return ie - is < je - js;
      const int c = a.compare(is, ie - is, b, js, je - js);
      if (c != 0) return c < 0;
      if (ie - i != je - j) return ie - i < je - j;  // 01 before 001 only to keep the order total
      i = ie;
      j = je;
      continue;
    }
    if (a[i] != b[j]) return static_cast<unsigned char>(a[i]) < static_cast<unsigned char>(b[j]);
    ++i;
    ++j;
  }
  return a.size() - i < b.size() - j;
}

}  // namespace

ImageFolderSource::ImageFolderSource(const std::string& dir, double fps, const std::string& times_file) : dir_(dir) {
  if (!fs::is_directory(dir)) throw ImageError(dir + ": not a folder of images");
  for (const auto& entry : fs::directory_iterator(dir))
    if (entry.is_regular_file() && is_image_file(entry.path())) files_.push_back(entry.path().string());
  // Numbered frames sort by their numbers (1.png, 2.png, ..., 10.png), as a recorder meant.
  std::sort(files_.begin(), files_.end(), natural_less);
  if (files_.empty()) throw ImageError(dir + ": no PNG or JPEG images in the folder");
  if (times_file == "stamps") {
    // Each file's name is its time: an integer of 16 or more digits in nanoseconds (what
    // ROS tools write), else seconds ("12.5.png"); the frames go in time order.
    std::vector<std::pair<double, std::string>> timed;
    for (const std::string& f : files_) {
      const std::string stem = fs::path(f).stem().string();
      const std::optional<double> parsed = parse_finite_number(stem);
      if (!parsed)
        throw ImageError(f + ": --times stamps: the file name '" + stem + "' is not a time (seconds, or nanoseconds)");
      const bool nanoseconds = stem.size() >= 16 && stem.find_first_not_of("0123456789") == std::string::npos;
      timed.emplace_back(nanoseconds ? *parsed * 1e-9 : *parsed, f);
    }
    std::stable_sort(timed.begin(), timed.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    for (std::size_t k = 0; k < timed.size(); ++k) {
      if (k > 0 && !(timed[k].first > timed[k - 1].first))
        throw ImageError(timed[k].second + ": --times stamps: the same time as " + timed[k - 1].second);
      files_[k] = timed[k].second;
      times_.push_back(timed[k].first);
    }
  } else if (!times_file.empty()) {
    std::ifstream in(times_file);
    if (!in) throw ImageError(times_file + ": cannot open the times file");
    std::string line;
    int line_no = 0;
    while (std::getline(in, line)) {
      ++line_no;
      if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
      const std::optional<double> parsed = parse_finite_number(line);
      if (!parsed)
        throw ImageError(times_file + ":" + std::to_string(line_no) + ": '" + line + "' is not a time in seconds");
      const double t = *parsed;
      if (!times_.empty() && !(t > times_.back()))
        throw ImageError(times_file + ":" + std::to_string(line_no) + ": time must increase");
      times_.push_back(t);
    }
    if (times_.size() != files_.size())
      throw ImageError(times_file + ": " + std::to_string(times_.size()) + " times for " +
                       std::to_string(files_.size()) + " images in " + dir + ": must be one per image");
  } else if (!(fps > 0)) {
    throw ImageError(dir + ": a folder of images needs a frame rate > 0 or a times file");
  } else {
    for (std::size_t k = 0; k < files_.size(); ++k) times_.push_back(k / fps);
  }
  // The size is the first image's; every other must match (checked as they are read).
  const cv::Mat first = read_image(files_.front());
  size_ = first.size();
  first_file_ = files_.front();
}

bool ImageFolderSource::next(Frame& frame) {
  if (index_ >= files_.size()) return false;
  const std::string& file = files_[index_];
  bool lossy = false;
  cv::Mat image = read_image(file, &lossy);
  if (image.size() != size_)
    throw ImageError(file + ": size = " + size_text(image.size()) + ": differs from the first image's " +
                     size_text(size_) + " (" + first_file_ + "); a folder of footage must hold one size");
  frame = Frame{};
  frame.image = image;
  frame.lossy = lossy;
  frame.time = times_[index_];
  ++index_;
  return true;
}

struct VideoFileSource::Impl {
  cv::VideoCapture capture;
};

VideoFileSource::VideoFileSource(const std::string& path, double fps) : impl_(std::make_unique<Impl>()), path_(path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw ImageError(path + ": no such video file");
  if (fs::file_size(path, ec) == 0) throw ImageError(path + ": video file is empty (0 bytes)");
  if (!impl_->capture.open(path, cv::CAP_FFMPEG) || !impl_->capture.isOpened())
    throw ImageError(path + ": cannot open as a video (not a video, or a codec FFmpeg lacks)");
  size_ = cv::Size(static_cast<int>(impl_->capture.get(cv::CAP_PROP_FRAME_WIDTH)),
                   static_cast<int>(impl_->capture.get(cv::CAP_PROP_FRAME_HEIGHT)));
  fps_given_ = fps > 0;
  fps_ = fps > 0 ? fps : impl_->capture.get(cv::CAP_PROP_FPS);
  if (!(fps_ > 0 && std::isfinite(fps_))) throw ImageError(path + ": the video has no frame rate: give one (--fps)");
  if (size_.width <= 0 || size_.height <= 0) throw ImageError(path + ": the video has no frames");
}

VideoFileSource::~VideoFileSource() = default;

std::optional<std::size_t> VideoFileSource::frame_count() const {
  const double n = impl_->capture.get(cv::CAP_PROP_FRAME_COUNT);
  if (n > 0) return static_cast<std::size_t>(n);
  return std::nullopt;
}

bool VideoFileSource::next(Frame& frame) {
  cv::Mat image;
  if (!impl_->capture.read(image) || image.empty()) {
    if (index_ == 0) throw ImageError(path_ + ": the video has no decodable frames");
    return false;
  }
  frame = Frame{};
  frame.image = image;
  // OpenCV's capture does not say which codec: every one it reads in practice is lossy.
  frame.lossy = true;
  // The container's time of the frame (variable frame rates, a recorder's gaps), unless
  // --fps overrides it or the container gives none that increases.
  const double ms = impl_->capture.get(cv::CAP_PROP_POS_MSEC);
  if (!fps_given_ && std::isfinite(ms) && ms >= 0 && (index_ == 0 || ms * 1e-3 > last_time_))
    frame.time = ms * 1e-3;
  else
    frame.time = index_ == 0 ? 0.0 : last_time_ + 1.0 / fps_;
  last_time_ = frame.time;
  ++index_;
  return true;
}

std::unique_ptr<FrameSource> open_footage(const std::string& path, double fps, const std::string& times_file) {
  if (fs::is_directory(path)) return std::make_unique<ImageFolderSource>(path, fps, times_file);
  if (!times_file.empty()) throw ImageError(times_file + ": a times file goes with a folder of images, not a video");
  return std::make_unique<VideoFileSource>(path, fps);
}

bool WithTelemetry::next(Frame& frame) {
  if (!source_->next(frame)) return false;
  const TelemetrySample s = telemetry_.at(frame.time);
  frame.pose = CameraPose::of(s.heading, s.pan, s.tilt);
  return true;
}

FramesInMemory::FramesInMemory(std::vector<Frame> frames, std::string name)
    : frames_(std::move(frames)), name_(std::move(name)) {
  if (frames_.empty()) throw std::invalid_argument(name_ + ": no frames");
  for (std::size_t i = 1; i < frames_.size(); ++i)
    if (frames_[i].image.size() != frames_[0].image.size())
      throw std::invalid_argument(name_ + ": frame " + std::to_string(i) + " is " +
                                  std::to_string(frames_[i].image.cols) + "x" + std::to_string(frames_[i].image.rows) +
                                  ", the first " + std::to_string(frames_[0].image.cols) + "x" +
                                  std::to_string(frames_[0].image.rows) + ": all must have one size");
}

bool FramesInMemory::next(Frame& frame) {
  if (at_ >= frames_.size()) return false;
  frame = frames_[at_++];
  frame.image = frame.image.clone();
  return true;
}

}  // namespace enclose::io
