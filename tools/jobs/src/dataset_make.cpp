#include "enclose/jobs/dataset_make.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <chrono>
#include <iomanip>
#include <optional>
#include <sstream>
#include <vector>

#include "enclose/config/config_error.hpp"
#include "enclose/render/degrade.hpp"
#include "enclose/render/ground_truth.hpp"
#include "enclose/render/renderer.hpp"
#include "enclose/render/scene_checks.hpp"
#include "enclose/sim/image_set.hpp"

namespace fs = std::filesystem;

namespace enclose::jobs {

LabelsWriter::LabelsWriter(const fs::path& path, const nlohmann::json& header) : file_(path) { line(header); }

void LabelsWriter::line(const nlohmann::json& j) {
  // Text in labels comes from scenario and spec files, which are checked to be UTF-8;
  // replacing is the guard for anything that is not, rather than a throw mid-set.
  file_.stream() << j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
  file_.flush();
}

void write_png(const fs::path& path, const cv::Mat& bgr, bool color) {
  cv::Mat out = bgr;
  if (!color) cv::cvtColor(bgr, out, cv::COLOR_BGR2GRAY);
  // Encoded in memory and written by the checked atomic writer: a full disk is one
  // error naming the file (not libpng's own message), and a kill never leaves a torn
  // PNG under a name the labels could list.
  std::vector<unsigned char> png;
  if (!cv::imencode(".png", out, png)) throw OutputError(path.string() + ": cannot encode the image as PNG");
  write_text(path, std::string(png.begin(), png.end()));
}

DatasetMakeResult make_dataset(const DatasetMakeConfig& config, const std::atomic<bool>* stop) {
  const sim::ImageSetSpec spec = sim::load_image_set_spec(config.spec);
  const std::size_t described = sim::image_set_size(spec);
  const std::size_t total = config.limit >= 0 ? std::min<std::size_t>(described, config.limit) : described;
  // A set is made one image at a time and never held: the only bound is the disk's.
  // Even so a spec this large is a typo rather than a plan; --limit makes it explicit.
  constexpr std::size_t kMaxImages = 10'000'000;
  if (total > kMaxImages)
    throw config::ConfigError(spec.source_file + ": groups describe " + std::to_string(described) +
                              " images: more than " + std::to_string(kMaxImages) + " (pass --limit to make a part)");
  // Every scene is checked before the first image is written (made and dropped again).
  sim::for_each_image_item(spec, total, [&spec](std::size_t i, const sim::ImageItem& item) {
    try {
      render::validate(item.scene);
    } catch (const std::invalid_argument& e) {
      throw config::ConfigError(spec.source_file + ": group '" + item.group + "', image " + std::to_string(i) + ": " +
                                e.what());
    }
    return true;
  });
  make_output_dir(config.out, "--out");
  const fs::path out = fs::absolute(config.out);
  const FolderLock lock(out, "enclose dataset make");
  // Images of an earlier set must not survive beside labels that no longer list them.
  clear_outputs(out, {"labels.jsonl", "spec.yaml", "images", "scenes.jsonl"});
  if (!config.scenes_only) fs::create_directories(out / "images");
  write_text(out / "spec.yaml", read_text_file(config.spec));
  // Scenes only: no GL context is made (the images come from another renderer).
  std::optional<render::Renderer> renderer;
  if (!config.scenes_only) renderer.emplace(spec.vision.renderer);
  LabelsWriter labels(
      out / "labels.jsonl",
      sim::image_set_header(spec.name, {{"spec", "spec.yaml"},
                                        {"renderer", renderer ? renderer->description() : "none (scenes only)"},
                                        {"antialiasing", render::antialiasing_name(spec.vision.renderer.antialiasing)},
                                        {"images", total}}));
  std::optional<LabelsWriter> scenes;
  if (config.scenes_only)
    scenes.emplace(out / "scenes.jsonl", nlohmann::json{{"format", "enclose-scenes"}, {"version", 1}});
  const auto t0 = std::chrono::steady_clock::now();
  std::size_t written = 0;
  double render_ms = 0;
  sim::for_each_image_item(spec, total, [&](std::size_t i, const sim::ImageItem& item) {
    if (stop && stop->load()) return false;
    std::ostringstream name;
    name << "images/" << std::setw(6) << std::setfill('0') << i << ".png";
    if (renderer) {
      const auto r0 = std::chrono::steady_clock::now();
      const cv::Mat clean = renderer->render(item.scene);
      render_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - r0).count();
      write_png(out / name.str(), render::degrade(clean, item.degradations, item.seed), spec.color);
    } else {
      nlohmann::json scene = sim::scene_record(item.scene);
      scene["file"] = name.str();
      scenes->line(scene);
    }
    nlohmann::json rec = sim::image_record(item.scene, render::compute_ground_truth(item.scene));
    rec["file"] = name.str();
    rec["group"] = item.group;
    rec["params"] = item.params;
    // Linear, the default, is left unsaid (earlier sets' labels read the same).
    if (item.degradations.srgb) rec["camera"]["transfer"] = "srgb";
    labels.line(rec);
    ++written;
    return true;
  });
  labels.close();
  if (scenes) scenes->close();
  DatasetMakeResult result;
  result.written = written;
  result.total = total;
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  result.render_ms_per_image = written ? render_ms / written : 0.0;
  result.interrupted = stop && stop->load();
  return result;
}

}  // namespace enclose::jobs
