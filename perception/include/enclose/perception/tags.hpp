#pragma once
/// @file
/// AprilTag detection (tag36h11) through libapriltag. The detector owns its
/// libapriltag objects; detections are plain values copied out of them, so
/// nothing returned refers to libapriltag memory.

#include <array>
#include <memory>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace enclose::perception {

struct TagDetection {
  int id = 0;
  int hamming = 0;             ///< corrected bit errors
  double decision_margin = 0;  ///< libapriltag's confidence
  /// Black-square corners in image pixels (OpenCV convention), in libapriltag's
  /// order: bottom-left, bottom-right, top-right, top-left of the upright tag.
  std::array<Eigen::Vector2d, 4> corners_px;
  Eigen::Vector2d center_px = Eigen::Vector2d::Zero();
};

struct TagDetectorOptions {
  float quad_decimate = 1.0f;  ///< > 1 finds quads on a decimated image (faster, less range)
  float quad_sigma = 0.0f;     ///< Gaussian blur before quad finding
  int threads = 1;
  bool refine_edges = true;
  int max_hamming = 1;  ///< detections with more bit errors are dropped
  double min_decision_margin = 20.0;
};

class TagDetector {
 public:
  explicit TagDetector(const TagDetectorOptions& options = {});
  ~TagDetector();
  TagDetector(const TagDetector&) = delete;
  TagDetector& operator=(const TagDetector&) = delete;

  /// Detects tags in `gray` (CV_8UC1) within `roi` (the whole image when empty).
  /// Corners are returned in full-image coordinates. `quad_decimate` >= 1 replaces the
  /// options' for this call (a region whose tags are known to be large); 0 keeps it.
  /// One detector serves one thread at a time (libapriltag's detector keeps working state).
  std::vector<TagDetection> detect(const cv::Mat& gray, cv::Rect roi = {}, float quad_decimate = 0.0f) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  TagDetectorOptions options_;
};

}  // namespace enclose::perception
