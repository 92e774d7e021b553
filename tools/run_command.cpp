// enclose run SCENARIO: one closed-loop simulation, its run folder and plots.
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <thread>

#include "commands.hpp"
#include "render_process.hpp"
#include "output_files.hpp"
#include "enclose/sim/vision_readers.hpp"
#include "enclose/sim/vision_source.hpp"
#include "run_bag.hpp"
#include "enclose/jobs/run_folder.hpp"
#include "vision_video.hpp"
#include "enclose/sim/columns.hpp"
#include "enclose/sim/report.hpp"
#include "enclose/sim/scenario.hpp"
#include "enclose/sim/simulator.hpp"

namespace fs = std::filesystem;

namespace enclose::tools {

using jobs::RunFolder;
using jobs::RunTables;

namespace {

std::string figure(const nlohmann::json& j, const char* key) {
  if (!j.contains(key) || !j[key].is_number()) return "n/a";
  std::ostringstream o;
  o << j[key].get<double>();
  return o.str();
}

/// A one-line progress report on a terminal, at most a few times a second.
class Progress final : public sim::Observer {
 public:
  explicit Progress(double duration) : duration_(duration), last_(std::chrono::steady_clock::now()) {}
  void observe(const sim::Model&, const sim::Snapshot& snap) override {
    const auto now = std::chrono::steady_clock::now();
    if (now - last_ < std::chrono::milliseconds(250)) return;
    last_ = now;
    std::fprintf(stderr, "\r  t = %7.2f / %.2f s (%3.0f%%)", snap.t, duration_, 100.0 * snap.t / duration_);
    std::fflush(stderr);
    shown_ = true;
  }
  ~Progress() override {
    if (shown_) std::fprintf(stderr, "\r%60s\r", "");
  }

 private:
  double duration_;
  std::chrono::steady_clock::time_point last_;
  bool shown_ = false;
};

std::string default_scenario() { return data_path("datasets/scenarios/paper_matlab_vision.yaml"); }

}  // namespace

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

struct RunOptions {
  std::string scenario = default_scenario();
  std::string out;
  double duration = -1;
  std::string mode;
  double rtol = -1;
  int bench = 0;
  bool no_plots = false;
  bool video = false;
  bool no_video = false;
  bool long_format = false;
  bool bag = false;
  bool fail_on_violation = false;
  double video_fps = 10;
  std::vector<std::string> set;
  long long seed = -1;
};

/// Every k-th camera frame goes into the video (0: no video).
int video_frame_every(const sim::Model& model, const RunOptions& opt) {
  if (opt.no_video) return 0;
  return std::max(1, static_cast<int>(std::lround(model.integrator.control_rate / opt.video_fps)));
}

/// Two of every five cameras' region frames drawn by a second render process
/// (render_process.hpp: one process's GL contexts take turns), at least one camera's. Not
/// with a video: its tile process and encoder already keep the second core busy, and the
/// loop was slower with both (the main job 5.6x against 6.4x, the Gazebo run 6.3x against
/// 6.7x real time; without a video 10.2x and 12.0-12.3x against 7.8x and 8.8x).
void render_on_both_cores(const sim::Model& model, sim::VisionMeasurementSource& source) {
  if (auto frames = start_frame_process(model)) source.set_frame_renderer(std::move(frames), (2 * model.n() + 2) / 5);
}

/// This process's CPU time and its children's that have been waited for (the video's
/// tile process, reaped when the video closes).
double process_cpu_s() {
  double total = 0;
  for (const int who : {RUSAGE_SELF, RUSAGE_CHILDREN}) {
    rusage u{};
    getrusage(who, &u);
    total += double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
  }
  return total;
}

struct BenchTimes {
  std::vector<double> wall, cpu;
  sim::State last;
  std::int64_t video_frames = 0;
  nlohmann::json stages;  ///< where the last repetition's time went (vision runs)

