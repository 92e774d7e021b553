// Real-time factor of the five-robot vision-in-the-loop scenario (render + perceive +
// control, 5 cameras x 30 Hz x 640x480) and where the time goes, with
// measurement.render: regions (the default: a tracking camera draws only the windows its
// perception reads, same measurements) and full (every pixel of every frame). (Perception
// on a worker thread overlapping the next render was tried: on 2 cores it competes with
// llvmpipe's own rasterizer threads and the factor fell from 2.27 to 2.14.) Each iteration
// simulates `seconds` of paper_gazebo_vision.yaml from the start.
#include <benchmark/benchmark.h>

#include <chrono>

#include "enclose/sim/metrics.hpp"
#include "enclose/sim/scenario.hpp"
#include "enclose/sim/simulator.hpp"
#include "enclose/sim/vision_source.hpp"

namespace {

using namespace enclose;

void BM_VisionLoop(benchmark::State& state) {
  sim::ScenarioOverrides ov;
  ov.duration = static_cast<double>(state.range(0));
  sim::Model model =
      sim::load_scenario(std::string(ENCLOSE_SOURCE_DIR) + "/datasets/scenarios/paper_gazebo_vision.yaml", ov);
  model.vision.loop.render_regions = state.range(1) != 0;
  double wall = 0, render = 0, perception = 0;
  std::int64_t images = 0, region_images = 0;
  for (auto _ : state) {
    sim::VisionMeasurementSource source(model);
    sim::MetricsRecorder metrics(model);
    const auto t0 = std::chrono::steady_clock::now();
    sim::simulate(model, source, metrics);
    wall += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    render += source.timings().render_s;
    perception += source.timings().perception_s;
    images += source.timings().images;
    region_images += source.timings().region_images;
  }
  const double runs = static_cast<double>(state.iterations());
  state.counters["realtime_factor"] = model.duration * runs / wall;
  state.counters["render_ms_per_image"] = 1e3 * render / images;
  state.counters["perception_ms_per_image"] = 1e3 * perception / images;
  state.counters["render_share"] = render / wall;
  state.counters["perception_share"] = perception / wall;
  state.counters["control_and_other_share"] = 1.0 - (render + perception) / wall;
  state.counters["region_image_share"] = static_cast<double>(region_images) / static_cast<double>(images);
  state.SetLabel(model.vision.loop.render_regions ? "render: regions" : "render: full");
}
BENCHMARK(BM_VisionLoop)->Args({5, 1})->Args({5, 0})->Unit(benchmark::kSecond)->Iterations(2)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
