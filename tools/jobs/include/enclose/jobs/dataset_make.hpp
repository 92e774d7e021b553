#pragma once
/// @file
/// `enclose dataset make SPEC` as a library call: renders the image set an image-set spec
/// describes (datasets/README.md) into a folder, its labels with ground truth beside the
/// images, each written whole (an interrupted make leaves labels that list exactly the
/// images written so far).
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include <atomic>
#include <cstddef>
#include <filesystem>
#include <string>

#include "enclose/config/field_rules.hpp"
#include "enclose/jobs/output_files.hpp"

namespace enclose::jobs {

struct DatasetMakeConfig {
  std::string spec;          ///< the image-set spec (YAML)
  std::string out;           ///< the set's folder (its parent must exist)
  int limit = -1;            ///< stop after this many images (-1: every image the spec describes)
  bool scenes_only = false;  ///< labels and scenes.jsonl, no images: another renderer draws them
};

template <class A>
void describe(A& a, DatasetMakeConfig& c) {
  a.text("spec", c.spec);
  a.text("out", c.out);
  a.whole("limit", c.limit, -1, 100000000, "must be a whole number of images (-1: all)");
  a.flag("scenes_only", c.scenes_only);
}

struct DatasetMakeResult {
  std::size_t written = 0;  ///< images (or scenes) written
  std::size_t total = 0;    ///< what the spec (and the limit) asked for
  double seconds = 0, render_ms_per_image = 0;
  bool interrupted = false;
};

/// Makes the set. Every scene is checked before the first image is written; a bad spec
/// or scene throws config::ConfigError naming the file, the group and the image; a write
/// that fails throws OutputError naming the file. `stop`, where set, ends the make after
/// the image being written (result.interrupted).
DatasetMakeResult make_dataset(const DatasetMakeConfig& config, const std::atomic<bool>* stop = nullptr);

/// A labels file (JSON Lines), each line on disk as soon as it is written (RowFile).
class LabelsWriter {
 public:
  LabelsWriter(const std::filesystem::path& path, const nlohmann::json& header);
  void line(const nlohmann::json& j);
  /// The last checkpoint and the close, checked.
  void close() { file_.close(); }

 private:
  RowFile file_;
};

/// `bgr` as a PNG (grey where !color), written atomically: a kill never leaves a torn
/// image under a name the labels list.
void write_png(const std::filesystem::path& path, const cv::Mat& bgr, bool color);

}  // namespace enclose::jobs
