// enclose run SCENARIO: one closed-loop simulation, its run folder and plots.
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

#include "commands.hpp"
#include "output_files.hpp"
#include "enclose/sim/vision_source.hpp"
#include "vision_video.hpp"
#include "enclose/sim/report.hpp"
#include "enclose/sim/scenario.hpp"
#include "enclose/sim/simulator.hpp"

namespace fs = std::filesystem;

namespace enclose::tools {

namespace {

// The files `enclose run` writes: cleared from --out before a run, so none of an earlier
// run survives beside this one's.
const std::vector<std::string> kRunFiles = {"config.yaml", "trajectory.csv", "events.csv",
                                            "vision.csv",  "summary.json",   "trajectories.png",
                                            "inputs.png",  "errors.png",     "video.mp4"};

/// Flushes the run's row files between rows, every `every` output samples, so a kill
/// leaves each ending on a whole row; a failed write stops the run at once (OutputError).
class RowFlusher final : public sim::Observer {
 public:
  RowFlusher(std::vector<RowFile*> files, int every) : files_(std::move(files)), every_(every) {}
  void observe(const sim::Model&, const sim::Snapshot& snap) override {
    if (!snap.is_output) return;
    // The first output row carries trajectory.csv's header: on disk from the start.
    if (++outputs_ != 1 && outputs_ % every_ != 0) return;
    for (RowFile* f : files_) f->flush();
  }

