// Replay speed: decode + perceive the shipped sample clip (640x480 MPEG-4, lens
// distortion, noise, motion blur), frames per second. Target: at least 500.
// ROS 2 bags: MCAP reading alone (MB/s of zstd-compressed chunks, uncompressed bytes), and
// replay end to end (both passes of BagFrameSource, decode, perceive) of a 640x480 bag
// with raw sensor_msgs/Image (bgr8, the clip's frames, written once per process with
// enclose's McapWriter) and of the shipped grey JPEG CompressedImage bag.
// Targets: 200 MB/s; 800 and 300 frames/s. ROS 1 bags (the clip as raw Images, written
// by ROS 1's rosbag, uncompressed and lz4 chunks): reading at least as fast as MCAP's, and
// replay end to end (BM_ReplayRos1Bag).
// Acquisition on real-footage-like input, through replay_footage and its perception
// threads (1 and 2): a real recording with no target (Debian opencv-doc's vtest.avi,
// 768x576 MPEG-4, pedestrians, decoded as replay reads it; target 150 frames/s of wall
// time), the same frames with the sample clip shrunk into their middle (a far, small
// target whose 8-12 px tags only the periodic full reads find), and the target entering
// mid-clip (the recording's frames, then the sample clip's). The last two are held in
// memory (decoding left out); and 1280x960 colour JPEG frames with no target (a folder
// replay reads: 2x2 mosaics of opencv-doc's photographs, panning; target 60 frames/s).
// Each runs with the acquisition's look schedule (PerceptionOptions::
// acquisition_first_look_every) at 1 (a first look on every frame, as before the coarse
// look) and at its default, so the two are compared in one run. frames_per_second is of
// wall time; cpu_ms_per_frame the process's CPU time (all threads) per frame.
#include <benchmark/benchmark.h>

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <ctime>
#include <filesystem>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "enclose/io/bag.hpp"
#include "enclose/io/calibration.hpp"
#include "enclose/io/frame_source.hpp"
#include "enclose/io/mcap.hpp"
#include "enclose/io/ros1_bag.hpp"
#include "enclose/perception/tags.hpp"
#include "enclose/sim/replay.hpp"

namespace {

using namespace enclose::perception;
using namespace enclose::io;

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

/// The whole clip (301 frames) as raw bgr8 Images with CameraInfo and TF, zstd chunks.
const std::string& raw_bag() {
  static const std::string path = [] {
    const std::string p =
        std::filesystem::temp_directory_path().string() + "/enclose_bench_raw_" + std::to_string(getpid()) + ".mcap";
    const CameraModel camera = load_calibration(kSample + "/camera.yaml");
    const Telemetry telemetry = load_telemetry(kSample + "/telemetry.csv");
    McapWriter bag(p);
    auto channel = [&](const char* topic, const char* type) {
      return bag.add_channel(topic, bag.add_schema(type, "ros2msg", ros2msg_definition(type)), "cdr");
    };
    const std::uint16_t image = channel("/camera/image_raw", "sensor_msgs/msg/Image");
    const std::uint16_t info = channel("/camera/camera_info", "sensor_msgs/msg/CameraInfo");
    const std::uint16_t tf = channel("/tf", "tf2_msgs/msg/TFMessage");
    cv::VideoCapture clip(kSample + "/clip.mp4", cv::CAP_FFMPEG);
    cv::Mat f;
    Eigen::Matrix3d optical;
    optical << 0, 0, 1, -1, 0, 0, 0, -1, 0;
    for (int k = 0; clip.read(f); ++k) {
      const std::int64_t ns = 1700000000LL * 1000000000LL + std::llround(k / 30.0 * 1e9);
      RosHeader h;
      h.stamp = {static_cast<std::int32_t>(ns / 1000000000), static_cast<std::uint32_t>(ns % 1000000000)};
      h.frame_id = "camera_optical";
      const TelemetrySample s = telemetry.at(k / 30.0);
      RosTransform t;
      t.header = h;
      t.header.frame_id = "odom";
      t.child_frame_id = "camera_optical";
      t.translation = Eigen::Vector3d(s.x, s.y, 0.35);
      t.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(s.heading + s.pan, Eigen::Vector3d::UnitZ()) * optical);
      auto put = [&](std::uint16_t c, const std::vector<std::uint8_t>& d) {
        bag.write(c, static_cast<std::uint64_t>(ns), d.data(), d.size());
      };
      put(tf, encode_tf_message({t}));
      if (k == 0) put(info, encode_camera_info(h, camera));
      put(image, encode_image(h, f));
    }
    bag.close();
    return p;
  }();
  return path;
}

