// The jobs without the CLI, through the libraries alone: a program makes an image set
// (jobs::make_dataset) and measures it (jobs::edge_bench, its folder); replays recorded
// footage (sim::replay_footage, and jobs::replay from a replay config as replay.yaml holds
// it) and footage it made (jobs::make_footage); runs a sweep (jobs::start_sweep, a task, collect); and runs a scenario
// (jobs::run, with an add-on as the CLI's video is). Every job's config, an image-set spec and a
// sweep file are files through their field lists (describe()), written and read back.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>

#include "enclose/config/config_error.hpp"
#include "enclose/jobs/dataset_make.hpp"
#include "enclose/jobs/edge_bench.hpp"
#include "enclose/jobs/footage_make.hpp"
#include "enclose/jobs/output_level.hpp"
#include "enclose/jobs/replay.hpp"
#include "enclose/jobs/run.hpp"
#include "enclose/jobs/sweep.hpp"
#include "enclose/sim/archive.hpp"
#include "enclose/sim/edge_bench.hpp"
#include "enclose/sim/image_set.hpp"
#include "enclose/sim/image_set_reader.hpp"
#include "enclose/sim/replay.hpp"
#include "enclose/sim/replay_config.hpp"
#include "enclose/sim/replay_input.hpp"
#include "enclose/sim/sweep.hpp"

namespace fs = std::filesystem;
using namespace enclose;

namespace {

const fs::path kSource = ENCLOSE_SOURCE_DIR;

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("enclose_jobs_" + name + "_" + std::to_string(getpid()));
  fs::remove_all(d);
  return d;
}

class CountingSink final : public sim::ReplaySink {
 public:
  void frame(const perception::Frame&, const perception::Measurement& m, const sim::OpenLoopCommand*) override {
    ++frames;
    valid += m.valid;
  }
  int frames = 0, valid = 0;
};

/// A replay job into `out` writing only its tables (no video, no plots).
jobs::ReplayRun tables_only(const fs::path& out) {
  jobs::ReplayRun run;
  run.out = out.string();
  run.video = false;
  run.plots = false;
  return run;
}

}  // namespace

TEST(Jobs, AnImageSetMadeThroughTheLibraryIsMeasuredThroughItToo) {
  const fs::path out = fresh_dir("set");
  jobs::DatasetMakeConfig config;
  config.spec = (kSource / "datasets/image_sets/edges_small.yaml").string();
  config.out = out.string();
  config.limit = 6;
  const jobs::DatasetMakeResult made = jobs::make_dataset(config);
  EXPECT_EQ(made.written, 6u);
  EXPECT_EQ(made.total, 6u);
  EXPECT_FALSE(made.interrupted);
  // The bench as a job: its folder written, its figures through the numbers it measured.
  jobs::EdgeBenchConfig bench;
  bench.dataset = out.string();
  bench.out = out.string() + "_bench";
  bench.methods = {perception::EdgeMethod::area};
  bench.predict_from = sim::EdgeBenchSeed::truth;
  bench.plots = false;
  const jobs::EdgeBenchReport report = jobs::edge_bench(bench);
  EXPECT_FALSE(report.interrupted);
  for (const char* f : {"results.csv", "columns.json", "summary.json", "report.md", "report.html"})
    EXPECT_TRUE(fs::is_regular_file(fs::path(bench.out) / f)) << f;
  EXPECT_FALSE(fs::exists(fs::path(bench.out) / "error_vs_distance.png"));
  ASSERT_EQ(report.summaries.size(), 1u);
  const sim::BenchRow& all = report.summaries[0].all;
  EXPECT_EQ(all.images, 6);
  EXPECT_GE(all.detected, 3);
  EXPECT_EQ(all.false_detections, 0);
  EXPECT_LT(all.line_px.rms, 0.1);
  EXPECT_NE(report.markdown.find("area"), std::string::npos);
  // results.csv has a header and one row per image.
  std::ifstream csv(fs::path(bench.out) / "results.csv");
  int lines = 0;
  for (std::string line; std::getline(csv, line);) ++lines;
  EXPECT_EQ(lines, 7);
  // A stop already asked for measures nothing and says so.
  const std::atomic<bool> stop{true};
  const jobs::EdgeBenchReport stopped = jobs::edge_bench(bench, &stop);
  EXPECT_TRUE(stopped.interrupted);
  EXPECT_EQ(stopped.summaries[0].all.detected, 0);
  fs::remove_all(bench.out);
  // A bad spec is the library's error too, naming the file.
  std::ofstream(out.string() + "_bad.yaml") << "name: x\ngroups: 3\n";
  config.spec = out.string() + "_bad.yaml";
  config.out = (out.string() + "_bad");
  EXPECT_THROW(jobs::make_dataset(config), config::ConfigError);
  fs::remove_all(out);
  fs::remove(out.string() + "_bad.yaml");
}

