#pragma once
/// @file
/// The readers of the other files a configuration may name. The simulation core reads
/// YAML and nothing else, so that a program of the laws and the ideal loop loads no image,
/// bag or calibration library; a program that links the vision layer passes enclose::io's
/// readers (sim::vision_file_readers() in vision_source.hpp).

#include <functional>
#include <string>

#include "enclose/perception/camera.hpp"

namespace enclose::sim {

struct FileReaders {
  /// `camera.calibration`: a calibration file to a camera model; throws with the reason.
  /// Empty: such a key is refused, naming what the program lacks.
  std::function<perception::CameraModel(const std::string& path)> calibration;
};

}  // namespace enclose::sim
