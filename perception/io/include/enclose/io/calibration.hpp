#pragma once
/// @file
/// Camera calibration files: ROS camera_info YAML (read with yaml-cpp, which is what ROS
/// writes) in its ROS 1 spelling (image_width, camera_matrix: {data}, distortion_model,
/// distortion_coefficients) and as a CameraInfo message (width, k, d, ...), and OpenCV
/// FileStorage in YAML (%YAML:1.0, opencv-matrix nodes), JSON and XML, with the keys
/// OpenCV's tools write (camera_matrix / cameraMatrix, distortion_coefficients /
/// dist_coeffs / distCoeffs, image_width / cameraResolution). Every lens model of
/// camera.hpp: plumb_bob, rational_polynomial, equidistant (fisheye). And the field's other
/// tools' files: Kalibr camchains (cam0, cam1, ...; radtan is plumb_bob, equidistant the
/// fisheye), ROS camera_calibration's .ini, ROS 1's early `camera_model:` key for the lens
/// model, camodocal / VINS-Fusion YAML (PINHOLE, KANNALA_BRANDT). Models the camera model
/// cannot represent (Mei's omnidirectional, double sphere, ...) are refused by name.

#include <stdexcept>
#include <string>

#include "enclose/perception/camera.hpp"

namespace enclose::io {

using perception::CameraModel;

/// A malformed or inconsistent calibration: the message is one line naming the
/// file, the field, the value and the rule.
class CalibrationError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Parses calibration text; the format is recognised from the content.
/// `name` stands in for the file name in messages. `camera`: which camera of a Kalibr
/// camchain (empty: cam0); refused for a format that holds one camera.
CameraModel parse_calibration(const std::string& text, const std::string& name, const std::string& camera = "");

/// Reads a calibration file of any of these formats.
CameraModel load_calibration(const std::string& path, const std::string& camera = "");

/// Writes a ROS camera_info YAML for `camera` (camera_name as given).
std::string ros_camera_info_yaml(const CameraModel& camera, const std::string& camera_name);

}  // namespace enclose::io
