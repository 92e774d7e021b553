#include "enclose/render/degrade.hpp"

#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <stdexcept>
#include <vector>

namespace enclose::render {

namespace {

/// A pillbox kernel of radius r, with partial weights on the rim (area-sampled on a 8x8
/// sub-grid) so that blur grows smoothly with r.
cv::Mat disc_kernel(double r) {
  const int half = static_cast<int>(std::ceil(r));
  cv::Mat k(2 * half + 1, 2 * half + 1, CV_32F, cv::Scalar(0));
  for (int y = -half; y <= half; ++y)
    for (int x = -half; x <= half; ++x) {
      int inside = 0;
      for (int sy = 0; sy < 8; ++sy)
        for (int sx = 0; sx < 8; ++sx) {
          const double px = x - 0.5 + (sx + 0.5) / 8, py = y - 0.5 + (sy + 0.5) / 8;
          inside += px * px + py * py <= r * r;
        }
      k.at<float>(y + half, x + half) = static_cast<float>(inside);
    }
  return k / cv::sum(k)[0];
}

/// A line of length L in direction a, area-weighted along its length.
cv::Mat motion_kernel(double length, double angle) {
  const int half = static_cast<int>(std::ceil(0.5 * length)) + 1;
  cv::Mat k(2 * half + 1, 2 * half + 1, CV_32F, cv::Scalar(0));
  const int steps = std::max(8, static_cast<int>(length * 16));
  for (int i = 0; i < steps; ++i) {
    const double s = length * ((i + 0.5) / steps - 0.5);
    const double x = half + s * std::cos(angle), y = half + s * std::sin(angle);
    // Bilinear splat keeps the kernel's centroid exactly at the centre.
    const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
    const double fx = x - x0, fy = y - y0;
    k.at<float>(y0, x0) += static_cast<float>((1 - fx) * (1 - fy));
    k.at<float>(y0, x0 + 1) += static_cast<float>(fx * (1 - fy));
    k.at<float>(y0 + 1, x0) += static_cast<float>((1 - fx) * fy);
    k.at<float>(y0 + 1, x0 + 1) += static_cast<float>(fx * fy);
  }
  return k / cv::sum(k)[0];
}

}  // namespace

cv::Mat degrade(const cv::Mat& image, const Degradations& d, std::uint64_t seed) {
  validate(d);
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3))
    throw std::invalid_argument("degrade: the image must be 8-bit with 1 or 3 channels");
  if (!d.any()) return image.clone();
  cv::Mat f;
  image.convertTo(f, CV_32F, 1.0 / 255.0);
  if (d.defocus_px > 0) cv::filter2D(f, f, -1, disc_kernel(d.defocus_px), cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
  if (d.motion_blur_px > 0)
    cv::filter2D(f, f, -1, motion_kernel(d.motion_blur_px, d.motion_blur_angle), cv::Point(-1, -1), 0,
                 cv::BORDER_REPLICATE);
  const int channels = f.channels();
  const double cx = 0.5 * (f.cols - 1), cy = 0.5 * (f.rows - 1), r_corner2 = cx * cx + cy * cy;
  // One generator for the whole image in row-major order: the same seed, the same bytes.
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  for (int y = 0; y < f.rows; ++y) {
    float* row = f.ptr<float>(y);
    for (int x = 0; x < f.cols; ++x) {
      double gain = d.exposure;
      if (d.vignetting > 0) {
        const double r2 = ((x - cx) * (x - cx) + (y - cy) * (y - cy)) / r_corner2;
        gain *= 1.0 - d.vignetting * r2 * (2.0 - r2);  // smooth, 1 - v at the corners
      }
      for (int c = 0; c < channels; ++c) {
        double v = std::min(1.0, row[x * channels + c] * gain);
        if (d.shot_noise_full_well > 0) v += std::sqrt(std::max(v, 0.0) / d.shot_noise_full_well) * normal(rng);
        if (d.gaussian_noise > 0) v += d.gaussian_noise * normal(rng);
        v = std::clamp(v, 0.0, 1.0);
        if (d.gamma != 1.0) v = std::pow(v, 1.0 / d.gamma);
        if (d.srgb) v = v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055;
        row[x * channels + c] = static_cast<float>(v);
      }
    }
  }
  cv::Mat out;
  f.convertTo(out, CV_8U, 255.0);
  if (d.jpeg_quality > 0) {
    std::vector<unsigned char> buf;
    cv::imencode(".jpg", out, buf, {cv::IMWRITE_JPEG_QUALITY, d.jpeg_quality});
    out = cv::imdecode(buf, channels == 1 ? cv::IMREAD_GRAYSCALE : cv::IMREAD_COLOR);
  }
  return out;
}

}  // namespace enclose::render