void BM_McapReadZstd(benchmark::State& state) {
  const std::string& path = raw_bag();
  std::int64_t bytes = 0;
  for (auto _ : state) {
    McapReader reader(path);
    McapMessage m;
    while (reader.next(m)) bytes += static_cast<std::int64_t>(m.size);
  }
  state.counters["message_MB_per_second"] =
      benchmark::Counter(static_cast<double>(bytes) / 1e6, benchmark::Counter::kIsRate);
  state.counters["file_MB"] = static_cast<double>(std::filesystem::file_size(path)) / 1e6;
}
BENCHMARK(BM_McapReadZstd)->Unit(benchmark::kMillisecond)->MinTime(2.0)->UseRealTime();

/// The same clip as a ROS 1 bag of raw bgr8 Images and TF, written by ROS 1's own rosbag
/// (tests/bag_oracle/write_ros1_bag.py) in `compression` chunks, once per process; "" when
/// python3-rosbag is missing.
std::string ros1_bag(const std::string& compression) {
  const std::string dir =
      std::filesystem::temp_directory_path().string() + "/enclose_bench_ros1_" + std::to_string(getpid());
  std::filesystem::create_directories(dir);
  const std::string out = dir + "/" + compression + ".bag";
  if (std::filesystem::exists(out)) return out;
  const Telemetry telemetry = load_telemetry(kSample + "/telemetry.csv");
  const CameraModel camera = load_calibration(kSample + "/camera.yaml");
  cv::VideoCapture clip(kSample + "/clip.mp4", cv::CAP_FFMPEG);
  std::FILE* spec = std::fopen((dir + "/spec.json").c_str(), "w");
  std::fprintf(spec, "{\"out\": \"%s\", \"compression\": \"%s\", \"messages\": [", out.c_str(), compression.c_str());
  cv::Mat f;
  for (int k = 0; clip.read(f); ++k) {
    const std::int64_t ns = 1700000000LL * 1000000000LL + std::llround(k / 30.0 * 1e9);
    const TelemetrySample t = telemetry.at(k / 30.0);
    Eigen::Matrix3d optical;  // the optical frame (z forward, x right, y down) in the body's
    optical << 0, 0, 1, -1, 0, 0, 0, -1, 0;
    const Eigen::Quaterniond q(Eigen::AngleAxisd(t.heading + t.pan, Eigen::Vector3d::UnitZ()) * optical);
    const std::string image = dir + "/" + std::to_string(k) + ".bin";
    std::FILE* data = std::fopen(image.c_str(), "wb");
    std::fwrite(f.data, 1, f.total() * f.elemSize(), data);
    std::fclose(data);
    const long long sec = ns / 1000000000, nsec = ns % 1000000000;
    if (k == 0) {
      const Intrinsics& K = camera.intrinsics;
      const Distortion& D = camera.distortion;
      std::fprintf(spec,
                   "{\"topic\": \"/camera/camera_info\", \"type\": \"sensor_msgs/msg/CameraInfo\", \"log_time\": "
                   "\"%lld\", \"msg\": {\"header\": {\"stamp\": {\"sec\": %lld, \"nanosec\": %lld}, \"frame_id\": "
                   "\"camera_optical\"}, \"height\": %d, \"width\": %d, \"distortion_model\": \"plumb_bob\", "
                   "\"d\": [%.17g, %.17g, %.17g, %.17g, %.17g], \"k\": [%.17g, 0, %.17g, 0, %.17g, %.17g, 0, 0, 1], "
                   "\"r\": [1, 0, 0, 0, 1, 0, 0, 0, 1], \"p\": [%.17g, 0, %.17g, 0, 0, %.17g, %.17g, 0, 0, 0, 1, 0]}},",
                   static_cast<long long>(ns), sec, nsec, K.height, K.width, D.k1, D.k2, D.p1, D.p2, D.k3, K.fx, K.cx,
                   K.fy, K.cy, K.fx, K.cx, K.fy, K.cy);
    }
    std::fprintf(
        spec,
        "%s{\"topic\": \"/tf\", \"type\": \"tf2_msgs/msg/TFMessage\", \"log_time\": \"%lld\", \"msg\": "
        "{\"transforms\": [{\"header\": {\"stamp\": {\"sec\": %lld, \"nanosec\": %lld}, \"frame_id\": \"odom\"}, "
        "\"child_frame_id\": \"camera_optical\", \"transform\": {\"translation\": {\"x\": %.9g, \"y\": %.9g, "
        "\"z\": 0.35}, \"rotation\": {\"x\": %.17g, \"y\": %.17g, \"z\": %.17g, \"w\": %.17g}}}]}},",
        k ? "," : "", static_cast<long long>(ns), sec, nsec, t.x, t.y, q.x(), q.y(), q.z(), q.w());
    std::fprintf(spec,
                 "{\"topic\": \"/camera/image_raw\", \"type\": \"sensor_msgs/msg/Image\", \"log_time\": \"%lld\", "
                 "\"msg\": {\"header\": {\"stamp\": {\"sec\": %lld, \"nanosec\": %lld}, \"frame_id\": "
                 "\"camera_optical\"}, \"height\": %d, \"width\": %d, \"encoding\": \"bgr8\", \"is_bigendian\": 0, "
                 "\"step\": %d}, \"data_file\": \"%s\"}",
                 static_cast<long long>(ns), sec, nsec, f.rows, f.cols, f.cols * 3, image.c_str());
  }
  std::fprintf(spec, "]}\n");
  std::fclose(spec);
  const std::string write = "/usr/bin/python3 " + std::string(ENCLOSE_SOURCE_DIR) +
                            "/tests/bag_oracle/write_ros1_bag.py " + dir + "/spec.json";
  return std::system(write.c_str()) == 0 ? out : "";
}

