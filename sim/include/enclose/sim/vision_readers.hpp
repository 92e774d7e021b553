#pragma once
/// @file
/// The vision layer's readers of the files a scenario or an image-set spec may name:
/// enclose::io's, for programs that link the camera loop.

#include "enclose/sim/file_readers.hpp"

namespace enclose::sim {

/// Calibration files through io::load_calibration (ROS camera_info, OpenCV FileStorage).
const FileReaders& vision_file_readers();

}  // namespace enclose::sim
