#pragma once
// The videos made for people to watch (a vision run's video.mp4, a replay's annotated.mp4):
// H.264 through libavcodec and libavformat directly, because OpenCV 4.6's writer gives no
// say over x264's preset, and its default ("medium") costs about 25 ms of CPU per
// 1440x480 frame against about 10 ms for "veryfast" at the same file size (tools/README.md).
//
// The MP4 is fragmented (a fragment per key frame, every 2 s): a run killed midway, even
// by SIGKILL, leaves a file that plays up to its last whole fragment. Where FFmpeg has no
// H.264 encoder, MPEG-4 Part 2 is written instead and a warning says so.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include <opencv2/core.hpp>

namespace enclose::jobs {

class H264Writer {
 public:
  /// Opens `path` for `size` frames (odd sizes are padded to even) at `fps`; OutputError
  /// naming the file when it cannot. `threads`: the encoder's own threads (1: the caller's
  /// thread does all of the encoding, which is what a loop that keeps both cores busy wants).
  H264Writer(const std::filesystem::path& path, double fps, cv::Size size, int threads = 1);
  ~H264Writer();
  H264Writer(const H264Writer&) = delete;
  H264Writer& operator=(const H264Writer&) = delete;

  /// One frame, CV_8UC3 (BGR) of the size given; OutputError naming the file on a failed
  /// write (a full disk, a file size limit) or a frame of another size or type.
  void write(const cv::Mat& bgr);
  /// Flushes the encoder and writes the trailer; OutputError on failure. Idempotent; the
  /// destructor does it too (and swallows errors: call close() to see them).
  void close();

  std::int64_t frames() const { return frames_; }
  /// "h264" or "mpeg4" (the fallback).
  const std::string& codec() const { return codec_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::filesystem::path path_;
  std::string codec_;
  std::int64_t frames_ = 0;
};

}  // namespace enclose::jobs