/// ROS 1 bag reading alone, as BM_McapReadZstd reads MCAP: uncompressed and lz4 chunks.
void BM_Ros1Read(benchmark::State& state, const std::string& compression) {
  const std::string path = ros1_bag(compression);
  if (path.empty()) {
    state.SkipWithError("python3-rosbag is missing: tools/setup.sh installs it");
    return;
  }
  std::int64_t bytes = 0;
  for (auto _ : state) {
    Ros1BagReader reader(path);
    Ros1Message m;
    while (reader.next(m)) bytes += static_cast<std::int64_t>(m.size);
  }
  state.counters["message_MB_per_second"] =
      benchmark::Counter(static_cast<double>(bytes) / 1e6, benchmark::Counter::kIsRate);
  state.counters["file_MB"] = static_cast<double>(std::filesystem::file_size(path)) / 1e6;
}
BENCHMARK_CAPTURE(BM_Ros1Read, none, std::string("none"))->Unit(benchmark::kMillisecond)->MinTime(2.0)->UseRealTime();
BENCHMARK_CAPTURE(BM_Ros1Read, lz4, std::string("lz4"))->Unit(benchmark::kMillisecond)->MinTime(2.0)->UseRealTime();

/// Opening the bag (its summary, the read-ahead to the first image and CameraInfo),
/// reading, decoding and perceiving every frame, as `enclose replay` does; the one fixed
/// cost left out is TargetPerception's construction (libapriltag's tag36h11 decode table,
/// about 70 ms, once per replay whatever its length), timed apart as setup_ms.
void replay_bag(benchmark::State& state, const std::string& path) {
  std::int64_t frames = 0, valid = 0;
  double setup_s = 0;
  const CameraModel camera = *BagFrameSource(path, BagFootageOptions{}).camera_info();
  for (auto _ : state) {
    state.PauseTiming();
    const auto t0 = std::chrono::steady_clock::now();
    TargetPerception perceive(camera, TargetSpec{});
    setup_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    state.ResumeTiming();
    BagFootageOptions o;
    o.tf_world = "odom";
    BagFrameSource source(path, o);
    Frame frame;
    while (source.next(frame)) {
      valid += perceive.process(frame).valid;
      ++frames;
    }
  }
  state.counters["frames_per_second"] = benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
  state.counters["valid_fraction"] = static_cast<double>(valid) / static_cast<double>(frames);
  state.counters["setup_ms"] = 1e3 * setup_s / static_cast<double>(state.iterations());
}

void BM_ReplayBagRawImage(benchmark::State& state) { replay_bag(state, raw_bag()); }
BENCHMARK(BM_ReplayBagRawImage)->Unit(benchmark::kMillisecond)->MinTime(2.0)->UseRealTime();

void BM_ReplayBagJpeg(benchmark::State& state) { replay_bag(state, kSample + "/clip.mcap"); }
BENCHMARK(BM_ReplayBagJpeg)->Unit(benchmark::kMillisecond)->MinTime(2.0)->UseRealTime();

