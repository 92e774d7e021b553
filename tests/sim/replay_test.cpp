// enclose replay on the shipped sample clip (lens distortion, noise, motion blur,
// MPEG-4 compression), end to end through the CLI: phi and beta against the clip's
// ground truth, the open-loop controller, and bad footage, calibration and telemetry.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "cli_runner.hpp"
#include "source_paths.hpp"

namespace fs = std::filesystem;

namespace {

using enclose::testing::kFootageSample;

using Cli = enclose::testing::CliResult;
Cli cli(const std::string& args) { return enclose::testing::run_cli(args); }

using enclose::testing::read_csv;

fs::path temp_dir(const std::string& name) {
  fs::path d = fs::temp_directory_path() / ("enclose_" + name + "_" + std::to_string(getpid()));
  fs::remove_all(d);
  return d;
}

std::string base_args() {
  return (kFootageSample / "clip.mp4").string() + " --calib " + (kFootageSample / "camera.yaml").string() +
         " --telemetry " + (kFootageSample / "telemetry.csv").string();
}

}  // namespace

TEST(Replay, SampleClipMeasuresTheTruth) {
  const fs::path out = temp_dir("replay");
  const Cli r = cli("replay " + base_args() + " --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto m = read_csv(out / "measurements.csv");
  const auto truth = read_csv(kFootageSample / "truth.csv");
  ASSERT_EQ(m.size(), truth.size());
  ASSERT_EQ(m[0][0], "time");
  ASSERT_EQ(m[0][3], "valid");
  double sum_phi = 0, sum_beta = 0;
  int valid = 0;
  for (std::size_t k = 1; k < m.size(); ++k) {
    ASSERT_NEAR(std::stod(m[k][0]), std::stod(truth[k][0]), 1e-6);
    if (m[k][3] != "1") continue;
    ++valid;
    const double ep = std::remainder(std::stod(m[k][1]) - std::stod(truth[k][1]), 2 * M_PI);
    const double eb = std::stod(m[k][2]) - std::stod(truth[k][2]);
    sum_phi += ep * ep;
    sum_beta += eb * eb;
  }
  EXPECT_GE(valid, static_cast<int>(0.95 * (m.size() - 1)));
  // Measured: phi 2.01e-4 rad RMS, beta 2.22e-4 rad, on every frame.
  EXPECT_LT(std::sqrt(sum_phi / valid), 4.0e-4);
  EXPECT_LT(std::sqrt(sum_beta / valid), 4.4e-4);
  std::ifstream js(out / "summary.json");
  const nlohmann::json s = nlohmann::json::parse(js);
  EXPECT_EQ(s["frames"], 301);
  EXPECT_GT(s["jitter_phi_rad"].get<double>(), 0.0);
  EXPECT_TRUE(fs::file_size(out / "annotated.mp4") > 10000);
  fs::remove_all(out);
}

TEST(Replay, OpenLoopControllerCommandsFromTheMeasurements) {
  const fs::path out = temp_dir("replay_ctl");
  const Cli r = cli("replay " + base_args() + " --no-video --out " + out.string() + " --controller " +
                    (fs::path(ENCLOSE_SOURCE_DIR) / "datasets/footage/sample_clip.yaml").string() + " --robot 1");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto c = read_csv(out / "commands.csv");
  ASSERT_EQ(c.size(), 302u);
  ASSERT_EQ(c[0][2], "v");
  int ok = 0;
  for (std::size_t k = 1; k < c.size(); ++k) {
    if (c[k][1] != "1") continue;
    ++ok;
    EXPECT_TRUE(std::isfinite(std::stod(c[k][2])) && std::isfinite(std::stod(c[k][3])));
  }
  EXPECT_GE(ok, 290);
  fs::remove_all(out);
}

TEST(Replay, ItsFolderHoldsItsConfigWhichRunsTheSameReplayAgainFromAnywhere) {
  const fs::path d = temp_dir("replay_config");
  fs::create_directories(d / "copy");
  const std::string controller =
      " --controller " + (fs::path(ENCLOSE_SOURCE_DIR) / "datasets/footage/sample_clip.yaml").string() + " --robot 1";
  Cli r = cli("replay " + base_args() + " --transfer srgb --target-tags 0,1,2,3,4,5 --no-video --no-plots --out " +
              (d / "flags").string() + controller);
  ASSERT_EQ(r.code, 0) << r.err;
  // Moved elsewhere (its paths are absolute), the file reruns the replay it came from.
  fs::copy_file(d / "flags" / "replay.yaml", d / "copy" / "replay.yaml");
  r = cli("replay --config " + (d / "copy" / "replay.yaml").string() + " --no-video --no-plots --out " +
          (d / "again").string());
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* f : {"measurements.csv", "commands.csv", "replay.yaml"}) {
    std::ifstream a(d / "flags" / f), b(d / "again" / f);
    std::stringstream sa, sb;
    sa << a.rdbuf();
    sb << b.rdbuf();
    EXPECT_FALSE(sa.str().empty()) << f;
    EXPECT_EQ(sa.str(), sb.str()) << f;
  }
  // What the file says is refused beside it, not merged; a file's bad value names the key.
  r = cli("replay --config " + (d / "copy" / "replay.yaml").string() + " --edge-method model --out " +
          (d / "x").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "enclose: error: --edge-method excludes --config (see --help)\n");
  std::ofstream(d / "bad.yaml") << "footage: {path: clip.mp4}\nperception: {edge_method: sobel}\n";
  r = cli("replay --config " + (d / "bad.yaml").string() + " --out " + (d / "x").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "enclose: error: " + (d / "bad.yaml").string() +
                       ": perception.edge_method = 'sobel': must be canny, gradient, area or model\n");
  r = cli("replay --out " + (d / "x").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("footage: required"), std::string::npos) << r.err;
  fs::remove_all(d);
}

