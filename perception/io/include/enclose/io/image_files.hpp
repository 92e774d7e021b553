#pragma once
/// @file
/// Image files: reading them (checked as perception::as_gray8 checks an image) and telling
/// from their bytes how they were coded.

#include <cstddef>
#include <cstdint>
#include <string>

#include <opencv2/core.hpp>

namespace enclose::io {

/// Reads an image file (PNG, JPEG, anything OpenCV decodes) and checks it as
/// perception::as_gray8 does, keeping its channels. Throws perception::ImageError naming
/// the file for a missing, unreadable, truncated or empty file. `lossy` (optional)
/// receives is_lossy_jpeg of the file's bytes, read once for both.
cv::Mat read_image(const std::string& path, bool* lossy = nullptr);

/// Whether encoded image bytes (from their start) are a JPEG coded by one of ITU-T T.81's
/// DCT processes (baseline, extended, progressive, hierarchical DCT: frame markers C0-C2,
/// C5-C6, C9-CA, CD-CE), which quantise; false for its lossless processes (C3, C7, CB, CF),
/// for JPEG-LS, for anything not a JPEG, and where no frame header comes before the scan.
bool is_lossy_jpeg(const std::uint8_t* data, std::size_t size);

}  // namespace enclose::io
