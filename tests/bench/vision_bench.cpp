// Real-time factor of the five-robot vision-in-the-loop scenario (render + perceive +
// control, 5 cameras x 30 Hz x 640x480) and where the time goes, with
// measurement.render: regions (the default: a tracking camera draws only the windows its
// perception reads, same measurements) and full (every pixel of every frame). (Perception
// on a worker thread overlapping the next render was tried: on 2 cores it competes with
// llvmpipe's own rasterizer threads and the factor fell from 2.27 to 2.14.) Each iteration
// simulates `seconds` of paper_gazebo_vision.yaml from the start.
#include <benchmark/benchmark.h>

#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <stdexcept>

#include "enclose/sim/metrics.hpp"
#include "enclose/sim/scenario.hpp"
#include "enclose/sim/simulator.hpp"
#include "enclose/sim/vision_source.hpp"

namespace {

using namespace enclose;

struct LoopTimes {
  double wall = 0, render = 0, perception = 0;
  std::int64_t images = 0, region_images = 0, rerenders = 0;
};

/// One run in a child process: Mesa fixes llvmpipe's thread count at a process's first
/// context, and the two render modes use different counts (RendererOptions::
/// rasterizer_threads), so each run gets a fresh process. The times come back on a pipe.
LoopTimes run_in_child(const sim::Model& model) {
  int fds[2];
  if (pipe(fds) != 0) throw std::runtime_error("pipe failed");
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    close(fds[0]);
    LoopTimes t;
    {
      sim::VisionMeasurementSource source(model);
      sim::MetricsRecorder metrics(model);
      const auto t0 = std::chrono::steady_clock::now();
      sim::simulate(model, source, metrics);
      t.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      t.render = source.timings().render_s;
      t.perception = source.timings().perception_s;
      t.images = source.timings().images;
      t.region_images = source.timings().region_images;
      t.rerenders = source.timings().full_rerenders;
    }
    const bool ok = write(fds[1], &t, sizeof t) == static_cast<ssize_t>(sizeof t);
    _exit(ok ? 0 : 1);
  }
  close(fds[1]);
  LoopTimes t;
  const bool got = read(fds[0], &t, sizeof t) == static_cast<ssize_t>(sizeof t);
  close(fds[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  if (!got || !WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw std::runtime_error("the benchmark's child run failed");
  return t;
}

void BM_VisionLoop(benchmark::State& state) {
  sim::ScenarioOverrides ov;
  ov.duration = static_cast<double>(state.range(0));
  sim::Model model =
      sim::load_scenario(std::string(ENCLOSE_SOURCE_DIR) + "/datasets/scenarios/paper_gazebo_vision.yaml", ov);
  model.vision.loop.render_regions = state.range(1) != 0;
  LoopTimes sum;
  for (auto _ : state) {
    const LoopTimes t = run_in_child(model);
    state.SetIterationTime(t.wall);
    sum.wall += t.wall;
    sum.render += t.render;
    sum.perception += t.perception;
    sum.images += t.images;
    sum.region_images += t.region_images;
    sum.rerenders += t.rerenders;
  }
  const double runs = static_cast<double>(state.iterations());
  state.counters["realtime_factor"] = model.duration * runs / sum.wall;
  state.counters["render_ms_per_image"] = 1e3 * sum.render / sum.images;
  state.counters["perception_ms_per_image"] = 1e3 * sum.perception / sum.images;
  // Rendering is the main thread's; perception runs on a worker thread overlapping it,
  // so the shares add up to more than 1. The rest of the main thread: waiting for the
  // last robot's perception, control, integration.
  state.counters["render_share"] = sum.render / sum.wall;
  state.counters["perception_share"] = sum.perception / sum.wall;
  state.counters["main_thread_other_share"] = 1.0 - sum.render / sum.wall;
  state.counters["region_image_share"] = static_cast<double>(sum.region_images) / static_cast<double>(sum.images);
  state.counters["rerendered_whole"] = static_cast<double>(sum.rerenders) / runs;
  state.SetLabel(model.vision.loop.render_regions ? "render: regions" : "render: full");
}
BENCHMARK(BM_VisionLoop)->Args({20, 1})->Args({20, 0})->Unit(benchmark::kSecond)->Iterations(2)->UseManualTime();

}  // namespace

BENCHMARK_MAIN();
