// ms per frame of the renderer at 640x480 (90 deg hfov) for a five-robot scene (the
// target and four other robots in view, textured ground), per backend and
// anti-aliasing setting; and the cost of the distortion warp and of degradations.
#include <benchmark/benchmark.h>

#include <sys/resource.h>

#include <cmath>
#include <future>
#include <memory>
#include <vector>

#include "enclose/render/degrade.hpp"
#include "enclose/render/renderer.hpp"
#include "enclose/render/world.hpp"

namespace {

using namespace enclose::render;

double process_cpu_ms() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return 1e3 * (u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-3 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

Scene five_robot_scene(bool distorted, int width = 640, int height = 480) {
  World w;
  for (int i = 0; i < 5; ++i) {
    const double a = 2 * M_PI * i / 5;
    w.robot_poses.emplace_back(3 * std::cos(a), 3 * std::sin(a), a + M_PI / 2);
  }
  CameraMount m;
  m.model.intrinsics = enclose::perception::Intrinsics::from_horizontal_fov(width, height, M_PI / 2);
  if (distorted) m.model.distortion = {-0.12, 0.02, 0.0012, -0.0008, 0.0};
  return camera_view(w, 0, m, pan_towards_target(w, 0));
}

void BM_Render(benchmark::State& state) {
  const Backend backend = static_cast<Backend>(state.range(0));
  const Antialiasing aa = static_cast<Antialiasing>(state.range(1));
  if (!backend_available(backend)) {
    state.SkipWithError("backend not available");
    return;
  }
  Renderer r({backend, aa});
  const Scene s = five_robot_scene(state.range(2) != 0);
  for (int i = 0; i < 10; ++i) r.render(s);  // compiles the shader variants, builds the warp
  const double cpu0 = process_cpu_ms();
  for (auto _ : state) benchmark::DoNotOptimize(r.render(s).data);
  // CPU time of the whole process (llvmpipe's rasterizer threads included): steadier
  // than wall time on a shared machine, and what two cores have to spend per frame.
  state.counters["cpu_ms_per_frame"] = (process_cpu_ms() - cpu0) / static_cast<double>(state.iterations());
  state.SetLabel(std::string(backend_name(backend)) + " " + antialiasing_name(aa) +
                 (state.range(2) ? " distorted" : ""));
}
BENCHMARK(BM_Render)
    ->ArgsProduct({{static_cast<int>(Backend::osmesa), static_cast<int>(Backend::egl)},
                   {static_cast<int>(Antialiasing::none), static_cast<int>(Antialiasing::analytic),
                    static_cast<int>(Antialiasing::msaa4)},
                   {0}})
    ->Args({static_cast<int>(Backend::osmesa), static_cast<int>(Antialiasing::analytic), 1})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(1.0)
    ->UseRealTime();

// A video tile: the same view drawn at its display size (320x240) on the calling thread,
// as the vision run's video draws its camera panels; against the full 640x480 frame
// (on the calling thread too) that it replaces.
void BM_RenderVideoTile(benchmark::State& state) {
  RendererOptions o;
  o.rasterizer_threads = 0;
  Renderer r(o);
  const int width = static_cast<int>(state.range(0));
  const Scene s = five_robot_scene(false, width, width * 3 / 4);
  for (int i = 0; i < 10; ++i) r.render(s);
  const double cpu0 = process_cpu_ms();
  for (auto _ : state) benchmark::DoNotOptimize(r.render(s).data);
  state.counters["cpu_ms_per_frame"] = (process_cpu_ms() - cpu0) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_RenderVideoTile)->Arg(320)->Arg(640)->Unit(benchmark::kMillisecond)->UseRealTime();

// Region frames as the vision loop draws them (two edge strips range(0) px wide, 300 rows,
// rasterized on the calling thread), on one thread or split between two threads with a
// renderer each: whether llvmpipe's contexts scale across the cores. Measured here they
// do not (1059 against 1106 images/s for 40 px strips): with rasterization on the calling
// thread, llvmpipe serializes every context of the process on its screen's one lock, so
// the vision loop renders on one thread and the second core perceives.
void BM_RenderRegions(benchmark::State& state) {
  const int strip = static_cast<int>(state.range(0));
  const int threads = static_cast<int>(state.range(1));
  RendererOptions o;
  o.rasterizer_threads = 0;
  std::vector<std::unique_ptr<Renderer>> renderers;
  for (int t = 0; t < threads; ++t) renderers.push_back(std::make_unique<Renderer>(o));
  const Scene s = five_robot_scene(false);
  const std::vector<cv::Rect> regions = {cv::Rect(250 - strip / 2, 90, strip, 300),
                                         cv::Rect(390 - strip / 2, 90, strip, 300)};
  for (auto& r : renderers)
    for (int i = 0; i < 10; ++i) r->render_gray(s, regions);
  const int per_iteration = 10;  // images per thread and iteration
  const double cpu0 = process_cpu_ms();
  for (auto _ : state) {
    auto draw = [&](Renderer& r) {
      for (int i = 0; i < per_iteration; ++i) benchmark::DoNotOptimize(r.render_gray(s, regions).data);
    };
    std::future<void> other;
    if (threads > 1) other = std::async(std::launch::async, [&] { draw(*renderers[1]); });
    draw(*renderers[0]);
    if (other.valid()) other.get();
  }
  const double images = static_cast<double>(state.iterations()) * per_iteration * threads;
  state.counters["images_per_s"] = benchmark::Counter(images, benchmark::Counter::kIsRate);
  state.counters["cpu_ms_per_image"] = (process_cpu_ms() - cpu0) / images;
}
BENCHMARK(BM_RenderRegions)
    ->ArgsProduct({{40, 120}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(1.0)
    ->UseRealTime();

void BM_Degrade(benchmark::State& state) {
  Renderer r;
  const cv::Mat img = r.render(five_robot_scene(false));
  Degradations d;
  d.gaussian_noise = 0.02;
  d.defocus_px = 1.0;
  std::uint64_t seed = 1;
  for (auto _ : state) benchmark::DoNotOptimize(degrade(img, d, seed++).data);
}
BENCHMARK(BM_Degrade)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
