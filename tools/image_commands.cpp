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
#include "enclose/jobs/dataset_make.hpp"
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

using jobs::LabelsWriter;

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
      jobs::write_png(out / file, image, true);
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
    jobs::DatasetMakeConfig config;
    config.spec = opt->spec;
    config.limit = opt->limit;
    config.scenes_only = opt->scenes_only;
    config.out = opt->out.empty() ? default_out(sim::load_image_set_spec(opt->spec).name) : opt->out;
    const StopSignals stop;
    const jobs::DatasetMakeResult r = jobs::make_dataset(config, stop.flag());
    std::cout << "wrote " << r.written << " of " << r.total << " images to " << fs::absolute(config.out).string()
              << " in " << std::fixed << std::setprecision(2) << r.seconds << " s (rendering " << r.render_ms_per_image
              << " ms per image)" << (r.interrupted ? ", interrupted" : "") << "\n";
    return r.interrupted ? stop.exit_code() : 0;
  };
}

}  // namespace enclose::tools
