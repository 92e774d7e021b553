#include "enclose/sim/vision_readers.hpp"

#include "enclose/io/calibration.hpp"

namespace enclose::sim {

const FileReaders& vision_file_readers() {
  static const FileReaders readers{[](const std::string& path) { return io::load_calibration(path); }};
  return readers;
}

}  // namespace enclose::sim