TEST(Replay, BadInputsGetOneLineErrors) {
  const fs::path d = temp_dir("replay_bad");
  fs::create_directories(d);
  const fs::path out = d / "out";
  // A calibration for another image size.
  std::ifstream cam_in(kFootageSample / "camera.yaml");
  std::stringstream cam;
  cam << cam_in.rdbuf();
  std::string small = cam.str();
  small.replace(small.find("image_width: 640"), 16, "image_width: 800");
  std::ofstream(d / "small.yaml") << small;
  Cli r = cli("replay " + (kFootageSample / "clip.mp4").string() + " --calib " + (d / "small.yaml").string() +
              " --out " + out.string());
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "enclose: error: " + (d / "small.yaml").string() +
                       ": image size 800x480 differs from the footage's 640x480 (" +
                       (kFootageSample / "clip.mp4").string() + ")\n");
  // A controller without the robot whose law it runs (robot numbers are 1-based).
  r = cli("replay " + base_args() + " --no-video --out " + out.string() + " --controller " +
          std::string(ENCLOSE_SOURCE_DIR) + "/datasets/scenarios/paper_gazebo_vision.yaml");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find(": needs --robot I, the robot (1-based) whose law runs on the footage"), std::string::npos)
      << r.err;
  // Telemetry without a heading column, and with time running backwards.
  std::ofstream(d / "tel1.csv") << "time,pan\n0,0\n";
  r = cli("replay " + (kFootageSample / "clip.mp4").string() + " --calib " + (kFootageSample / "camera.yaml").string() +
          " --telemetry " + (d / "tel1.csv").string() + " --out " + out.string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("tel1.csv:1: heading: missing column"), std::string::npos) << r.err;
  std::ofstream(d / "tel2.csv") << "time,pan,heading\n0,0,0\n0.2,0,0\n0.1,0,0\n";
  r = cli("replay " + (kFootageSample / "clip.mp4").string() + " --calib " + (kFootageSample / "camera.yaml").string() +
          " --telemetry " + (d / "tel2.csv").string() + " --out " + out.string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("tel2.csv:4: time: time = 0.1 after 0.2: must increase"), std::string::npos) << r.err;
  // Unreadable and empty videos.
  std::ofstream(d / "text.mp4") << "not a video";
  r = cli("replay " + (d / "text.mp4").string() + " --calib " + (kFootageSample / "camera.yaml").string() + " --out " +
          out.string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("text.mp4: cannot open as a video"), std::string::npos) << r.err;
  std::ofstream(d / "empty.mp4").close();
  r = cli("replay " + (d / "empty.mp4").string() + " --calib " + (kFootageSample / "camera.yaml").string() + " --out " +
          out.string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("empty.mp4: video file is empty"), std::string::npos) << r.err;
  // An image folder with mixed sizes.
  fs::create_directories(d / "imgs");
  cv::imwrite((d / "imgs/a.png").string(), cv::Mat(480, 640, CV_8UC1, cv::Scalar(0)));
  cv::imwrite((d / "imgs/b.png").string(), cv::Mat(240, 320, CV_8UC1, cv::Scalar(0)));
  r = cli("replay " + (d / "imgs").string() + " --fps 30 --calib " + (kFootageSample / "camera.yaml").string() +
          " --no-video --out " + out.string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("b.png: size = 320x240: differs from the first image's 640x480"), std::string::npos) << r.err;
  // What was measured before the bad image is on disk, readable.
  EXPECT_EQ(read_csv(out / "measurements.csv").size(), 2u);
  fs::remove_all(d);
}
