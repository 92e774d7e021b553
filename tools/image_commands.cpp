// enclose render SCENARIO: the camera images of a scenario's robots at a given time.
// enclose dataset make SPEC: an image set with ground truth (datasets/README.md).
#include <atomic>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <optional>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "commands.hpp"
#include "output_files.hpp"
#include "enclose/render/ground_truth.hpp"
#include "enclose/render/renderer.hpp"
#include "enclose/render/scene_checks.hpp"
#include "enclose/render/degrade.hpp"
#include "enclose/sim/vision_readers.hpp"
#include "enclose/sim/image_set.hpp"
#include "enclose/sim/scenario.hpp"
#include "enclose/sim/metrics.hpp"
#include "enclose/sim/simulator.hpp"

namespace fs = std::filesystem;

namespace enclose::tools {

namespace {

/// The labels file, one JSON object per line, each on disk as soon as it is written:
/// an interrupted run leaves a readable file that lists every image written so far,
/// and a write error fails the command at once (RowFile).
class LabelsWriter {
 public:
  LabelsWriter(const fs::path& path, const nlohmann::json& header) : file_(path) { line(header); }
  void line(const nlohmann::json& j) {
    // Text in labels comes from scenario and spec files, which are checked to be UTF-8;
    // replacing is the guard for anything that is not, rather than a throw mid-set.
    file_.stream() << j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
    file_.flush();
  }
  /// The last checkpoint and the close, checked.
  void close() { file_.close(); }

