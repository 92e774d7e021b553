// sim::open_replay_input and sim::open_loop_controller, the library's side of `enclose
// replay`: a program replays footage without the CLI, with the camera chosen and checked
// as the CLI chooses it (the bag's CameraInfo where no calibration is given) and the same
// one-line refusals. (A calibration of another image size: Replay.BadInputsGetOneLineErrors,
// through the CLI, which calls the same function.)
#include <gtest/gtest.h>

#include <filesystem>
#include <stdexcept>
#include <string>

#include "enclose/io/calibration.hpp"
#include "enclose/sim/replay.hpp"
#include "enclose/sim/replay_input.hpp"
#include "source_paths.hpp"

namespace fs = std::filesystem;
using namespace enclose;

namespace {

using enclose::testing::kFootageSample;

class CountValid final : public sim::ReplaySink {
 public:
  void frame(const perception::Frame&, const perception::Measurement& m, const sim::OpenLoopCommand* c) override {
    ++frames;
    valid += m.valid;
    commands += c != nullptr;
  }
  std::size_t frames = 0, valid = 0, commands = 0;
};

/// The message `f` throws as `E`, or "" where it throws nothing of that type.
template <typename E, typename F>
std::string thrown(F f) {
  try {
    f();
  } catch (const E& e) { return e.what(); }
  return "";
}

}  // namespace

TEST(ReplayInput, ABagWithoutACalibrationIsReadWithItsCameraInfo) {
  sim::ReplayInput input;
  input.footage = (kFootageSample / "clip.mcap").string();
  const sim::OpenedFootage in = sim::open_replay_input(input);
  ASSERT_NE(in.bag, nullptr);
  EXPECT_EQ(in.calibration_name, input.footage + " /camera/camera_info");
  EXPECT_EQ(in.camera_source.value("camera_info_topic", ""), "/camera/camera_info");
  const perception::CameraModel file = io::load_calibration((kFootageSample / "camera.yaml").string());
  EXPECT_EQ(in.camera.intrinsics.width, file.intrinsics.width);
  EXPECT_NEAR(in.camera.intrinsics.fx, file.intrinsics.fx, 1e-9);
  EXPECT_NEAR(in.camera.intrinsics.cx, file.intrinsics.cx, 1e-9);
}

TEST(ReplayInput, TheSampleClipReplaysThroughTheLibraryAsTheCliReplaysIt) {
  sim::ReplayInput input;
  input.footage = (kFootageSample / "clip.mp4").string();
  input.calib = (kFootageSample / "camera.yaml").string();
  input.telemetry = (kFootageSample / "telemetry.csv").string();
  sim::OpenedFootage in = sim::open_replay_input(input);
  EXPECT_EQ(in.bag, nullptr);
  EXPECT_EQ(in.camera_source.value("file", ""), input.calib);
  sim::ReplayOptions options;
  options.camera = in.camera;
  options.controller = sim::open_loop_controller(
      std::string(ENCLOSE_SOURCE_DIR) + "/datasets/scenarios/paper_gazebo_vision.yaml", 1, "");
  ASSERT_TRUE(options.controller);
  CountValid sink;
  const sim::ReplaySummary s = sim::replay_footage(*in.source, options, sink);
  EXPECT_EQ(sink.frames, 301u);
  EXPECT_EQ(s.frames_with_pose, 301u);  // the telemetry's camera pose on every frame
  EXPECT_EQ(sink.commands, 301u);
  EXPECT_GT(sink.valid, 290u);  // Replay.SampleClipMeasuresTheTruth checks what they measure
}

TEST(ReplayInput, OptionsThatDoNotGoTogetherAreRefusedByTheirFlags) {
  const std::string clip = (kFootageSample / "clip.mp4").string();
  sim::ReplayInput video;
  video.footage = clip;
  EXPECT_EQ(thrown<std::invalid_argument>([&] { sim::open_replay_input(video); }),
            "--calib is required (the footage is not a bag)");
  video.calib = (kFootageSample / "camera.yaml").string();
  video.bag.image_topic = "/camera/image_raw";
  EXPECT_EQ(thrown<std::invalid_argument>([&] { sim::open_replay_input(video); }),
            "--image-topic: goes with a bag, not " + clip);
  video.bag = {};
  video.bag.tf_world = "none";
  EXPECT_EQ(thrown<std::invalid_argument>([&] { sim::open_replay_input(video); }),
            "--tf-frames: goes with a bag, not " + clip);
  sim::ReplayInput camchain;
  camchain.footage = clip;
  camchain.calib_camera = "cam1";
  EXPECT_EQ(thrown<std::invalid_argument>([&] { sim::open_replay_input(camchain); }),
            "--calib-camera 'cam1': goes with --calib");
  EXPECT_EQ(thrown<std::runtime_error>([&] { sim::open_loop_controller("", 2, ""); }),
            "--robot and --neighbour go with --controller");
  EXPECT_EQ(thrown<std::runtime_error>([&] { sim::open_loop_controller("law.yaml", 0, ""); }),
            "--controller law.yaml: needs --robot I, the robot (1-based) whose law runs on the footage");
}
