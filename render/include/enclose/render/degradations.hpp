#pragma once
/// @file
/// Camera image degradations, each optional and seeded (degrade.hpp applies them): the
/// settings alone, with no OpenCV, because scenario files and image-set specs carry them.

namespace enclose::render {

struct Degradations {
  double gaussian_noise = 0.0;        ///< read-noise sigma, fraction of full scale (0.02 = 2%)
  double shot_noise_full_well = 0.0;  ///< electrons at full scale (Poisson, Gaussian approx.); 0: off
  double defocus_px = 0.0;            ///< radius of the uniform disc (pillbox) blur [px]
  double motion_blur_px = 0.0;        ///< length of the linear motion blur [px]
  double motion_blur_angle = 0.0;     ///< its direction in the image, from +u towards +v [rad]
  double exposure = 1.0;              ///< gain on linear intensity (clipped at full scale)
  double gamma = 1.0;                 ///< output = intensity^(1/gamma)
  /// Encode with the sRGB transfer curve (IEC 61966-2-1) in place of `gamma`, as most
  /// cameras and every PNG from a path tracer's default view transform do.
  bool srgb = false;
  double vignetting = 0.0;  ///< relative fall-off at the image corners (cos^4-like), 0..0.9
  int jpeg_quality = 0;     ///< 0: lossless; 1..100: JPEG round trip at that quality

  bool any() const;
};

/// Throws std::invalid_argument naming the field, the value and the rule.
void validate(const Degradations& d);

}  // namespace enclose::render
