#include "enclose/jobs/output_level.hpp"

#include <iostream>

namespace enclose::jobs {

OutputLevel& output_level() {
  static OutputLevel level = OutputLevel::normal;
  return level;
}

void verbose_note(const std::string& message) {
  if (output_level() == OutputLevel::verbose) std::cerr << "enclose: " << message << "\n";
}

}  // namespace enclose::jobs
