#pragma once
/// @file
/// Checking images for perception. Perception works on 8-bit grey
/// images; colour (BGR, BGRA) is converted, anything else is refused with a
/// one-line message naming the image and the rule it breaks.

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include <opencv2/core.hpp>

namespace enclose::perception {

class ImageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// An 8-bit single-channel view of `image` (shared when it is one already).
/// `what` names the image in messages (a file name, "frame 12").
/// Throws ImageError for an empty image, a depth other than 8 bit, or a channel
/// count other than 1, 3 or 4.
cv::Mat as_gray8(const cv::Mat& image, const std::string& what);

/// Throws ImageError (naming `what`) for what as_gray8 refuses; the channels are kept.
void check_image(const cv::Mat& image, const std::string& what);

}  // namespace enclose::perception