TEST(Jobs, FootageReplaysFromItsConfigThroughTheLibrary) {
  const fs::path d = fresh_dir("replay");
  fs::create_directories(d);
  std::ofstream(d / "replay.yaml") << "footage:\n  path: " << (kSource / "datasets/footage/sample/clip.mp4").string()
                                   << "\n  calibration: " << (kSource / "datasets/footage/sample/camera.yaml").string()
                                   << "\nperception: {transfer: srgb}\n";
  const sim::ReplayConfig config = sim::load_replay_config((d / "replay.yaml").string());
  sim::OpenedFootage in = sim::open_replay_input(config.input);
  sim::ReplayOptions options;
  options.target = config.target;
  options.perception.edges.transfer = config.transfer;
  options.camera = in.camera;
  CountingSink sink;
  const sim::ReplaySummary summary = sim::replay_footage(*in.source, options, sink);
  EXPECT_EQ(summary.frames, 301u);
  EXPECT_EQ(sink.frames, 301);
  EXPECT_GE(sink.valid, 285);

  // The replay as a job: its folder, and the replay.yaml it writes replays the same.
  const jobs::ReplayReport report = jobs::replay(config, tables_only(d / "out"));
  EXPECT_EQ(report.summary.frames, 301u);
  EXPECT_EQ(report.summary.valid, static_cast<std::size_t>(sink.valid));
  EXPECT_FALSE(report.controller);
  for (const char* f : {"measurements.csv", "columns.json", "summary.json", "replay.yaml", "report.html"})
    EXPECT_TRUE(fs::is_regular_file(d / "out" / f)) << f;
  EXPECT_FALSE(fs::exists(d / "out" / "annotated.mp4"));
  EXPECT_FALSE(fs::exists(d / "out" / "commands.csv"));
  const auto text = [](const fs::path& f) {
    std::ifstream file(f);
    return std::string(std::istreambuf_iterator<char>(file), {});
  };
  const std::string first = text(d / "out" / "measurements.csv");
  jobs::replay(sim::load_replay_config((d / "out" / "replay.yaml").string()), tables_only(d / "again"));
  EXPECT_EQ(text(d / "again" / "measurements.csv"), first);
  fs::remove_all(d);
}

TEST(Jobs, ASweepRunsOnTheLocalPoolAndItsTasksAndCollectRunThroughTheLibrary) {
  const fs::path d = fresh_dir("sweep");
  fs::create_directories(d);
  std::ofstream(d / "study.yaml") << "base: " << (kSource / "datasets/scenarios/paper_matlab.yaml").string()
                                  << "\nset: {duration: 2}\ngrid: {controller.eps: [0.01, 0.02]}\n";
  jobs::OutputLevel& level = jobs::output_level();
  level = jobs::OutputLevel::quiet;
  jobs::SweepBackend backend;
  backend.jobs = 2;
  const jobs::StopSignals stop;
  const fs::path out = d / "out";
  EXPECT_EQ(jobs::start_sweep((d / "study.yaml").string(), out.string(), backend, false, stop), 0);
  for (const char* f : {"sweep.yaml", "sweep.csv", "sweep_summary.json", "timing.json"})
    EXPECT_TRUE(fs::is_regular_file(out / f)) << f;
  for (int i = 0; i < 2; ++i) {
    const fs::path run = sim::run_folder(out.string(), i);
    for (const char* f : {"config.yaml", "summary.json", "status.json"})
      EXPECT_TRUE(fs::is_regular_file(run / f)) << run / f;
  }
  // The same folder again is refused without resume; one task again, then collect.
  EXPECT_THROW(jobs::start_sweep((d / "study.yaml").string(), out.string(), backend, false, stop), std::runtime_error);
  EXPECT_EQ(jobs::run_sweep_task(out, 1, nullptr), 0);
  EXPECT_THROW(jobs::run_sweep_task(out, 2, nullptr), std::runtime_error);
  EXPECT_EQ(jobs::collect_sweep_folder(out, false), 0);
  level = jobs::OutputLevel::normal;
  fs::remove_all(d);
}

