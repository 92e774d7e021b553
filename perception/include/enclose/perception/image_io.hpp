#pragma once
/// @file
/// Reading and checking images for perception. Perception works on 8-bit grey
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

/// Reads an image file (PNG, JPEG, anything OpenCV decodes) and checks it as
/// as_gray8 does, keeping its channels. Throws ImageError naming the file for a
/// missing, unreadable, truncated or empty file. `lossy` (optional) receives
/// is_lossy_jpeg of the file's bytes, read once for both.
cv::Mat read_image(const std::string& path, bool* lossy = nullptr);

/// Whether encoded image bytes (from their start) are a JPEG coded by one of ITU-T T.81's
/// DCT processes (baseline, extended, progressive, hierarchical DCT: frame markers C0-C2,
/// C5-C6, C9-CA, CD-CE), which quantise; false for its lossless processes (C3, C7, CB, CF),
/// for JPEG-LS, for anything not a JPEG, and where no frame header comes before the scan.
bool is_lossy_jpeg(const std::uint8_t* data, std::size_t size);

}  // namespace enclose::perception