 private:
  std::vector<RowFile*> files_;
  int every_;
  long outputs_ = 0;
};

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

std::string data_dir() {
  // An installed enclose (PREFIX/bin/enclose) reads PREFIX/share/enclose; a build tree's
  // reads the source tree it was built from. ENCLOSE_DATA_DIR overrides both.
  if (const char* env = std::getenv("ENCLOSE_DATA_DIR")) return env;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path installed = exe.parent_path().parent_path() / "share" / "enclose";
    if (fs::is_directory(installed / "datasets", ec)) return installed.string();
  }
  return ENCLOSE_SOURCE_DIR;
}

std::string data_path(const std::string& relative) { return data_dir() + "/" + relative; }

void run_plot_script(const std::string& script_name, const char* override_env, const fs::path& dir, bool quiet,
                     const std::string& complete_files) {
  const char* env = std::getenv(override_env);
  const std::string script = env ? env : data_path("tools/" + script_name);
  const std::string python = fs::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
  const std::string cmd = python + " '" + script + "' '" + dir.string() + "'" + (quiet ? " >/dev/null 2>&1" : "");
  if (std::system(cmd.c_str()) != 0)
    std::cerr << "enclose: warning: plotting failed (" << cmd << "); " << complete_files << " are complete\n";
}

void make_output_dir(const std::string& dir, const std::string& option) {
  const fs::path p = fs::absolute(dir);
  const fs::path parent = p.parent_path();
  if (!fs::is_directory(parent))
    throw std::runtime_error(option + " = '" + dir + "': its parent folder '" + parent.string() + "' does not exist");
  std::error_code ec;
  fs::create_directory(p, ec);
  if (ec || !fs::is_directory(p))
    throw std::runtime_error(option + " = '" + dir + "': cannot create the folder (" + ec.message() + ")");
}

namespace {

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
  bool quiet = false;
  std::vector<std::string> set;
  long long seed = -1;
};

/// --bench: the scenario run `repetitions` times without files, timed; a JSON report.
int bench_run(const sim::Model& model, int repetitions) {
  std::vector<double> wall;
  sim::State st;
  for (int k = 0; k < repetitions; ++k) {
    sim::MetricsRecorder metrics(model);
    const std::unique_ptr<sim::MeasurementSource> source = sim::make_measurement_source(model);
    const auto t0 = std::chrono::steady_clock::now();
    st = sim::simulate(model, *source, metrics);
    wall.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(wall.begin(), wall.end());
  const nlohmann::json report = {{"scenario", model.name},
                                 {"repetitions", repetitions},
                                 {"wall_time_s_median", wall[wall.size() / 2]},
                                 {"wall_time_s_min", wall.front()},
                                 {"steps", st.steps},
                                 {"rejected_steps", st.rejected_steps},
                                 {"rhs_evaluations", st.rhs_evaluations},
                                 {"realtime_factor", model.duration / wall[wall.size() / 2]}};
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
            << "results    " << out.string() << "/ (config.yaml, trajectory.csv, events.csv, summary.json"
            << (vision ? ", vision.csv" : "") << (video ? ", video.mp4" : "") << (options.no_plots ? "" : ", *.png")
            << ")\n";
}

}  // namespace

Command add_run_command(CLI::App& app) {
  auto opt = std::make_shared<RunOptions>();
  CLI::App* cmd = app.add_subcommand("run", "simulate a scenario and write its run folder");
  cmd->add_option("scenario", opt->scenario,
                  "scenario YAML (default: the paper's MATLAB scenario through the cameras)");
  cmd->add_option("--out", opt->out,
                  "run folder (default: runs/<scenario name>); its parent must exist. The files this command writes "
                  "are removed from it first; a folder another run is writing (its .lock) is refused");
  cmd->add_option("--duration", opt->duration, "override the scenario's duration [s]")
      ->check(finite_in(0, 1e7, true, "seconds"));
  cmd->add_option("--mode", opt->mode, "override simulation.mode")->check(CLI::IsMember({"continuous", "sampled"}));
  cmd->add_option("--rtol", opt->rtol, "override simulation.rtol (continuous mode)")->check(finite_in(0, 1, true));
  cmd->add_option("--set", opt->set,
                  "KEY.PATH=VALUE: override any scenario key before validation (repeatable; list indices from 0, "
                  "e.g. --set measurement.link.latency=0.066 --set robots.list.2.pose=[1,2,pi/3])")
      ->take_all();
  cmd->add_option("--seed", opt->seed,
                  "seed of every random stream of the run (measurement.seed, robots.generate.seed)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--bench", opt->bench, "time N repetitions without writing files; print a JSON report")
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--no-plots", opt->no_plots, "skip the PNG plots");
  cmd->add_flag("--video", opt->video,
                "write video.mp4 (vision runs do by default): top-down view beside every camera");
  cmd->add_flag("--no-video", opt->no_video, "vision runs: skip video.mp4");
  cmd->add_flag("--quiet,-q", opt->quiet, "print only errors");

  return [opt]() -> int {
    sim::ScenarioOverrides ov;
    ov.duration = opt->duration;
    ov.mode = opt->mode;
    ov.rtol = opt->rtol;
    ov.set = opt->set;
    ov.seed = opt->seed;
    const sim::Model model = sim::load_scenario(opt->scenario, ov);

    if (opt->bench > 0) return bench_run(model, opt->bench);

    const std::string out_dir = opt->out.empty() ? "runs/" + model.name : opt->out;
    if (opt->out.empty()) fs::create_directories("runs");
    make_output_dir(out_dir, "--out");
    const fs::path out = fs::absolute(out_dir);
    const FolderLock lock(out, "enclose run");
    clear_outputs(out, kRunFiles);
    write_text(out / "config.yaml", sim::resolved_scenario_yaml(model));

    RowFile csv(out / "trajectory.csv");
    sim::TrajectoryCsvWriter writer(csv.stream(), /*flush_every=*/1 << 30);  // RowFlusher flushes
    writer.write_header(model);
    csv.flush();  // every row file has its header on disk from the start
    RowFile events_file(out / "events.csv");
    sim::EventLogWriter events(events_file.stream());
    events_file.flush();  // the header is on disk from the start
    sim::MetricsRecorder metrics(model);
    sim::ObserverList observers;
    observers.add(writer);
    observers.add(events);
    observers.add(metrics);
    std::unique_ptr<Progress> progress;
    if (!opt->quiet && isatty(STDERR_FILENO)) {
      progress = std::make_unique<Progress>(model.duration);
      observers.add(*progress);
    }
    const StopSignals stop;
    std::unique_ptr<sim::MeasurementSource> source;
    std::unique_ptr<RowFile> vision_log;
    sim::VisionMeasurementSource* vision = nullptr;
    if (model.measurement == sim::MeasurementKind::vision) {
      vision_log = std::make_unique<RowFile>(out / "vision.csv");
      // The video shows what the cameras see, not only what perception read.
      auto v =
          std::make_unique<sim::VisionMeasurementSource>(model, &vision_log->stream(), /*full_frames=*/!opt->no_video);
      vision = v.get();
      source = std::move(v);
      vision_log->flush();  // its header is on disk from the start
    } else {
      if (opt->video) throw std::runtime_error("--video: needs a vision scenario (measurement.source: vision)");
      source = std::make_unique<sim::IdealMeasurementSource>(model);
    }
    std::unique_ptr<VisionVideo> video;
    if (vision && !opt->no_video) {
      video = std::make_unique<VisionVideo>(out / "video.mp4", model, *vision);
      observers.add(*video);
    }
    std::vector<RowFile*> row_files = {&csv, &events_file};
    if (vision_log) row_files.push_back(vision_log.get());
    RowFlusher flusher(row_files, 20);
    observers.add(flusher);
    const auto t0 = std::chrono::steady_clock::now();
    const sim::State final_state = sim::simulate(model, *source, observers, stop.flag());
    sim::RunInfo info;
    info.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    info.interrupted = stop.requested();
    if (video) video->close();
    progress.reset();
    for (RowFile* f : row_files) f->flush();
    nlohmann::json summary = sim::summary_json(model, metrics, final_state, info);
    if (vision) summary["vision"] = sim::vision_summary_json(final_state, *vision, info.wall_time_s);
    write_text(out / "summary.json", sim::json_text(summary));
    if (!opt->no_plots && !info.interrupted)
      run_plot_script("plot_run.py", "ENCLOSE_PLOT_SCRIPT", out, opt->quiet, "trajectory.csv and summary.json");
    if (!opt->quiet) print_run_report(*opt, model, metrics, final_state, info, summary, vision, out, video != nullptr);
    if (info.interrupted) {
      std::cerr << "enclose: interrupted at t = " << metrics.last_time
                << " s; the run folder holds what was simulated\n";
      return stop.exit_code();  // 130 for SIGINT, 143 for SIGTERM
    }
    return 0;
  };
}

}  // namespace enclose::tools
