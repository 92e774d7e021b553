#pragma once
// The checkout's files that the sim tests read (ENCLOSE_SOURCE_DIR: tests/CMakeLists.txt).
#include <filesystem>
#include <string>

namespace enclose::testing {

/// The checkout's root, as text to build command lines from.
inline const std::string kSourceDir = ENCLOSE_SOURCE_DIR;
/// The sample footage: clip.mp4, its camera.yaml and telemetry.csv.
inline const std::filesystem::path kFootageSample =
    std::filesystem::path(ENCLOSE_SOURCE_DIR) / "datasets/footage/sample";

/// A shipped scenario's file (datasets/scenarios/NAME.yaml).
inline std::string scenario_path(const std::string& name) {
  return kSourceDir + "/datasets/scenarios/" + name + ".yaml";
}

}  // namespace enclose::testing
