#pragma once
// Debian's opencv-doc example photographs (package opencv-doc, which tools/setup.sh
// installs): real scenes that hold no target, read by several of perception's tests.
#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

namespace enclose::testing {

inline const std::filesystem::path kOpencvDocData = "/usr/share/doc/opencv-doc/examples/data";

/// The folder's JPEG and PNG files, sorted by name (so that what a test draws for each is
/// the same on every machine); empty where opencv-doc is not installed.
inline std::vector<std::filesystem::path> opencv_doc_photo_files() {
  std::vector<std::filesystem::path> out;
  if (!std::filesystem::is_directory(kOpencvDocData)) return out;
  for (const auto& e : std::filesystem::directory_iterator(kOpencvDocData)) {
    const std::string ext = e.path().extension().string();
    if (ext == ".jpg" || ext == ".png") out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace enclose::testing
