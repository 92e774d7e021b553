#pragma once
/// @file
/// Robot telemetry for recorded footage: a CSV with a header row naming its columns
///   time    [s], increasing (required)
///   pan     camera pan relative to the robot's heading [rad] (required)
///   heading robot heading, CCW from world +x [rad] (required)
///   tilt    camera tilt, positive down [rad] (optional, default 0)
///   x, y    robot position in the world [m] (optional, both or neither)
/// Other columns are ignored. Values are interpolated linearly to frame times (angles
/// along the shorter arc); outside the recorded span the nearest sample holds.

#include <string>
#include <vector>

namespace enclose::io {

struct TelemetrySample {
  double time = 0, pan = 0, tilt = 0, heading = 0, x = 0, y = 0;
};

struct Telemetry {
  std::vector<TelemetrySample> samples;
  bool has_position = false;
  /// Interpolated at `time`; `inside` (optional) says whether time lies in the span.
  TelemetrySample at(double time, bool* inside = nullptr) const;
};

/// a + f (b - a) for angles, along the shorter arc [rad].
double interpolate_angle(double a, double b, double f);

/// Throws std::runtime_error "NAME:LINE: column: rule" (missing columns, non-numbers,
/// time not increasing, an empty file).
Telemetry parse_telemetry(const std::string& text, const std::string& name);
Telemetry load_telemetry(const std::string& path);

}  // namespace enclose::io
