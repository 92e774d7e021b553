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
#include "enclose/jobs/run.hpp"
#include "vision_video.hpp"
#include "enclose/sim/columns.hpp"
#include "enclose/sim/report.hpp"
#include "enclose/sim/scenario.hpp"
#include "enclose/sim/simulator.hpp"

namespace fs = std::filesystem;

namespace enclose::tools {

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
void print_run_report(const RunOptions& options, const jobs::RunReport& run, bool video) {
  const sim::Model& model = run.model;
  const nlohmann::json& summary = run.summary;
  const sim::RunInfo& info = run.info;
  const bool vision = model.measurement == sim::MeasurementKind::vision;
  std::cout << "scenario   " << model.name << " (" << options.scenario << ")\n"
            << "simulated  " << run.simulated_until << " s in " << info.wall_time_s << " s wall, "
            << run.final_state.steps << " steps, " << run.final_state.rhs_evaluations << " law evaluations\n"
            << "safety     " << (run.violated_safety ? "VIOLATED" : "kept") << ", precision "
            << (run.violated_precision ? "VIOLATED" : "kept") << "\n"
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
            << (vision ? "vision     " + std::to_string(run.vision_images) + " images rendered and perceived, " +
                             summary["vision"]["time_split"]["share_text"].get<std::string>() + "\n"
                       : std::string())
            << "results    " << run.out << "/ (config.yaml, trajectory.csv, events.csv, summary.json, columns.json"
            << (options.long_format ? ", trajectory_long.csv" : "") << (vision ? ", vision.csv" : "")
            << (video ? ", video.mp4" : "") << (options.no_plots ? "" : ", *.png") << ")\n";
}

/// 130 or 143 for a run a signal stopped, 3 for a violation with --fail-on-violation.
int run_exit_code(const RunOptions& opt, const jobs::RunReport& run, const StopSignals& stop) {
  if (run.info.interrupted) {
    std::cerr << "enclose: interrupted at t = " << run.simulated_until
              << " s; the run folder holds what was simulated\n";
    return stop.exit_code();  // 130 for SIGINT, 143 for SIGTERM
  }
  if (opt.fail_on_violation && (run.violated_safety || run.violated_precision)) {
    std::cerr << "enclose: the run violated its " << (run.violated_safety ? "safety bounds" : "precision funnels")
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

/// What the CLI adds to a run (jobs::RunAddOn): the progress line on a terminal, video.mp4,
/// bag.mcap, and without a video a second render process for the cameras.
class CliRunAddOns final : public jobs::RunAddOn {
 public:
  explicit CliRunAddOns(const RunOptions& opt) : opt_(opt) {}
  void source_made(const sim::Model& model, sim::VisionMeasurementSource* vision) override {
    if (!vision && opt_.video)
      throw std::runtime_error("--video: needs a vision scenario (measurement.source: vision)");
    if (vision && opt_.no_video)
      render_on_both_cores(model, *vision);  // a video's tiles and encoder take the other core
  }
  void observe(const sim::Model& model, sim::VisionMeasurementSource* vision, const fs::path& out,
               sim::ObserverList& observers) override {
    if (!quiet() && isatty(STDERR_FILENO)) {
      progress_ = std::make_unique<Progress>(model.duration);
      observers.add(*progress_);
    }
    if (vision && !opt_.no_video) {
      video_ = std::make_unique<VisionVideo>(out / "video.mp4", model, *vision, video_frame_every(model, opt_));
      observers.add(*video_);
    }
    if (opt_.bag) {
      if (!vision) throw std::runtime_error("--bag: needs a vision scenario (measurement.source: vision)");
      if (model.vision.loop.geometric_perception)
        throw std::runtime_error("--bag: measurement.perception = geometry makes no camera images to record");
      bag_ = std::make_unique<RunBag>(out / "bag.mcap", model, *vision);
      observers.add(*bag_);
    }
  }
  void close() override {
    if (video_) video_->close();
    if (bag_) bag_->close();
    progress_.reset();
  }
  bool video() const { return video_ != nullptr; }

 private:
  const RunOptions& opt_;
  std::unique_ptr<Progress> progress_;
  std::unique_ptr<VisionVideo> video_;
  std::unique_ptr<RunBag> bag_;
};

int run_scenario(const RunOptions& opt) {
  jobs::RunConfig config;
  config.scenario = opt.scenario;
  config.overrides.duration = opt.duration;
  config.overrides.mode = opt.mode;
  config.overrides.rtol = opt.rtol;
  config.overrides.set = opt.set;
  config.overrides.seed = opt.seed;
  config.out = opt.out;
  config.long_format = opt.long_format;
  config.plots = !opt.no_plots;
  if (opt.bench > 0) {
    const sim::Model model = jobs::load_run_model(config);
    return bench_run(model, opt.bench, video_frame_every(model, opt));
  }
  const StopSignals stop;
  CliRunAddOns add_ons(opt);
  const jobs::RunReport run = jobs::run(config, stop.flag(), {&add_ons});
  if (!quiet()) print_run_report(opt, run, add_ons.video());
  return run_exit_code(opt, run, stop);
}

}  // namespace

Command add_run_command(CLI::App& app) {
  return flags_command<RunOptions>(app.add_subcommand("run", "simulate a scenario and write its run folder"),
                                   add_run_flags, run_scenario);
}

}  // namespace enclose::tools