 private:
  RowFile file_;
};

void write_image(const fs::path& path, const cv::Mat& bgr, bool color) {
  cv::Mat out = bgr;
  if (!color) cv::cvtColor(bgr, out, cv::COLOR_BGR2GRAY);
  // Encoded in memory and written by the checked atomic writer: a full disk is one
  // error naming the file (not libpng's own message), and a kill never leaves a torn
  // PNG under a name the labels could list.
  std::vector<unsigned char> png;
  if (!cv::imencode(".png", out, png)) throw OutputError(path.string() + ": cannot encode the image as PNG");
  write_text(path, std::string(png.begin(), png.end()));
}

}  // namespace

Command add_render_command(CLI::App& app) {
  struct Options {
    std::string scenario = data_path("datasets/scenarios/paper_gazebo.yaml");
    std::string out;
    double time = 0.0;
    int robot = 0;  // 0: every robot
    std::string antialiasing, backend;
  };
  auto opt = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand("render", "Write each robot's camera image of a scenario at a given time");
  cmd->add_option("scenario", opt->scenario, "Scenario YAML (default: datasets/scenarios/paper_gazebo.yaml)");
  cmd->add_option("--out", opt->out,
                  "Output folder (default: runs/<scenario name>_render; its parent must exist; an earlier render's "
                  "files there are removed)");
  cmd->add_option("--time", opt->time, "Simulated time of the images [s] (ideal measurements up to then)")
      ->check(finite_in(0, 1e7, false, "seconds"));
  cmd->add_option("--robot", opt->robot, "Only this robot's camera (1-based, as everywhere; default: every robot)")
      ->check(integer_in(1, 1000, "1-based"));
  cmd->add_option("--antialiasing", opt->antialiasing, "none | analytic | msaa4 (default: the scenario's)");
  cmd->add_option("--backend", opt->backend, "osmesa | egl (default: the scenario's)");
  return [opt]() {
    sim::ScenarioOverrides ov;
    if (opt->time > 0) ov.duration = opt->time;
    sim::Model model = sim::load_scenario(opt->scenario, ov, sim::vision_file_readers());
    if (!opt->antialiasing.empty())
      model.vision.renderer.antialiasing =
          parse_for("--antialiasing", [&] { return render::parse_antialiasing(opt->antialiasing); });
    if (!opt->backend.empty())
      model.vision.renderer.backend = parse_for("--backend", [&] { return render::parse_backend(opt->backend); });
    if (opt->robot > model.n())
      throw std::runtime_error("--robot = " + std::to_string(opt->robot) + ": the scenario has robots 1.." +
                               std::to_string(model.n()));
    const std::string out_dir = opt->out.empty() ? default_out(model.name + "_render") : opt->out;
    make_output_dir(out_dir, "--out");
    const fs::path out = fs::absolute(out_dir);
    const FolderLock lock(out, "enclose render");
    std::vector<std::string> stale{"config.yaml", "labels.jsonl"};
    for (int i = 0; i <= std::max(model.n(), 64); ++i) stale.push_back("camera_" + std::to_string(i) + ".png");
    clear_outputs(out, stale);
    write_text(out / "config.yaml", sim::resolved_scenario_yaml(model));
    // The state at --time: the initial one, or where the ideal-measurement loop ends.
    sim::State state = sim::State::initial(model);
    if (opt->time > 0) {
      sim::IdealMeasurementSource source(model);
      sim::ObserverList no_observers;
      state = sim::simulate(model, source, no_observers);
    }
    const render::World world = sim::world_at(model, model.vision, state.pose, model.target.position(state.t), 0.0);
    render::Renderer renderer(model.vision.renderer);
    LabelsWriter labels(
        out / "labels.jsonl",
        sim::image_set_header(
            model.name, {{"scenario", model.source_file}, {"time", state.t}, {"renderer", renderer.description()}}));
    for (int i = 0; i < model.n(); ++i) {
      if (opt->robot > 0 && i + 1 != opt->robot) continue;
      const render::Scene scene =
          render::camera_view(world, i, model.vision.mount, render::pan_towards_target(world, i));
      const cv::Mat image = render::degrade(renderer.render(scene), model.vision.degradations, model.seed + i);
      const std::string file = "camera_" + std::to_string(i + 1) + ".png";  // robot numbers are 1-based
      write_image(out / file, image, true);
      nlohmann::json rec = sim::image_record(scene, render::compute_ground_truth(scene));
      rec["file"] = file;
      rec["params"] = {{"time", state.t}, {"robot", i + 1}};
      labels.line(rec);
    }
    labels.close();
    std::cout << "wrote " << (opt->robot > 0 ? 1 : model.n()) << " camera images at t = " << state.t << " s to "
              << out.string() << "\n";
    return 0;
  };
}

Command add_dataset_command(CLI::App& app) {
  struct Options {
    std::string spec;
    std::string out;
    int limit = -1;
    bool scenes_only = false;
  };
  auto opt = std::make_shared<Options>();
  CLI::App* dataset = app.add_subcommand("dataset", "Image sets with ground truth");
  dataset->require_subcommand(1);
  CLI::App* make = dataset->add_subcommand("make", "Render the image set a spec describes");
  make->add_option("spec", opt->spec, "Image-set spec YAML (datasets/README.md)")->required();
  make->add_option("--out", opt->out,
                   "Output folder (default: runs/<spec name>; its parent must exist; an earlier set's labels, spec "
                   "and images/ there are removed first)");
  make->add_option("--limit", opt->limit, "Stop after this many images")->check(integer_in(1, 100000000));
  make->add_flag("--scenes-only", opt->scenes_only,
                 "Write the labels and scenes.jsonl (each image's full scene) but no images: another renderer "
                 "draws them (tools/cycles/make_cycles_set.py)");
  return [opt]() {
    const sim::ImageSetSpec spec = sim::load_image_set_spec(opt->spec);
    const std::size_t described = sim::image_set_size(spec);
    const std::size_t total = opt->limit >= 0 ? std::min<std::size_t>(described, opt->limit) : described;
    // A set is made one image at a time and never held: the only bound is the disk's.
    // Even so a spec this large is a typo rather than a plan; --limit makes it explicit.
    constexpr std::size_t kMaxImages = 10'000'000;
    if (total > kMaxImages)
      throw sim::ConfigError(spec.source_file + ": groups describe " + std::to_string(described) +
                             " images: more than " + std::to_string(kMaxImages) + " (pass --limit to make a part)");
    // Every scene is checked before the first image is written (made and dropped again).
    sim::for_each_image_item(spec, total, [&spec](std::size_t i, const sim::ImageItem& item) {
      try {
        render::validate(item.scene);
      } catch (const std::invalid_argument& e) {
        throw sim::ConfigError(spec.source_file + ": group '" + item.group + "', image " + std::to_string(i) + ": " +
                               e.what());
      }
      return true;
    });
    const std::string out_dir = opt->out.empty() ? default_out(spec.name) : opt->out;
    make_output_dir(out_dir, "--out");
    const fs::path out = fs::absolute(out_dir);
    const FolderLock lock(out, "enclose dataset make");
    // Images of an earlier set must not survive beside labels that no longer list them.
    clear_outputs(out, {"labels.jsonl", "spec.yaml", "images", "scenes.jsonl"});
    if (!opt->scenes_only) fs::create_directories(out / "images");
    write_text(out / "spec.yaml", read_text_file(opt->spec));
    // Scenes only: no GL context is made (the images come from another renderer).
    std::optional<render::Renderer> renderer;
    if (!opt->scenes_only) renderer.emplace(spec.vision.renderer);
    LabelsWriter labels(out / "labels.jsonl",
                        sim::image_set_header(
                            spec.name, {{"spec", "spec.yaml"},
                                        {"renderer", renderer ? renderer->description() : "none (scenes only)"},
                                        {"antialiasing", render::antialiasing_name(spec.vision.renderer.antialiasing)},
                                        {"images", total}}));
    std::optional<LabelsWriter> scenes;
    if (opt->scenes_only)
      scenes.emplace(out / "scenes.jsonl", nlohmann::json{{"format", "enclose-scenes"}, {"version", 1}});
    const StopSignals stop;
    const auto t0 = std::chrono::steady_clock::now();
    std::size_t written = 0;
    double render_ms = 0;
    sim::for_each_image_item(spec, total, [&](std::size_t i, const sim::ImageItem& item) {
      if (stop.requested()) return false;
      std::ostringstream name;
      name << "images/" << std::setw(6) << std::setfill('0') << i << ".png";
      if (renderer) {
        const auto r0 = std::chrono::steady_clock::now();
        const cv::Mat clean = renderer->render(item.scene);
        render_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - r0).count();
        write_image(out / name.str(), render::degrade(clean, item.degradations, item.seed), spec.color);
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
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::cout << "wrote " << written << " of " << total << " images to " << out.string() << " in " << std::fixed
              << std::setprecision(2) << seconds << " s (rendering " << (written ? render_ms / written : 0.0)
              << " ms per image)" << (stop.requested() ? ", interrupted" : "") << "\n";
    return stop.requested() ? stop.exit_code() : 0;
  };
}

}  // namespace enclose::tools
