#include "enclose/jobs/run.hpp"

#include <chrono>
#include <cmath>
#include <memory>
#include <optional>

#include "enclose/jobs/figures.hpp"
#include "enclose/jobs/output_files.hpp"
#include "enclose/jobs/output_level.hpp"
#include "enclose/jobs/report_page.hpp"
#include "enclose/jobs/run_folder.hpp"
#include "enclose/sim/columns.hpp"
#include "enclose/sim/metrics.hpp"
#include "enclose/sim/vision_readers.hpp"

namespace fs = std::filesystem;

namespace enclose::jobs {
namespace {

// report.html: the summary against the scenario's bands (the funnels' final widths, or the
// safety bounds without precision constraints), the figures, the video, the events, the config.
void write_run_report(const sim::Model& model, const nlohmann::json& summary, const fs::path& out, bool vision) {
  const bool bearing = model.variant == control::Variant::bearing;
  const std::string radial = bearing ? "beta" : "rho", unit = bearing ? "rad" : "m";
  const bool interrupted = summary.value("interrupted", false);
  auto num = [&](const char* key) {
    return summary.contains(key) && summary[key].is_number() ? summary[key].get<double>() : NAN;
  };
  ReportPage page;
  page.title = "enclose run: " + model.name;
  page.subtitle = model.description +
                  (interrupted ? " (interrupted at t = " + figure_text(num("simulated_until_s"), "s") + ")" : "");
  auto kept = [&](const char* what, const char* key) {
    const bool violated = summary.value(key, false);
    page.rows.push_back({what, violated ? "violated" : "kept", "never crossed", !violated});
  };
  kept("safety bounds (7), (11)", "violated_safety");
  if (model.precision) kept("precision funnels", "violated_precision");
  const std::string tail = "last " + figure_text(num("tail_window_s"), "s");
  auto band_row = [&](const std::string& what, double value, double band, const std::string& u) {
    const bool known = std::isfinite(value);
    page.rows.push_back({what + ", " + tail, known ? figure_text(value, u) : "n/a (not reached)",
                         "<= " + figure_text(band, u), known ? std::optional<bool>(value <= band) : std::nullopt});
  };
  if (model.precision) {
    band_row("tail |e_" + radial + "|", num(("max_abs_e_" + radial + "_tail").c_str()), model.radial_funnel.final,
             unit);
    band_row("tail |e_alpha|, controlled pairs", num("max_abs_e_alpha_tail"), model.alpha_funnel.final, "rad");
  }
  page.rows.push_back({"tail |e_alpha|, closing pair (implied by (10), not controlled), " + tail,
                       figure_text(num("max_abs_e_alpha_closing_tail"), "rad"), "", std::nullopt});
  page.rows.push_back({"closest robot to target centre", figure_text(num("min_robot_target_distance_m"), "m"),
                       "> " + figure_text(model.target_radius + model.robot_radius, "m") + " (r0 + r_i)",
                       num("min_robot_target_distance_m") > model.target_radius + model.robot_radius});
  page.rows.push_back({"closest two robots", figure_text(num("min_robot_robot_distance_m"), "m"), "", std::nullopt});
  page.rows.push_back({"barrier-guard events", figure_text(num("barrier_guard_events"), ""), "", std::nullopt});
  page.rows.push_back({"simulated / wall time",
                       figure_text(num("simulated_until_s"), "s") + " in " + figure_text(num("wall_time_s"), "s"), "",
                       std::nullopt});
  page.figures = {"errors.png", "trajectories.png", "inputs.png"};
  if (vision) page.video = "video.mp4";
  page.table_csv = "events.csv";
  page.table_title = "Events (barrier guard, unusable measurements)";
  page.texts = {{"Resolved config (config.yaml)", "config.yaml"}};
  write_report_page(out, page);
}

nlohmann::json run_summary(const sim::Model& model, const sim::MetricsRecorder& metrics, const sim::State& final_state,
                           const sim::RunInfo& info, const sim::VisionMeasurementSource* vision,
                           const std::string& scenario) {
  nlohmann::json summary = sim::summary_json(model, metrics, final_state, info);
  if (vision) {
    summary["vision"] = sim::vision_summary_json(final_state, *vision, info.wall_time_s);
    // The camera every robot's frames were rendered with (the scenario's vision.camera).
    summary["vision"]["camera"] = sim::camera_json(model.vision.mount.model, {{"scenario", scenario}});
  }
  return summary;
}

}  // namespace

sim::Model load_run_model(const RunConfig& config) {
  verbose_note("scenario: " + fs::absolute(config.scenario).string());
  return sim::load_scenario(config.scenario, config.overrides, sim::vision_file_readers());
}

RunReport execute_run(const sim::Model& model, RunFolder& folder, const std::string& scenario,
                      const std::atomic<bool>* stop, const std::vector<RunAddOn*>& add_ons) {
  const fs::path& out = folder.dir();
  RunReport report;
  report.out = out.string();
  sim::MetricsRecorder metrics(model);
  sim::ObserverList observers;
  folder.observe_with(observers);
  observers.add(metrics);
  // The cameras (vision.csv beside them where the folder holds it) or the ideal source.
  std::unique_ptr<sim::MeasurementSource> source;
  sim::VisionMeasurementSource* vision = nullptr;
  if (model.measurement == sim::MeasurementKind::vision) {
    auto cameras = std::make_unique<sim::VisionMeasurementSource>(model, folder.vision_log());
    vision = cameras.get();
    source = std::move(cameras);
  } else {
    source = std::make_unique<sim::IdealMeasurementSource>(model);
  }
  for (RunAddOn* a : add_ons) a->source_made(model, vision);
  folder.tables_started();
  for (RunAddOn* a : add_ons) a->observe(model, vision, out, observers);
  const auto t0 = std::chrono::steady_clock::now();
  try {
    report.final_state = sim::simulate(model, *source, observers, stop);
  } catch (...) {
    // A run failing midway (a write refused, a step that throws): the add-ons' files are
    // finished while the source they read from is alive, so a video or a bag holds what
    // was simulated; the run's own error is the one reported.
    for (RunAddOn* a : add_ons) {
      try {
        a->close();
      } catch (const std::exception&) {  // NOLINT(bugprone-empty-catch): the first error is the run's
      }
    }
    throw;
  }
  report.info.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  report.info.interrupted = stop && stop->load();
  for (RunAddOn* a : add_ons) a->close();
  report.summary = run_summary(model, metrics, report.final_state, report.info, vision, scenario);
  folder.finish(report.summary);
  report.simulated_until = metrics.last_time;
  report.violated_safety = metrics.violated_safety();
  report.violated_precision = metrics.violated_precision();
  report.vision_images = vision ? vision->timings().images : 0;
  return report;
}

RunReport run(const RunConfig& config, const std::atomic<bool>* stop, const std::vector<RunAddOn*>& add_ons) {
  sim::Model model = load_run_model(config);
  const std::string out_dir = config.out.empty() ? default_out(model.name) : config.out;
  make_output_dir(out_dir, "--out");
  const fs::path out = fs::absolute(out_dir);
  const FolderLock lock(out, "enclose run");
  clear_outputs(out, kRunFiles);
  RunTables tables;
  tables.long_format = config.long_format;
  tables.vision = model.measurement == sim::MeasurementKind::vision;
  RunFolder folder(out, model, tables);
  RunReport report = execute_run(model, folder, config.scenario, stop, add_ons);
  if (config.plots && !report.info.interrupted)
    run_plot_script("plot_run.py", "ENCLOSE_PLOT_SCRIPT", out, "trajectory.csv and summary.json");
  write_run_report(model, report.summary, out, tables.vision);
  report.model = std::move(model);
  return report;
}

}  // namespace enclose::jobs