  double median_wall() {
    std::vector<double> w = wall;
    std::sort(w.begin(), w.end());
    return w[w.size() / 2];
  }
  nlohmann::json json(const sim::Model& model) {
    std::vector<double> c = cpu;
    std::sort(c.begin(), c.end());
    const double median = median_wall();
    nlohmann::json j = {{"wall_time_s_median", median},
                        {"wall_time_s_min", *std::min_element(wall.begin(), wall.end())},
                        {"process_cpu_s_median", c[c.size() / 2]},
                        {"realtime_factor", model.duration / median}};
    if (!stages.is_null()) j["stages"] = stages;
    return j;
  }
};

/// The cost of each stage of a vision run, in s of its thread's wall time and ms per
/// camera image: on the loop's thread rendering, the estimator (outlier gate, hold and
/// predict, pan servo, link), waiting for perception, and control with integration and
/// the observers (everything outside the cameras); on the perception worker, perception
/// (overlapping the rendering); with a video, its tiles, map and encoding on its own
/// worker (overlapping the loop) and the loop's copies for it and waits on it.
nlohmann::json stage_costs(const sim::VisionTimings& t, double wall_s, const VisionVideo* video) {
  const double per_image = t.images ? 1e3 / static_cast<double>(t.images) : 0.0;
  const double waiting = std::max(0.0, t.measure_s - t.render_s - t.estimator_s);
  nlohmann::json stages = {
      {"images", t.images},
      {"loop_thread",
       {{"render_s", t.render_s},
        {"estimator_s", t.estimator_s},
        {"waiting_for_perception_s", waiting},
        {"control_integration_and_observers_s", std::max(0.0, wall_s - t.measure_s)}}},
      {"perception_worker", {{"perception_s", t.perception_s}}},
      {"ms_per_image", {{"render", t.render_s * per_image}, {"perception", t.perception_s * per_image}}}};
  if (video) {
    const VisionVideo::Costs& c = video->costs();
    stages["video_worker"] = {{"tiles_s", c.tiles_s}, {"map_s", c.map_s}, {"encode_s", c.encode_s}};
    stages["loop_thread"]["video_copies_s"] = c.loop_copy_s;
    stages["loop_thread"]["waiting_for_video_s"] = c.loop_wait_s;
    const double frames = static_cast<double>(std::max<std::int64_t>(1, video->frames()));
    stages["ms_per_video_frame"] = {
        {"tiles", 1e3 * c.tiles_s / frames}, {"map", 1e3 * c.map_s / frames}, {"encode", 1e3 * c.encode_s / frames}};
  }
  return stages;
}

/// --bench: the scenario run `repetitions` times without files, timed; a JSON report. A
/// vision run is timed again with its video written (to a temporary file, then removed),
/// from the loop's start to the video's last frame on disk, as `run` writes it.
int bench_run(const sim::Model& model, int repetitions, int video_frame_every) {
  BenchTimes plain, with_video;
  const bool vision = model.measurement == sim::MeasurementKind::vision && video_frame_every > 0;
  const fs::path video_path = fs::temp_directory_path() / ("enclose-bench-" + std::to_string(getpid()) + "-video.mp4");
  for (int k = 0; k < repetitions; ++k) {
    for (BenchTimes* times : {&plain, &with_video}) {
      if (times == &with_video && !vision) continue;
      sim::MetricsRecorder metrics(model);
      const std::unique_ptr<sim::MeasurementSource> source = sim::make_measurement_source(model);
      if (auto* cameras = dynamic_cast<sim::VisionMeasurementSource*>(source.get()); cameras && times == &plain)
        render_on_both_cores(model, *cameras);  // as run does: with a video, its tiles take the other core
      sim::ObserverList observers;
      observers.add(metrics);
      const double cpu0 = process_cpu_s();
      const auto t0 = std::chrono::steady_clock::now();
      std::unique_ptr<VisionVideo> video;
      if (times == &with_video) {
        video = std::make_unique<VisionVideo>(video_path, model, dynamic_cast<sim::VisionMeasurementSource&>(*source),
                                              video_frame_every);
        observers.add(*video);
      }
      times->last = sim::simulate(model, *source, observers);
      if (video) {
        video->close();
        times->video_frames = video->frames();
      }
      times->wall.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      times->cpu.push_back(process_cpu_s() - cpu0);
      if (const auto* cameras = dynamic_cast<const sim::VisionMeasurementSource*>(source.get()))
        times->stages = stage_costs(cameras->timings(), times->wall.back(), video.get());
    }
  }
  std::error_code ec;
  fs::remove(video_path, ec);
  nlohmann::json report = {{"scenario", model.name},
                           {"repetitions", repetitions},
                           {"steps", plain.last.steps},
                           {"rejected_steps", plain.last.rejected_steps},
                           {"rhs_evaluations", plain.last.rhs_evaluations},
                           {"cores", std::thread::hardware_concurrency()}};
  report.update(plain.json(model));
  if (vision) {
    nlohmann::json v = with_video.json(model);
    v["video_frames"] = with_video.video_frames;
    v["video_fps"] = model.integrator.control_rate / video_frame_every;
    v["slowdown"] = with_video.median_wall() / plain.median_wall();
    report["with_video"] = v;
  }
  std::cout << sim::json_text(report);
  return 0;
}

/// What a run prints when it is done (the figures with their units).
void print_run_report(const RunOptions& options, const sim::Model& model, const sim::MetricsRecorder& metrics,
                      const sim::State& final_state, const sim::RunInfo& info, const nlohmann::json& summary,
                      const sim::VisionMeasurementSource* vision, const fs::path& out, bool video) {
  std::cout << "scenario   " << model.name << " (" << options.scenario << ")\n"
            << "simulated  " << metrics.last_time << " s in " << info.wall_time_s << " s wall, " << final_state.steps
            << " steps, " << final_state.rhs_evaluations << " law evaluations\n"
            << "safety     " << (metrics.violated_safety() ? "VIOLATED" : "kept") << ", precision "
            << (metrics.violated_precision() ? "VIOLATED" : "kept") << "\n"
            << "tail |e|   "
            << figure(summary,
                      model.variant == control::Variant::bearing ? "max_abs_e_beta_tail" : "max_abs_e_rho_tail")
            << (model.variant == control::Variant::bearing ? " rad (beta), " : " m (rho), ")
            << figure(summary, "max_abs_e_alpha_tail") << " rad (alpha), last "
            << summary["tail_window_s"].get<double>() << " s" << (info.interrupted ? " (n/a: interrupted)" : "") << "\n"
            << (model.heading_loop
                    ? "heading    funnel " +
                          std::string(summary["violated_heading_funnel"].get<bool>() ? "VIOLATED" : "kept") +
                          ", tail |e_theta| " + figure(summary, "max_abs_e_theta_tail") +
                          " rad (Remark 6 heading loop)\n"
                    : std::string())
            << (vision ? "vision     " + std::to_string(vision->timings().images) + " images rendered and perceived, " +
                             summary["vision"]["time_split"]["share_text"].get<std::string>() + "\n"
                       : std::string())
            << "results    " << out.string() << "/ (config.yaml, trajectory.csv, events.csv, summary.json, columns.json"
            << (options.long_format ? ", trajectory_long.csv" : "") << (vision ? ", vision.csv" : "")
            << (video ? ", video.mp4" : "") << (options.no_plots ? "" : ", *.png") << ")\n";
}

/// The run's measurements: the cameras (vision.csv beside them) or the ideal source.
std::unique_ptr<sim::MeasurementSource> measurement_source(const sim::Model& model, const RunOptions& opt,
                                                           RunFolder& folder, sim::VisionMeasurementSource*& vision) {
  if (model.measurement != sim::MeasurementKind::vision) {
    if (opt.video) throw std::runtime_error("--video: needs a vision scenario (measurement.source: vision)");
    return std::make_unique<sim::IdealMeasurementSource>(model);
  }
  auto v = std::make_unique<sim::VisionMeasurementSource>(model, folder.vision_log());
  if (opt.no_video) render_on_both_cores(model, *v);  // a video's tiles and encoder take the other core
  vision = v.get();
  return v;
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

/// 130 or 143 for a run a signal stopped, 3 for a violation with --fail-on-violation.
int run_exit_code(const RunOptions& opt, const sim::MetricsRecorder& metrics, const sim::RunInfo& info,
                  const StopSignals& stop) {
  if (info.interrupted) {
    std::cerr << "enclose: interrupted at t = " << metrics.last_time << " s; the run folder holds what was simulated\n";
    return stop.exit_code();  // 130 for SIGINT, 143 for SIGTERM
  }
  if (opt.fail_on_violation && (metrics.violated_safety() || metrics.violated_precision())) {
    std::cerr << "enclose: the run violated its " << (metrics.violated_safety() ? "safety bounds" : "precision funnels")
              << " (--fail-on-violation): exit 3\n";
    return 3;
  }
  return 0;
}

void add_run_flags(CLI::App* cmd, RunOptions& opt) {
  cmd->add_option("scenario", opt.scenario, "scenario YAML (default: the paper's MATLAB scenario through the cameras)");
  cmd->add_option("--out", opt.out,
                  "run folder (default: runs/<scenario name>); its parent must exist. The files this command writes "
                  "are removed from it first; a folder another run is writing (its .lock) is refused");
  cmd->add_option("--duration", opt.duration, "override the scenario's duration [s]")
      ->check(finite_in(0, 1e7, true, "seconds"));
  cmd->add_option("--mode", opt.mode, "override simulation.mode")->check(CLI::IsMember({"continuous", "sampled"}));
  cmd->add_option("--rtol", opt.rtol, "override simulation.rtol (continuous mode)")->check(finite_in(0, 1, true));
  cmd->add_option("--set", opt.set,
                  "KEY.PATH=VALUE: override any scenario key before validation (repeatable; list indices from 0, "
                  "e.g. --set measurement.link.latency=0.066 --set robots.list.2.pose=[1,2,pi/3])")
      ->take_all();
  cmd->add_option("--seed", opt.seed, "seed of every random stream of the run (measurement.seed, robots.generate.seed)")
      ->check(integer_in(0));
  cmd->add_option("--bench", opt.bench,
                  "time N repetitions without writing files (a vision run: also with its video, at --video-fps, "
                  "unless --no-video); print a JSON report")
      ->check(integer_in(1, std::numeric_limits<long long>::max(), "repetitions"));
  cmd->add_flag("--no-plots", opt.no_plots, "skip the PNG plots");
  cmd->add_flag("--video", opt.video, "write video.mp4 (vision runs do by default): top-down view beside every camera");
  cmd->add_flag("--no-video", opt.no_video, "vision runs: skip video.mp4");
  cmd->add_flag("--bag", opt.bag,
                "vision runs: also write bag.mcap, a ROS 2 bag of every camera frame (grey PNG), CameraInfo, TF, "
                "odometry, the measured bearings and the commands (tools/run_bag.hpp)");
  cmd->add_option("--video-fps", opt.video_fps,
                  "video.mp4's frame rate: every k-th camera frame, k = round(control_rate / fps), is drawn and "
                  "encoded (on a worker thread) for it, so a lower rate costs less")
      ->check(finite_in(0, 1000, true, "Hz"));
  cmd->add_flag("--fail-on-violation,--strict", opt.fail_on_violation,
                "exit 3 when the run crossed a safety bound or a precision funnel (the run folder is written as "
                "always)");
  cmd->add_flag("--long", opt.long_format,
                "also write trajectory_long.csv: t,robot,quantity,value, one row per value (pandas' long format)");
}

int run_scenario(const RunOptions& opt) {
  sim::ScenarioOverrides ov;
  ov.duration = opt.duration;
  ov.mode = opt.mode;
  ov.rtol = opt.rtol;
  ov.set = opt.set;
  ov.seed = opt.seed;
  verbose_note("scenario: " + fs::absolute(opt.scenario).string());
  const sim::Model model = sim::load_scenario(opt.scenario, ov, sim::vision_file_readers());

  if (opt.bench > 0) return bench_run(model, opt.bench, video_frame_every(model, opt));

  const std::string out_dir = opt.out.empty() ? default_out(model.name) : opt.out;
  make_output_dir(out_dir, "--out");
  const fs::path out = fs::absolute(out_dir);
  const FolderLock lock(out, "enclose run");
  clear_outputs(out, jobs::kRunFiles);
  RunTables tables;
  tables.long_format = opt.long_format;
  tables.vision = model.measurement == sim::MeasurementKind::vision;
  RunFolder folder(out, model, tables);
  sim::MetricsRecorder metrics(model);
  sim::ObserverList observers;
  folder.observe_with(observers);
  observers.add(metrics);
  std::unique_ptr<Progress> progress;
  if (!quiet() && isatty(STDERR_FILENO)) {
    progress = std::make_unique<Progress>(model.duration);
    observers.add(*progress);
  }
  const StopSignals stop;
  sim::VisionMeasurementSource* vision = nullptr;
  const std::unique_ptr<sim::MeasurementSource> source = measurement_source(model, opt, folder, vision);
  folder.tables_started();
  std::unique_ptr<VisionVideo> video;
  if (vision && !opt.no_video) {
    video = std::make_unique<VisionVideo>(out / "video.mp4", model, *vision, video_frame_every(model, opt));
    observers.add(*video);
  }
  std::unique_ptr<RunBag> bag;
  if (opt.bag) {
    if (!vision) throw std::runtime_error("--bag: needs a vision scenario (measurement.source: vision)");
    if (model.vision.loop.geometric_perception)
      throw std::runtime_error("--bag: measurement.perception = geometry makes no camera images to record");
    bag = std::make_unique<RunBag>(out / "bag.mcap", model, *vision);
    observers.add(*bag);
  }
  const auto t0 = std::chrono::steady_clock::now();
  const sim::State final_state = sim::simulate(model, *source, observers, stop.flag());
  sim::RunInfo info;
  info.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  info.interrupted = stop.requested();
  if (video) video->close();
  if (bag) bag->close();
  progress.reset();
  const nlohmann::json summary = run_summary(model, metrics, final_state, info, vision, opt.scenario);
  folder.finish(summary);
  if (!opt.no_plots && !info.interrupted)
    run_plot_script("plot_run.py", "ENCLOSE_PLOT_SCRIPT", out, "trajectory.csv and summary.json");
  write_run_report(model, summary, out, vision != nullptr);
  if (!quiet()) print_run_report(opt, model, metrics, final_state, info, summary, vision, out, video != nullptr);
  return run_exit_code(opt, metrics, info, stop);
}

}  // namespace

Command add_run_command(CLI::App& app) {
  return flags_command<RunOptions>(app.add_subcommand("run", "simulate a scenario and write its run folder"),
                                   add_run_flags, run_scenario);
}

}  // namespace enclose::tools