namespace {
/// An add-on as the CLI's video and bag are: it sees every step and is closed at the end.
class CountingAddOn final : public jobs::RunAddOn, public sim::Observer {
 public:
  void source_made(const sim::Model&, sim::VisionMeasurementSource* vision) override {
    made = true;
    if (refuse) throw std::runtime_error("--thing: needs a vision scenario");
    EXPECT_EQ(vision, nullptr);
  }
  void observe(const sim::Model&, sim::VisionMeasurementSource*, const fs::path& out,
               sim::ObserverList& observers) override {
    EXPECT_TRUE(fs::is_regular_file(out / "config.yaml"));
    observers.add(*this);
  }
  void observe(const sim::Model&, const sim::Snapshot&) override {
    if (++steps == fail_at_step) throw std::runtime_error("thing.csv: no space left on device");
  }
  void close() override { closed = true; }
  bool refuse = false, made = false, closed = false;
  int steps = 0, fail_at_step = -1;
};
}  // namespace

TEST(Jobs, AScenarioRunsIntoItsFolderThroughTheLibraryWithWhatAProgramAdds) {
  const fs::path d = fresh_dir("run");
  fs::create_directories(d);
  jobs::RunConfig config;
  config.scenario = (kSource / "datasets/scenarios/paper_matlab.yaml").string();
  config.overrides.duration = 2;
  config.out = (d / "out").string();
  config.plots = false;
  CountingAddOn add_on;
  const jobs::RunReport run = jobs::run(config, nullptr, {&add_on});
  EXPECT_TRUE(add_on.made);
  EXPECT_TRUE(add_on.closed);
  EXPECT_GT(add_on.steps, 10);
  EXPECT_FALSE(run.info.interrupted);
  EXPECT_NEAR(run.simulated_until, 2.0, 1e-9);
  EXPECT_FALSE(run.violated_safety);
  EXPECT_EQ(run.vision_images, 0u);
  EXPECT_EQ(run.summary["interrupted"], false);
  for (const char* f : {"config.yaml", "trajectory.csv", "events.csv", "columns.json", "summary.json", "report.html"})
    EXPECT_TRUE(fs::is_regular_file(d / "out" / f)) << f;
  // A stop asked before the first step: the folder is finished with what was simulated.
  const std::atomic<bool> stop{true};
  const jobs::RunReport stopped = jobs::run(config, &stop);
  EXPECT_TRUE(stopped.info.interrupted);
  EXPECT_LT(stopped.simulated_until, 0.1);
  EXPECT_EQ(stopped.summary["interrupted"], true);
  // An add-on that cannot serve the run stops it with its own error.
  CountingAddOn refusing;
  refusing.refuse = true;
  EXPECT_THROW(jobs::run(config, nullptr, {&refusing}), std::runtime_error);
  EXPECT_FALSE(refusing.closed);
  // A run failing midway (here one add-on's write): every add-on is closed, then the
  // error is the run's, and the tables hold whole rows of what was simulated.
  CountingAddOn failing, beside;
  failing.fail_at_step = 20;
  try {
    jobs::run(config, nullptr, {&beside, &failing});
    ADD_FAILURE() << "the failed write did not stop the run";
  } catch (const std::runtime_error& e) { EXPECT_STREQ(e.what(), "thing.csv: no space left on device"); }
  EXPECT_TRUE(failing.closed);
  EXPECT_TRUE(beside.closed);
  EXPECT_EQ(beside.steps, 20);
  std::ifstream file(d / "out" / "trajectory.csv");
  const std::string trajectory{std::istreambuf_iterator<char>(file), std::istreambuf_iterator<char>()};
  ASSERT_FALSE(trajectory.empty());
  EXPECT_EQ(trajectory.back(), '\n');
  fs::remove_all(d);
}

