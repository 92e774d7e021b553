#include "enclose/render/degradations.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace enclose::render {

bool Degradations::any() const {
  return gaussian_noise > 0 || shot_noise_full_well > 0 || defocus_px > 0 || motion_blur_px > 0 || exposure != 1.0 ||
         gamma != 1.0 || srgb || vignetting > 0 || jpeg_quality > 0;
}

namespace {

[[noreturn]] void fail_degradation(const char* field, double v, const char* rule) {
  std::ostringstream o;
  o << "degradations." << field << " = " << v << ": " << rule;
  throw std::invalid_argument(o.str());
}

void check_range(const char* field, double v, double lo, double hi, const char* rule) {
  if (!(std::isfinite(v) && v >= lo && v <= hi)) fail_degradation(field, v, rule);
}

}  // namespace

void validate(const Degradations& d) {
  check_range("gaussian_noise", d.gaussian_noise, 0, 1, "must be in [0, 1] (fraction of full scale)");
  check_range("shot_noise_full_well", d.shot_noise_full_well, 0, 1e9, "must be 0 (off) or a positive electron count");
  check_range("defocus_px", d.defocus_px, 0, 50, "must be in [0, 50] px");
  check_range("motion_blur_px", d.motion_blur_px, 0, 100, "must be in [0, 100] px");
  check_range("motion_blur_angle", d.motion_blur_angle, -10, 10, "must be an angle in radians");
  check_range("exposure", d.exposure, 1e-3, 100, "must be in [0.001, 100]");
  check_range("gamma", d.gamma, 0.1, 10, "must be in [0.1, 10]");
  check_range("vignetting", d.vignetting, 0, 0.9, "must be in [0, 0.9]");
  if (d.srgb && d.gamma != 1.0)
    fail_degradation("gamma", d.gamma, "must be 1 with encoding srgb (the sRGB curve replaces it)");
  if (d.jpeg_quality < 0 || d.jpeg_quality > 100)
    fail_degradation("jpeg_quality", d.jpeg_quality, "must be 0 (off) or 1..100");
}

}  // namespace enclose::render
