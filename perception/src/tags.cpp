#include "enclose/perception/tags.hpp"

#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <opencv2/imgproc.hpp>

#include <stdexcept>
#include <string>

namespace enclose::perception {
void keep_detector_memory() {
#if defined(__GLIBC__)
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
#endif
}

struct TagDetector::Impl {
  apriltag_family_t* family = nullptr;
  apriltag_detector_t* detector = nullptr;
  int library_min_contrast = 0;  ///< libapriltag's own min_white_black_diff: detect() keeps it
  ~Impl() {
    if (detector) apriltag_detector_destroy(detector);
    if (family) tag36h11_destroy(family);
  }
};

TagDetector::TagDetector(const TagDetectorOptions& options) : impl_(std::make_unique<Impl>()), options_(options) {
  if (!(options.quad_decimate >= 1.0f)) throw std::invalid_argument("tags.quad_decimate must be >= 1");
  if (options.threads < 1) throw std::invalid_argument("tags.threads must be >= 1");
  if (options.max_hamming < 0 || options.max_hamming > 2)
    throw std::invalid_argument("tags.max_hamming must be 0, 1 or 2");
  if (!(options.first_look_decimate >= 1.0f)) throw std::invalid_argument("tags.first_look_decimate must be >= 1");
  if (options.first_look_min_contrast < 0 || options.first_look_min_contrast > 255)
    throw std::invalid_argument("tags.first_look_min_contrast must be in 0..255");
  if (!(options.coarse_look_decimate >= 1.0f)) throw std::invalid_argument("tags.coarse_look_decimate must be >= 1");
  if (!(options.fine_look_upsample >= 1.0f && options.fine_look_upsample <= 4.0f))
    throw std::invalid_argument("tags.fine_look_upsample must be in 1..4");
  impl_->family = tag36h11_create();
  impl_->detector = apriltag_detector_create();
  if (!impl_->family || !impl_->detector) throw std::runtime_error("libapriltag: cannot create the tag36h11 detector");
  // The decoder's table size grows steeply with the corrected bits; 2 is libapriltag's default.
  apriltag_detector_add_family_bits(impl_->detector, impl_->family, 2);
  impl_->library_min_contrast = impl_->detector->qtp.min_white_black_diff;
  impl_->detector->quad_decimate = options.quad_decimate;
  impl_->detector->quad_sigma = options.quad_sigma;
  impl_->detector->nthreads = options.threads;
  impl_->detector->refine_edges = options.refine_edges;
}

TagDetector::~TagDetector() = default;

std::vector<TagDetection> TagDetector::detect(const cv::Mat& gray, cv::Rect roi, float quad_decimate) const {
  if (quad_decimate != 0.0f && !(quad_decimate >= 1.0f))
    throw std::invalid_argument("TagDetector::detect: quad_decimate = " + std::to_string(quad_decimate) +
                                ": must be 0 (the options') or >= 1");
  return run(gray, roi, quad_decimate > 0.0f ? quad_decimate : options_.quad_decimate, impl_->library_min_contrast);
}

std::vector<TagDetection> TagDetector::first_look(const cv::Mat& gray, cv::Rect roi) const {
  return run(gray, roi, options_.first_look_decimate, options_.first_look_min_contrast);
}

std::vector<TagDetection> TagDetector::coarse_look(const cv::Mat& gray, cv::Rect roi) const {
  return run(gray, roi, options_.coarse_look_decimate, options_.first_look_min_contrast);
}

std::vector<TagDetection> TagDetector::fine_look(const cv::Mat& gray, cv::Rect roi) const {
  return run(gray, roi, 1.0f, impl_->library_min_contrast, options_.fine_look_upsample);
}

std::vector<TagDetection> TagDetector::run(const cv::Mat& gray, cv::Rect roi, float quad_decimate, int min_contrast,
                                           float scale) const {
  if (gray.empty() || gray.type() != CV_8UC1) throw std::invalid_argument("TagDetector::detect: image must be CV_8UC1");
  impl_->detector->quad_decimate = quad_decimate;
  impl_->detector->qtp.min_white_black_diff = min_contrast;
  if (roi.area() <= 0) roi = cv::Rect(0, 0, gray.cols, gray.rows);
  roi &= cv::Rect(0, 0, gray.cols, gray.rows);
  std::vector<TagDetection> out;
  if (roi.width < 16 || roi.height < 16) return out;
  // A view into the caller's pixels (libapriltag only reads the image), or the region
  // enlarged: cv::resize's pixel centres map as x_region = (x_enlarged + 0.5) / scale - 0.5.
  cv::Mat read = gray(roi);
  if (scale != 1.0f) {
    cv::Mat enlarged;
    cv::resize(read, enlarged, cv::Size(), scale, scale, cv::INTER_LINEAR);
    read = enlarged;
  }
  image_u8_t image{read.cols, read.rows, static_cast<int32_t>(read.step[0]), read.ptr<uint8_t>()};
  zarray_t* detections = apriltag_detector_detect(impl_->detector, &image);
  for (int i = 0; i < zarray_size(detections); ++i) {
    apriltag_detection_t* det = nullptr;
    zarray_get(detections, i, &det);
    if (det->hamming > options_.max_hamming || det->decision_margin < options_.min_decision_margin) continue;
    TagDetection d;
    d.id = det->id;
    d.hamming = det->hamming;
    d.decision_margin = det->decision_margin;
    // libapriltag puts pixel centres at +0.5 (a pixel spans [i, i+1)); OpenCV at integers.
    const auto in_image = [&](const double* p) {
      return Eigen::Vector2d(p[0] / scale + roi.x - 0.5, p[1] / scale + roi.y - 0.5);
    };
    for (int k = 0; k < 4; ++k) d.corners_px[k] = in_image(det->p[k]);
    d.center_px = in_image(det->c);
    out.push_back(d);
  }
  apriltag_detections_destroy(detections);
  return out;
}

}  // namespace enclose::perception