TEST(Jobs, FootageMadeThroughTheLibraryReplaysThroughItToo) {
  const fs::path d = fresh_dir("footage");
  fs::create_directories(d);
  jobs::FootageConfig config;
  config.scenario = (kSource / "datasets/footage/sample_clip.yaml").string();
  config.out = (d / "clip").string();
  config.duration = 1;
  config.fps = 10;
  const jobs::FootageReport made = jobs::make_footage(config);
  EXPECT_EQ(made.frames, 11u);  // t = 0, 0.1, ..., 1 s (the sample clip's 10 s at 30 Hz: 301)
  EXPECT_FALSE(made.interrupted);
  for (const char* f : {"clip.mp4", "camera.yaml", "telemetry.csv", "truth.csv", "columns.json", "summary.json"})
    EXPECT_TRUE(fs::is_regular_file(d / "clip" / f)) << f;
  sim::ReplayConfig replay;
  replay.input.footage = (d / "clip" / "clip.mp4").string();
  replay.input.calib = (d / "clip" / "camera.yaml").string();
  replay.input.telemetry = (d / "clip" / "telemetry.csv").string();
  const jobs::ReplayReport replayed = jobs::replay(replay, tables_only(d / "replay"));
  EXPECT_EQ(replayed.summary.frames, 11u);
  EXPECT_GE(replayed.summary.valid, 9u);
  // A clip too long to simulate first is refused before anything is rendered.
  config.duration = 1e6;
  EXPECT_THROW(jobs::make_footage(config), std::runtime_error);
  fs::remove_all(d);
}

namespace {

/// `config` written as its file, read back: every field the same; and a file with one bad
/// value refused in one line naming the file, the key, the value and the rule.
template <class Config>
void round_trips(const Config& config, const std::string& name, const std::string& bad_key, const std::string& bad_line,
                 const std::string& rule) {
  const fs::path dir = fresh_dir("config_" + name);
  fs::create_directories(dir);
  const fs::path file = dir / (name + ".yaml");
  std::ofstream(file) << sim::config_yaml(config, "enclose " + name);
  const Config back = sim::load_config<Config>(file.string(), name + " config");
  EXPECT_EQ(sim::config_fields(back), sim::config_fields(config)) << name;
  EXPECT_FALSE(sim::config_fields(config).empty());
  std::ofstream(dir / "bad.yaml") << bad_line << "\n";
  try {
    sim::load_config<Config>((dir / "bad.yaml").string(), name + " config");
    ADD_FAILURE() << name << ": " << bad_line << " was accepted";
  } catch (const config::ConfigError& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.find('\n'), std::string::npos) << m;
    EXPECT_NE(m.find((dir / "bad.yaml").string() + ": " + bad_key), std::string::npos) << m;
    EXPECT_NE(m.find(rule), std::string::npos) << m;
  }
  fs::remove_all(dir);
}

}  // namespace

