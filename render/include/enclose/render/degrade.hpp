#pragma once
/// @file
/// Camera image degradations, each optional and seeded: the same image, settings and
/// seed give the same bytes. Applied in the order light meets a sensor: defocus and
/// motion blur (in linear intensity), exposure, vignetting, shot noise, read (Gaussian)
/// noise, gamma, 8-bit quantisation, JPEG compression.

#include <cstdint>
#include <opencv2/core.hpp>

#include "enclose/render/degradations.hpp"

namespace enclose::render {

/// Applies `d` to an 8-bit image (1 or 3 channels); returns a new image of the same type.
cv::Mat degrade(const cv::Mat& image, const Degradations& d, std::uint64_t seed);

}  // namespace enclose::render
