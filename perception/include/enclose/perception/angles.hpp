#pragma once
/// @file
/// Angle wrapping for everything above the control laws (perception, render, sim, tools).

#include <cmath>

namespace enclose::perception {

/// The angle equal to `a` modulo 2 pi nearest to zero, in [-pi, pi] (IEEE remainder:
/// exact, no rounding). control::wrap_angle is the laws' own (-pi, pi] convention; control
/// depends on nothing, so it keeps it.
inline double wrap_pi(double a) { return std::remainder(a, 2.0 * M_PI); }

}  // namespace enclose::perception