TEST(JobConfigs, EveryJobsConfigIsAFileThatReadsBackTheSameAndRefusesABadValueByName) {
  jobs::RunConfig run;
  run.scenario = "datasets/scenarios/paper_matlab.yaml";
  run.overrides.duration = 3;
  run.overrides.mode = "sampled";
  run.overrides.set = {"controller.eps=0.02", "robots.list[2].pose=[1, 2, pi/3]"};
  run.overrides.seed = 7;
  run.long_format = true;
  round_trips(run, "run", "overrides.seed", "overrides: {seed: 1.5}", "must be an integer 0 .. 2^53");

  jobs::EdgeBenchConfig bench;
  bench.dataset = "datasets/image_sets/edges_small";
  bench.methods = {perception::EdgeMethod::area, perception::EdgeMethod::model};
  bench.predict_from = sim::EdgeBenchSeed::truth;
  bench.target_tags = {3, 4, 5};
  bench.target_radius = 0.5;
  bench.transfer = perception::Transfer::srgb;
  round_trips(bench, "edge_bench", "edge_methods[1]", "dataset: x\nedge_methods: [area, sobel]",
              "must be canny, gradient, area or model");

  jobs::FootageConfig footage;
  footage.scenario = "datasets/scenarios/paper_matlab_vision.yaml";
  footage.robot = 2;
  footage.duration = 2.5;
  footage.format = "mcap";
  round_trips(footage, "footage", "fps", "fps: 0", "must be > 0 Hz");

  jobs::DatasetMakeConfig make;
  make.spec = "datasets/image_sets/edges_small.yaml";
  make.out = "/tmp/x";
  make.limit = 3;
  round_trips(make, "dataset_make", "limit", "limit: -2", "must be a whole number of images");

  jobs::SweepBackend backend;
  backend.backend = "slurm";
  backend.max_parallel = 4;
  backend.slurm_options = {"--partition=debug"};
  round_trips(backend, "sweep_backend", "backend", "backend: pbs", "must be local or slurm");
}

TEST(JobConfigs, ImageSetSpecsAndSweepsGoThroughTheSameFieldListsBothWays) {
  // The shipped specs, written from their field lists and read back: the same spec.
  for (const char* spec : {"edges_small.yaml", "edges_conditions.yaml"}) {
    const sim::ImageSetSpec s = sim::load_image_set_spec((kSource / "datasets/image_sets" / spec).string());
    const fs::path file = fresh_dir("spec") += ".yaml";
    std::ofstream(file) << sim::config_yaml(s, "");
    const sim::ImageSetSpec back = sim::load_image_set_spec(file.string());
    EXPECT_EQ(sim::config_fields(back), sim::config_fields(s)) << spec;
    EXPECT_EQ(sim::image_set_size(back), sim::image_set_size(s)) << spec;
    fs::remove(file);
  }
  // And one with cases, listed seeds and a random axis of each kind.
  const fs::path cases = fresh_dir("cases") += ".yaml";
  std::ofstream(cases) << "name: cases\nbase: " << (kSource / "datasets/scenarios/paper_matlab.yaml").string()
                       << "\nset: {duration: 1}\ncases:\n"
                          "  - {name: sampled, set: {simulation.mode: sampled, measurement: {source: ideal}}}\n"
                          "  - {name: plain}\ngrid: {robots.defaults.gains.k2: [4, 6]}\n"
                          "random: {controller.eps: {uniform: [0.01, 0.03]}, controller.wbar: {normal: [0.5, 0.01]},"
                          " duration: {choice: [1, 2]}}\nseeds: [7, 9]\n";
  for (const std::string& sweep : {(kSource / "datasets/sweeps/sampling_rate.yaml").string(),
                                   (kSource / "datasets/sweeps/vision_noise_latency.yaml").string(),
                                   (kSource / "datasets/sweeps/initial_conditions.yaml").string(), cases.string()}) {
    sim::SweepSpec s = sim::load_sweep_spec(sweep);
    const fs::path file = fresh_dir("sweep") += ".yaml";
    std::ofstream(file) << sim::config_yaml(s, "");
    const sim::SweepSpec back = sim::load_sweep_spec(file.string());
    EXPECT_EQ(sim::config_fields(back), sim::config_fields(s)) << sweep;
    const std::vector<sim::SweepRun> a = sim::expand_sweep(s), b = sim::expand_sweep(back);
    ASSERT_EQ(a.size(), b.size()) << sweep;
    for (std::size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i].set(s), b[i].set(back)) << sweep << " run " << i;
      EXPECT_EQ(a[i].seed, b[i].seed) << sweep << " run " << i;
    }
    fs::remove(file);
  }
  fs::remove(cases);
}
