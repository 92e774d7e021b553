#include "enclose/perception/image.hpp"

#include <opencv2/imgproc.hpp>

namespace enclose::perception {
namespace {

const char* depth_name(int depth) {
  switch (depth) {
    case CV_8U:
      return "8-bit unsigned";
    case CV_8S:
      return "8-bit signed";
    case CV_16U:
      return "16-bit unsigned";
    case CV_16S:
      return "16-bit signed";
    case CV_32S:
      return "32-bit integer";
    case CV_32F:
      return "32-bit float";
    case CV_64F:
      return "64-bit float";
    default:
      return "unknown";
  }
}

}  // namespace

void check_image(const cv::Mat& image, const std::string& what) {
  if (image.empty()) throw ImageError(what + ": image is empty: must have at least one pixel");
  if (image.depth() != CV_8U)
    throw ImageError(what + ": depth = " + depth_name(image.depth()) + ": must be 8-bit unsigned");
  const int c = image.channels();
  if (c != 1 && c != 3 && c != 4)
    throw ImageError(what + ": channels = " + std::to_string(c) + ": must be 1 (grey), 3 (BGR) or 4 (BGRA)");
}

cv::Mat as_gray8(const cv::Mat& image, const std::string& what) {
  check_image(image, what);
  if (image.channels() == 1) return image;
  cv::Mat gray;
  cv::cvtColor(image, gray, image.channels() == 3 ? cv::COLOR_BGR2GRAY : cv::COLOR_BGRA2GRAY);
  return gray;
}

}  // namespace enclose::perception
