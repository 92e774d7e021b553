// The jobs without the CLI: a program makes an image set (jobs::make_dataset), measures it
// (sim::run_edge_bench) and replays recorded footage (sim::replay_footage, from a replay
// config as replay.yaml holds it) through the libraries alone.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "enclose/config/config_error.hpp"
#include "enclose/jobs/dataset_make.hpp"
#include "enclose/sim/edge_bench.hpp"
#include "enclose/sim/image_set_reader.hpp"
#include "enclose/sim/replay.hpp"
#include "enclose/sim/replay_config.hpp"
#include "enclose/sim/replay_input.hpp"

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
  const sim::ImageSet set = sim::read_image_set(out.string());
  ASSERT_EQ(set.images.size(), 6u);
  sim::EdgeBenchOptions options;
  options.methods = {perception::EdgeMethod::area};
  options.seed = sim::EdgeBenchSeed::truth;
  const std::vector<sim::ImageResult> results = sim::run_edge_bench(set, options);
  ASSERT_EQ(results.size(), 6u);
  int measured = 0;
  for (const sim::ImageResult& r : results) {
    if (!r.valid) continue;
    ++measured;
    EXPECT_LT(std::abs(r.error_left_px), 0.1);
    EXPECT_LT(std::abs(r.error_right_px), 0.1);
  }
  EXPECT_GE(measured, 3);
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
  fs::remove_all(d);
}