void BM_ReplayRos1Bag(benchmark::State& state) {
  const std::string path = ros1_bag("lz4");
  if (path.empty()) return state.SkipWithError("python3-rosbag is missing: tools/setup.sh installs it");
  replay_bag(state, path);
}
BENCHMARK(BM_ReplayRos1Bag)->Unit(benchmark::kMillisecond)->MinTime(2.0)->UseRealTime();

const std::string kVtest = "/usr/share/doc/opencv-doc/examples/data/vtest.avi";

double process_cpu_s() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

class Discard final : public enclose::sim::ReplaySink {
 public:
  void frame(const Frame&, const Measurement&, const enclose::sim::OpenLoopCommand*) override {}
};

/// Replays what `make_source` gives through replay_footage with state.range(0) threads and
/// a first look every state.range(1) frames.
template <typename MakeSource>
void replay_acquiring(benchmark::State& state, const CameraModel& camera, MakeSource make_source) {
  enclose::sim::ReplayOptions options;
  options.camera = camera;
  options.threads = static_cast<int>(state.range(0));
  options.perception.acquisition_first_look_every = static_cast<int>(state.range(1));
  std::int64_t frames = 0, valid = 0;
  double cpu = 0, acquisition_ms = 0;
  for (auto _ : state) {
    std::unique_ptr<FrameSource> source = make_source();
    Discard sink;
    const double c0 = process_cpu_s();
    const enclose::sim::ReplaySummary s = enclose::sim::replay_footage(*source, options, sink);
    cpu += process_cpu_s() - c0;
    frames += static_cast<std::int64_t>(s.frames);
    valid += static_cast<std::int64_t>(s.valid);
    acquisition_ms = s.frames_acquiring ? 1e3 * s.acquisition_s / static_cast<double>(s.frames_acquiring) : 0.0;
  }
  state.counters["frames_per_second"] = benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
  state.counters["cpu_ms_per_frame"] = 1e3 * cpu / static_cast<double>(frames);
  state.counters["acquisition_cpu_ms_per_frame"] = acquisition_ms;
  state.counters["valid_fraction"] = static_cast<double>(valid) / static_cast<double>(frames);
}

/// threads 1 and 2, each with a first look on every frame and on every default-th.
void schedules(benchmark::internal::Benchmark* b) {
  const int every = PerceptionOptions{}.acquisition_first_look_every;
  b->ArgNames({"threads", "first_look_every"});
  for (int threads : {1, 2})
    for (int e : {1, every}) b->Args({threads, e});
}

CameraModel vtest_camera() {
  CameraModel c;
  c.intrinsics = Intrinsics::from_horizontal_fov(768, 576, 1.0);
  return c;
}

void BM_ReplayNoTarget(benchmark::State& state) {
  if (!std::filesystem::exists(kVtest)) {
    state.SkipWithError((kVtest + " is missing: tools/setup.sh installs opencv-doc").c_str());
    return;
  }
  replay_acquiring(state, vtest_camera(), [] { return std::make_unique<VideoFileSource>(kVtest); });
}
BENCHMARK(BM_ReplayNoTarget)->Apply(schedules)->Unit(benchmark::kMillisecond)->MinTime(2.0)->UseRealTime();

/// A video's first `n` frames (all by default), decoded once, each with its own pixels.
std::vector<Frame> decoded(const std::string& video, std::size_t n = SIZE_MAX) {
  std::vector<Frame> out;
  VideoFileSource source(video);
  for (Frame f; out.size() < n && source.next(f);) {
    f.image = f.image.clone();
    out.push_back(f);
  }
  return out;
}

void BM_ReplayFarSmallTarget(benchmark::State& state) {
  if (!std::filesystem::exists(kVtest)) {
    state.SkipWithError((kVtest + " is missing: tools/setup.sh installs opencv-doc").c_str());
    return;
  }
  static const std::vector<Frame> frames = [] {
    std::vector<Frame> out = decoded(kVtest, 300);
    const std::vector<Frame> clip = decoded(kSample + "/clip.mp4");
    for (std::size_t i = 0; i < out.size(); ++i) {
      cv::Mat small;
      cv::resize(clip[i % clip.size()].image, small, cv::Size(), 0.3, 0.3, cv::INTER_AREA);
      small.copyTo(out[i].image(cv::Rect((768 - small.cols) / 2, (576 - small.rows) / 2, small.cols, small.rows)));
    }
    return out;
  }();
  replay_acquiring(state, vtest_camera(), [] { return std::make_unique<FramesInMemory>(frames); });
}
BENCHMARK(BM_ReplayFarSmallTarget)->Apply(schedules)->Unit(benchmark::kMillisecond)->MinTime(2.0)->UseRealTime();

