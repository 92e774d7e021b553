// Fuzz target: camera calibrations (io::parse_calibration): ROS camera_info
// YAML and OpenCV FileStorage YAML, recognised from the content (XML is refused).
#include <cstddef>
#include <cstdint>
#include <string>

#include "enclose/io/calibration.hpp"
#include "fuzz_check.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  enclose::fuzz::expect_parsed_or_named_error("calib.yaml", [&] {
    const enclose::perception::CameraModel camera = enclose::io::parse_calibration(text, "calib.yaml");
    // What was accepted must write and read back.
    enclose::io::parse_calibration(enclose::io::ros_camera_info_yaml(camera, "fuzz"), "calib.yaml");
  });
  return 0;
}
