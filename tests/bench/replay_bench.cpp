// Replay speed: decode + perceive the shipped sample clip (640x480 MPEG-4, lens
// distortion, noise, motion blur), frames per second. Target: at least 500.
#include <benchmark/benchmark.h>

#include "enclose/perception/calibration.hpp"
#include "enclose/perception/frame_source.hpp"

namespace {

using namespace enclose::perception;

const std::string kSample = std::string(ENCLOSE_SOURCE_DIR) + "/datasets/footage/sample";

void BM_ReplayDecodeAndPerceive(benchmark::State& state) {
  const CameraModel camera = load_calibration(kSample + "/camera.yaml");
  const Telemetry telemetry = load_telemetry(kSample + "/telemetry.csv");
  std::int64_t frames = 0, valid = 0;
  for (auto _ : state) {
    WithTelemetry source(std::make_unique<VideoFileSource>(kSample + "/clip.mp4"), telemetry);
    TargetPerception perceive(camera, TargetSpec{});
    Frame frame;
    while (source.next(frame)) {
      valid += perceive.process(frame).valid;
      ++frames;
    }
  }
  state.counters["frames_per_second"] = benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
  state.counters["valid_fraction"] = static_cast<double>(valid) / frames;
}
BENCHMARK(BM_ReplayDecodeAndPerceive)->Unit(benchmark::kMillisecond)->MinTime(2.0)->UseRealTime();

void BM_DecodeOnly(benchmark::State& state) {
  std::int64_t frames = 0;
  for (auto _ : state) {
    VideoFileSource source(kSample + "/clip.mp4");
    Frame frame;
    while (source.next(frame)) ++frames;
  }
  state.counters["frames_per_second"] = benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_DecodeOnly)->Unit(benchmark::kMillisecond)->MinTime(2.0)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