void BM_ReplayTargetEntering(benchmark::State& state) {
  if (!std::filesystem::exists(kVtest)) {
    state.SkipWithError((kVtest + " is missing: tools/setup.sh installs opencv-doc").c_str());
    return;
  }
  static const std::vector<Frame> frames = [] {
    std::vector<Frame> out;
    const std::vector<Frame> clip = decoded(kSample + "/clip.mp4");
    for (Frame f : decoded(kVtest, 150)) {
      f.image = f.image(cv::Rect(64, 48, 640, 480)).clone();
      out.push_back(f);
    }
    for (const Frame& f : clip) out.push_back(f);
    for (std::size_t i = 0; i < out.size(); ++i) out[i].time = static_cast<double>(i) / 30.0;
    return out;
  }();
  replay_acquiring(state, load_calibration(kSample + "/camera.yaml"),
                   [] { return std::make_unique<FramesInMemory>(frames); });
}
BENCHMARK(BM_ReplayTargetEntering)->Apply(schedules)->Unit(benchmark::kMillisecond)->MinTime(2.0)->UseRealTime();

std::string jpeg_folder() {
  return std::filesystem::temp_directory_path().string() + "/enclose_bench_jpeg_" + std::to_string(getpid());
}

/// 150 colour JPEG frames of 1280x960 (quality 90), written once per process: each a 2x2
/// mosaic of opencv-doc's photographs at 640x480, four new ones every 10 frames, panning
/// 3 px a frame. "" when the photographs are missing.
std::string no_target_jpegs() {
  static const std::string dir = [] {
    const std::filesystem::path photos = "/usr/share/doc/opencv-doc/examples/data";
    std::vector<cv::Mat> tiles;
    if (std::filesystem::is_directory(photos)) {
      std::vector<std::filesystem::path> files;
      for (const auto& e : std::filesystem::directory_iterator(photos))
        if (e.path().extension() == ".jpg") files.push_back(e.path());
      std::sort(files.begin(), files.end());
      for (const auto& f : files) {
        cv::Mat im = cv::imread(f.string(), cv::IMREAD_COLOR);
        if (im.cols < 256 || im.rows < 256) continue;
        cv::resize(im, im, cv::Size(700, 540), 0, 0, cv::INTER_AREA);
        tiles.push_back(im);
      }
    }
    if (tiles.size() < 4) return std::string();
    const std::string out = jpeg_folder();
    std::filesystem::create_directories(out);
    for (int i = 0; i < 150; ++i) {
      cv::Mat frame(960, 1280, CV_8UC3);
      const int shift = 3 * (i % 10);
      for (int k = 0; k < 4; ++k)
        tiles[(4 * (i / 10) + k) % tiles.size()](cv::Rect(shift, shift, 640, 480))
            .copyTo(frame(cv::Rect(640 * (k % 2), 480 * (k / 2), 640, 480)));
      char name[32];
      std::snprintf(name, sizeof name, "/%06d.jpg", i);
      cv::imwrite(out + name, frame, {cv::IMWRITE_JPEG_QUALITY, 90});
    }
    return out;
  }();
  return dir;
}

void BM_ReplayNoTargetJpeg1280(benchmark::State& state) {
  const std::string dir = no_target_jpegs();
  if (dir.empty()) return state.SkipWithError("opencv-doc's photographs are missing: tools/setup.sh installs them");
  CameraModel camera;
  camera.intrinsics = Intrinsics::from_horizontal_fov(1280, 960, 1.0);
  replay_acquiring(state, camera, [&] { return std::make_unique<ImageFolderSource>(dir, 30.0); });
}
BENCHMARK(BM_ReplayNoTargetJpeg1280)->Apply(schedules)->Unit(benchmark::kMillisecond)->MinTime(2.0)->UseRealTime();
}  // namespace

int main(int argc, char** argv) {
  enclose::perception::keep_detector_memory();  // as the enclose CLI
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  std::error_code ec;
  std::filesystem::remove_all(jpeg_folder(), ec);
  std::filesystem::remove(
      std::filesystem::temp_directory_path().string() + "/enclose_bench_raw_" + std::to_string(getpid()) + ".mcap", ec);
  return 0;
}
