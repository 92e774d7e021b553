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
  /// first_look(): quads found on an image decimated this much (1: none), each then
  /// refined and decoded on the full image. Decimation 1.5 halves the first look's cost
  /// again but misses a tenth of the tags of 20-40 px warped, defocused and JPEG-coded into
  /// real photographs (Tags.FirstLookFindsEveryTagOf20PxThatTheFullReadFindsInRealPhotographs
  /// with it: 25 of 248), so it is not the default.
  float first_look_decimate = 1.0f;
  /// first_look(): image regions whose local black-to-white range is below this are not
  /// segmented (libapriltag's min_white_black_diff, 5 by default). Most of a real scene's
  /// quad candidates are flat, low-contrast texture below it; a tag this detector keeps
  /// (decision margin >= 20) spans more. The margin is thin: at 35 the rendered sets lose
  /// one tag of 20 px or more (a dim one), at 40 two.
  int first_look_min_contrast = 30;
  /// coarse_look(): quads found on an image decimated this much (libapriltag's
  /// quad_decimate, which takes every n-th pixel), each decoded and refined on the full
  /// image, with first_look_min_contrast. On vtest.avi (768x576) 3.5 ms against the first
  /// look's 13.9 (decimation 2: 6.3). It misses tags decimation thins below a cell: of the
  /// tags of 20 px or more that the full read finds, 25 of 126 in the rendered sets and 97
  /// of 248 warped into real photographs (decimation 2: 4 and 42). Replay confirms each
  /// coarse look that finds nothing by the next first look
  /// (PerceptionOptions::acquisition_first_look_every).
  float coarse_look_decimate = 3.0f;
  /// fine_look(): the region read at this many times its resolution (bilinear). libapriltag
  /// fits a quad's sides to the pixels along them and samples each cell's centre: below
  /// about 2.5 px a cell the sides have too few pixels to fit and the cells blur into their
  /// neighbours at the sample points. Read at twice the size, the three shipped sets give
  /// 12 tags detect() does not read (0.9-2.5 px a cell across; 3 of them in the path-traced
  /// set, at 5-6 m), and opencv-doc's photographs none (Tags.FineLookReadsSmallTags*).
  float fine_look_upsample = 2.0f;
};

/// Process-wide, once at start-up (the enclose CLI does): libapriltag allocates and frees
/// its image-sized working buffers on every detection, and above glibc's mmap threshold
/// each is a fresh mapping whose pages fault in again, 15-25% of a whole-frame search's
/// CPU time (more with several threads). This keeps freed memory in the heap for reuse
/// (glibc's M_MMAP_THRESHOLD 256 MiB, M_TRIM_THRESHOLD 512 MiB). Elsewhere a no-op.
void keep_detector_memory();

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
  /// A cheaper search of a frame that may hold no tag at all (the options'
  /// first_look_decimate and first_look_min_contrast): 1.3-1.8x faster than detect() on
  /// real scenes, 3-4x on rendered ones. No tag of 20 px or more that detect() finds in
  /// the project's image sets, its path-traced set or real photographs with tags warped
  /// in is missed (Tags.FirstLookFindsEveryTagOf20PxThatTheFullReadFinds*); a dim small
  /// one may be.
  std::vector<TagDetection> first_look(const cv::Mat& gray, cv::Rect roi = {}) const;
  /// Cheaper again, and not complete: the first look's contrast floor on an image
  /// decimated by coarse_look_decimate. Large tags it finds; narrow or small ones it may not.
  std::vector<TagDetection> coarse_look(const cv::Mat& gray, cv::Rect roi = {}) const;
  /// Dearer, for tags too small for detect(): the region read at fine_look_upsample times
  /// its resolution (4x the pixels at 2), corners mapped back to the image's own pixels.
  std::vector<TagDetection> fine_look(const cv::Mat& gray, cv::Rect roi = {}) const;

 private:
  /// Tags in `gray`'s `roi`, read at `scale` times its size (1: as it is).
  std::vector<TagDetection> run(const cv::Mat& gray, cv::Rect roi, float quad_decimate, int min_contrast,
                                float scale = 1.0f) const;
  struct Impl;
  std::unique_ptr<Impl> impl_;
  TagDetectorOptions options_;
};

}  // namespace enclose::perception
