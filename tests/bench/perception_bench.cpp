// Perception cost at 640x480 (90 deg hfov): a tracked sequence (the camera circles
// the target at 3-5 m with its pan on the target, other robots in view; tags run on
// the target's region every 10 frames), per edge method, target identification
// included; and one full-frame tag detection. The frames are rendered once, before
// timing.
#include <benchmark/benchmark.h>

#include <cmath>

#include "enclose/perception/target.hpp"
#include "enclose/render/renderer.hpp"
#include "enclose/render/world.hpp"
#include <opencv2/imgproc.hpp>

namespace {

using namespace enclose;

struct Sequence {
  perception::CameraModel camera;
  std::vector<perception::Frame> frames;
};

/// `coated`: the target wears a clear coat (gloss 1), and perception is told so.
Sequence render_sequence(bool coated) {
  Sequence s;
  render::CameraMount mount;
  mount.model.intrinsics = perception::Intrinsics::from_horizontal_fov(640, 480, M_PI / 2);
  s.camera = mount.model;
  render::Renderer renderer;
  const int n = 90;  // 3 s at 30 Hz
  for (int k = 0; k < n; ++k) {
    render::World w;
    w.target.gloss = coated ? 1.0 : 0.0;
    const double t = k / 30.0;
    for (int i = 0; i < 5; ++i) {
      const double a = 2 * M_PI * i / 5 + 0.15 * t, r = 4.0 + 0.8 * std::sin(0.7 * t + i);
      w.robot_poses.emplace_back(r * std::cos(a), r * std::sin(a), a + M_PI / 2);
    }
    const double pan = render::pan_towards_target(w, 0) + 0.1 * std::sin(2 * t);
    cv::Mat gray;
    cv::cvtColor(renderer.render(render::camera_view(w, 0, mount, pan)), gray, cv::COLOR_BGR2GRAY);
    perception::Frame f;
    f.image = gray;
    f.time = t;
    f.pose.yaw = w.robot_poses[0].z() + pan;
    f.pose.tilt = 0.0;
    f.pose.known = true;
    s.frames.push_back(f);
  }
  return s;
}

const Sequence& sequence(bool coated = false) {
  static const Sequence matte = render_sequence(false);
  if (!coated) return matte;
  static const Sequence glossy = render_sequence(true);
  return glossy;
}

/// Frames of `seq` in turn through one perception, restarting from tags at each pass.
void track(benchmark::State& state, const Sequence& seq, const perception::TargetSpec& target,
           const perception::PerceptionOptions& options) {
  perception::TargetPerception perceive(seq.camera, target, options);
  std::size_t k = 0, valid = 0, total = 0;
  for (auto _ : state) {
    valid += perceive.process(seq.frames[k]).valid;
    ++total;
    if (++k == seq.frames.size()) {
      k = 0;
      perceive.reset();  // each pass starts by acquiring from tags
    }
  }
  state.counters["valid_fraction"] = static_cast<double>(valid) / total;
}

void BM_TrackedSequence(benchmark::State& state) {
  perception::PerceptionOptions options;
  options.edges.method = static_cast<perception::EdgeMethod>(state.range(0));
  track(state, sequence(), perception::TargetSpec{}, options);
  state.SetLabel(perception::to_string(options.edges.method));
}
BENCHMARK(BM_TrackedSequence)
    ->Arg(static_cast<int>(perception::EdgeMethod::canny))
    ->Arg(static_cast<int>(perception::EdgeMethod::gradient))
    ->Arg(static_cast<int>(perception::EdgeMethod::area))
    ->Arg(static_cast<int>(perception::EdgeMethod::model))
    ->Unit(benchmark::kMicrosecond)
    ->MinTime(1.0);

/// The same sequence with a coated target, perception using the coat's model
/// (CoatedRim): its cost against BM_TrackedSequence/area's in the same run.
void BM_TrackedSequenceCoatedTarget(benchmark::State& state) {
  perception::TargetSpec target;
  target.rim_reflectance = 1.0;
  track(state, sequence(true), target, perception::PerceptionOptions{});
}
BENCHMARK(BM_TrackedSequenceCoatedTarget)->Unit(benchmark::kMicrosecond)->MinTime(1.0);

void BM_FullFrameTagDetection(benchmark::State& state) {
  const Sequence& seq = sequence();
  perception::TagDetectorOptions options;
  options.quad_decimate = static_cast<float>(state.range(0));
  const perception::TagDetector detector(options);
  std::size_t k = 0, tags = 0, total = 0;
  for (auto _ : state) {
    tags += detector.detect(seq.frames[k].image).size();
    ++total;
    k = (k + 1) % seq.frames.size();
  }
  state.counters["tags_per_frame"] = static_cast<double>(tags) / total;
  state.SetLabel("quad_decimate " + std::to_string(state.range(0)));
}
BENCHMARK(BM_FullFrameTagDetection)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->MinTime(1.0);

/// One view of the target `distance` away, with the camera's height known.
perception::Frame single_view(double distance, perception::CameraModel* camera) {
  render::CameraMount mount;
  mount.model.intrinsics = perception::Intrinsics::from_horizontal_fov(640, 480, M_PI / 2);
  *camera = mount.model;
  render::World w;
  w.robot_poses.emplace_back(distance, 0.0, M_PI);
  w.robot_poses.emplace_back(0.4 * distance, 0.35 * distance, 0.3);  // a look-alike robot in view
  const double pan = render::pan_towards_target(w, 0) + 0.15;
  render::Renderer renderer;
  cv::Mat gray;
  cv::cvtColor(renderer.render(render::camera_view(w, 0, mount, pan)), gray, cv::COLOR_BGR2GRAY);
  perception::Frame f;
  f.image = gray;
  f.pose = perception::CameraPose::of(M_PI, pan, 0.0, mount.height);
  return f;
}

/// Acquisition on the whole frame, from nothing: at 5 m by the tags, at 20 m (tags not
/// readable) by the silhouette search, after the tag detector found none.
void BM_FullFrameAcquisition(benchmark::State& state) {
  perception::CameraModel camera;
  const perception::Frame frame = single_view(static_cast<double>(state.range(0)), &camera);
  perception::TargetPerception perceive(camera, perception::TargetSpec{});
  std::size_t valid = 0, silhouette = 0, total = 0;
  for (auto _ : state) {
    perceive.reset();
    const perception::Measurement m = perceive.process(frame);
    valid += m.valid;
    silhouette += m.from_silhouette;
    ++total;
  }
  state.counters["valid_fraction"] = static_cast<double>(valid) / total;
  state.counters["from_silhouette"] = static_cast<double>(silhouette) / total;
  state.SetLabel(std::to_string(state.range(0)) + " m");
}
BENCHMARK(BM_FullFrameAcquisition)->Arg(5)->Arg(20)->Unit(benchmark::kMillisecond)->MinTime(1.0);

/// The tag detector alone on BM_FullFrameAcquisition's frames: what of acquisition's
/// cost is the detector's, and what the rest (poses, silhouette, edges).
void BM_FullFrameAcquisitionTagsOnly(benchmark::State& state) {
  perception::CameraModel camera;
  const perception::Frame frame = single_view(static_cast<double>(state.range(0)), &camera);
  const perception::TagDetector detector;
  std::size_t tags = 0, total = 0;
  for (auto _ : state) {
    tags += detector.detect(frame.image).size();
    ++total;
  }
  state.counters["tags_per_frame"] = static_cast<double>(tags) / total;
  state.SetLabel(std::to_string(state.range(0)) + " m");
}
BENCHMARK(BM_FullFrameAcquisitionTagsOnly)->Arg(5)->Arg(20)->Unit(benchmark::kMillisecond)->MinTime(1.0);

}  // namespace

BENCHMARK_MAIN();
