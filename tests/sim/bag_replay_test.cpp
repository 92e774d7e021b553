// ROS 2 bags written by independent implementations (tests/bag_oracle: @mcap/core for
// MCAP, @foxglove/rosmsg2-serialization for CDR, the sqlite3 CLI for .db3), replayed
// through the real CLI: the same frames, poses and calibration as the shipped sample clip
// must give the same measurements as that clip does; bad bags give one-line errors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "cli_runner.hpp"
#include "enclose/io/calibration.hpp"
#include "enclose/io/telemetry.hpp"
#include "source_paths.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

using enclose::testing::kFootageSample;
using enclose::testing::kSourceDir;
constexpr int kFrames = 40;
constexpr std::int64_t kEpochNs = 1700000000LL * 1000000000LL;

bool have_node() { return std::system("command -v node >/dev/null 2>&1") == 0; }

#define SKIP_WITHOUT_NODE()                                                                             \
  do {                                                                                                  \
    if (!have_node()) GTEST_SKIP() << "Node.js is missing: the bag oracles (tests/bag_oracle) need it"; \
    ASSERT_TRUE(fs::exists(kSourceDir + "/tests/bag_oracle/node_modules/@mcap/core"))                   \
        << "run `npm ci` in tests/bag_oracle (tools/setup.sh does)";                                    \
  } while (0)

json stamp(std::int64_t ns) {
  return {{"sec", static_cast<std::int64_t>(ns / 1000000000)}, {"nanosec", static_cast<std::int64_t>(ns % 1000000000)}};
}
json header(std::int64_t ns, const std::string& frame) { return {{"stamp", stamp(ns)}, {"frame_id", frame}}; }
json quaternion(const Eigen::Quaterniond& q) { return {{"x", q.x()}, {"y", q.y()}, {"z", q.z()}, {"w", q.w()}}; }
json vec3(double x, double y, double z) { return {{"x", x}, {"y", y}, {"z", z}}; }

struct Sample {
  std::vector<cv::Mat> frames;
  enclose::io::Telemetry telemetry;
  enclose::perception::CameraModel camera;
};

Sample load_sample(int frames) {
  Sample out;
  cv::VideoCapture clip((kFootageSample / "clip.mp4").string(), cv::CAP_FFMPEG);
  cv::Mat f;
  while (static_cast<int>(out.frames.size()) < frames && clip.read(f)) out.frames.push_back(f.clone());
  out.telemetry = enclose::io::load_telemetry((kFootageSample / "telemetry.csv").string());
  out.camera = enclose::io::load_calibration((kFootageSample / "camera.yaml").string());
  return out;
}

const Sample& sample() {
  static const Sample s = load_sample(kFrames);
  return s;
}

enum class Images { bgr8, mono8, png, jpeg };

struct BagSpec {
  Images images = Images::bgr8;
  std::string compression = "zstd";
  bool chunked = true, summary = true;
  bool camera_info = true;
  int info_width = 0;       ///< 0: the camera's
  std::string encoding;     ///< overrides the raw images' encoding
  int swap_stamps_at = -1;  ///< frames k and k+1 swap their stamps
  int jpeg_quality = 95;
  bool grey = false;  ///< compressed images of the grey frame
  // ROS 1 bags (write_ros1_bag.py): compression "none", "bz2" or "lz4", and
  std::string tf_type;              ///< "tf/tfMessage": TF under the older package's name
  double cut_at = -1;               ///< the closed bag cut at this fraction of its bytes
  bool unindexed = false;           ///< left as a recorder killed before close() leaves it
  std::string no_definition_topic;  ///< this topic's connection header without its definition
  int late_topic_at = -1;           ///< from this frame on, an Odometry on /late as well
  bool json_topic = false;          ///< MCAP: a /diagnostics channel of message encoding json, each frame
};

std::int64_t frame_ns(int k) { return kEpochNs + std::llround(k / 30.0 * 1e9); }

/// The sample's first frames as a bag spec for write_bag.js: images, CameraInfo, TF
/// (odom -> base_link -> camera_optical) and Odometry, all from the clip and its telemetry.
json messages(const fs::path& dir, const BagSpec& spec, const Sample& s = sample()) {
  json out = json::array();
  const enclose::perception::Intrinsics& K = s.camera.intrinsics;
  const enclose::perception::Distortion& D = s.camera.distortion;
  // The optical frame (z forward, x right, y down) in a body frame (x forward, z up).
  Eigen::Matrix3d optical;
  optical.col(0) = -Eigen::Vector3d::UnitY();
  optical.col(1) = -Eigen::Vector3d::UnitZ();
  optical.col(2) = Eigen::Vector3d::UnitX();
  for (int k = 0; k < static_cast<int>(s.frames.size()); ++k) {
    std::int64_t ns = frame_ns(k);
    if (spec.swap_stamps_at >= 0 && (k == spec.swap_stamps_at || k == spec.swap_stamps_at + 1))
      ns = frame_ns(k == spec.swap_stamps_at ? k + 1 : k - 1);
    const enclose::io::TelemetrySample t = s.telemetry.at(k / 30.0);
    const Eigen::Quaterniond heading(Eigen::AngleAxisd(t.heading, Eigen::Vector3d::UnitZ()));
    const Eigen::Quaterniond camera(Eigen::AngleAxisd(t.pan, Eigen::Vector3d::UnitZ()).toRotationMatrix() * optical);
    const std::string log = std::to_string(frame_ns(k));
    out.push_back({{"topic", "/tf"},
                   {"type", "tf2_msgs/msg/TFMessage"},
                   {"log_time", log},
                   {"msg",
                    {{"transforms",
                      {{{"header", header(ns, "odom")},
                        {"child_frame_id", "base_link"},
                        {"transform", {{"translation", vec3(t.x, t.y, 0)}, {"rotation", quaternion(heading)}}}},
                       {{"header", header(ns, "base_link")},
                        {"child_frame_id", "camera_optical"},
                        {"transform", {{"translation", vec3(0.1, 0, 0.35)}, {"rotation", quaternion(camera)}}}}}}}}});
    out.push_back({{"topic", "/odom"},
                   {"type", "nav_msgs/msg/Odometry"},
                   {"log_time", log},
                   {"msg",
                    {{"header", header(ns, "odom")},
                     {"child_frame_id", "base_link"},
                     {"pose",
                      {{"pose", {{"position", vec3(t.x, t.y, 0)}, {"orientation", quaternion(heading)}}},
                       {"covariance", std::vector<double>(36, 0.0)}}},
                     {"twist",
                      {{"twist", {{"linear", vec3(0, 0, 0)}, {"angular", vec3(0, 0, 0)}}},
                       {"covariance", std::vector<double>(36, 0.0)}}}}}});
    if (spec.camera_info && k == 0) {
      const int width = spec.info_width ? spec.info_width : K.width;
      out.push_back(
          {{"topic", "/camera/camera_info"},
           {"type", "sensor_msgs/msg/CameraInfo"},
           {"log_time", log},
           {"msg",
            {{"header", header(ns, "camera_optical")},
             {"height", K.height},
             {"width", width},
             {"distortion_model", "plumb_bob"},
             {"d", {D.k1, D.k2, D.p1, D.p2, D.k3}},
             {"k", {K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1}},
             {"r", {1, 0, 0, 0, 1, 0, 0, 0, 1}},
             {"p", {K.fx, 0, K.cx, 0, 0, K.fy, K.cy, 0, 0, 0, 1, 0}},
             {"binning_x", 0},
             {"binning_y", 0},
             {"roi", {{"x_offset", 0}, {"y_offset", 0}, {"height", 0}, {"width", 0}, {"do_rectify", false}}}}}});
    }
    if (spec.json_topic)
      out.push_back({{"topic", "/diagnostics"},
                     {"type", "example.Status"},
                     {"log_time", log},
                     {"encoding", "json"},
                     {"schema_encoding", "jsonschema"},
                     {"schema_text", R"({"type": "object"})"},
                     {"text", "{\"frame\": " + std::to_string(k) + "}"}});
    if (spec.late_topic_at >= 0 && k >= spec.late_topic_at) {
      json late = out[out.size() - (spec.camera_info && k == 0 ? 2 : 1)];  // this frame's odometry
      late["topic"] = "/late";
      out.push_back(late);
    }
    const cv::Mat& f = s.frames[k];
    const fs::path data = dir / ("image_" + std::to_string(k) + ".bin");
    std::vector<std::uint8_t> bytes;
    json msg = {{"header", header(ns, "camera_optical")}};
    std::string type = "sensor_msgs/msg/Image", topic = "/camera/image_raw";
    if (spec.images == Images::png || spec.images == Images::jpeg) {
      cv::Mat img = f;
      if (spec.grey) cv::cvtColor(f, img, cv::COLOR_BGR2GRAY);
      cv::imencode(spec.images == Images::png ? ".png" : ".jpg", img, bytes,
                   {cv::IMWRITE_JPEG_QUALITY, spec.jpeg_quality});
      msg["format"] = spec.images == Images::png ? "png" : "jpeg";
      type = "sensor_msgs/msg/CompressedImage";
      topic = "/camera/image_raw/compressed";
    } else {
      cv::Mat img = f;
      if (spec.images == Images::mono8) cv::cvtColor(f, img, cv::COLOR_BGR2GRAY);
      bytes.assign(img.data, img.data + img.total() * img.elemSize());
      msg.update(
          {{"height", img.rows},
           {"width", img.cols},
           {"encoding", !spec.encoding.empty() ? spec.encoding : (spec.images == Images::mono8 ? "mono8" : "bgr8")},
           {"is_bigendian", 0},
           {"step", img.cols * img.elemSize()}});
    }
    std::ofstream(data, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), bytes.size());
    out.push_back({{"topic", topic}, {"type", type}, {"log_time", log}, {"msg", msg}, {"data_file", data.string()}});
  }
  return out;
}

/// Writes the bag with the oracle; `name` ends in .mcap or .db3 (write_bag.js) or .bag
/// (write_ros1_bag.py: ROS 1's rosbag).
fs::path write_bag(const fs::path& dir, const std::string& name, const BagSpec& spec, const Sample& s = sample()) {
  const fs::path out = dir / name;
  const bool sqlite = out.extension() == ".db3", ros1 = out.extension() == ".bag";
  json j = {{"out", sqlite ? (dir / (name + ".sql")).string() : out.string()},
            {"compression", spec.compression},
            {"chunked", spec.chunked},
            {"summary", spec.summary},
            {"chunk_size", 256 * 1024},
            {"messages", messages(dir, spec, s)}};
  if (!spec.tf_type.empty()) j["tf_type"] = spec.tf_type;
  if (spec.cut_at >= 0) j["cut_at"] = spec.cut_at;
  if (spec.unindexed) j["unindexed"] = true;
  if (!spec.no_definition_topic.empty()) j["no_definition_topic"] = spec.no_definition_topic;
  std::ofstream(dir / "spec.json") << j.dump();
  const std::string writer =
      ros1 ? "/usr/bin/python3 '" + kSourceDir + "/tests/bag_oracle/write_ros1_bag.py' '" +
                 (dir / "spec.json").string() + "'"
           : "node '" + kSourceDir + "/tests/bag_oracle/write_bag.js' '" + (dir / "spec.json").string() + "'";
  EXPECT_EQ(std::system(writer.c_str()), 0) << writer;
  if (sqlite) {
    const std::string load = "sqlite3 '" + out.string() + "' < '" + (dir / (name + ".sql")).string() + "'";
    EXPECT_EQ(std::system(load.c_str()), 0) << load;
  }
  return out;
}

struct Row {
  double time, phi, beta;
  int valid;
};

std::vector<Row> measurements(const fs::path& csv) {
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  std::vector<Row> rows;
  while (std::getline(in, line)) {
    std::stringstream s(line);
    std::string cell;
    Row r{};
    std::getline(s, cell, ',');
    r.time = std::stod(cell);
    std::getline(s, cell, ',');
    r.phi = std::stod(cell);
    std::getline(s, cell, ',');
    r.beta = std::stod(cell);
    std::getline(s, cell, ',');
    r.valid = std::stoi(cell);
    rows.push_back(r);
  }
  return rows;
}

/// The clip itself, replayed with its telemetry: what every bag of it must give.
std::vector<Row> replay_clip() {
  const fs::path dir = enclose::testing::fresh_temp_dir("bag_clip");
  const enclose::testing::CliResult r = enclose::testing::run_cli(
      "replay " + (kFootageSample / "clip.mp4").string() + " --calib " + (kFootageSample / "camera.yaml").string() +
      " --telemetry " + (kFootageSample / "telemetry.csv").string() + " --no-video --no-plots -q --out " +
      (dir / "out").string());
  EXPECT_EQ(r.code, 0) << r.err;
  return measurements(dir / "out" / "measurements.csv");
}

const std::vector<Row>& clip_measurements() {
  static const std::vector<Row> rows = [] {
    std::vector<Row> all = replay_clip();
    all.resize(std::min<std::size_t>(all.size(), kFrames));
    return all;
  }();
  return rows;
}

/// `clip`: the reference, by default the clip itself, whose stamps lie `time_offset`
/// before the bags' header stamps.
void expect_same_as_clip(const std::vector<Row>& bag, double tolerance,
                         const std::vector<Row>& clip = clip_measurements(), double time_offset = 1.7e9) {
  ASSERT_EQ(bag.size(), clip.size());
  int valid = 0;
  for (std::size_t k = 0; k < bag.size(); ++k) {
    EXPECT_NEAR(bag[k].time, time_offset + clip[k].time, 1e-6) << "frame " << k;  // the header stamps
    EXPECT_EQ(bag[k].valid, clip[k].valid) << "frame " << k;
    if (!bag[k].valid || !clip[k].valid) continue;
    ++valid;
    EXPECT_NEAR(bag[k].phi, clip[k].phi, tolerance) << "frame " << k;
    EXPECT_NEAR(bag[k].beta, clip[k].beta, tolerance) << "frame " << k;
  }
  EXPECT_GT(valid, static_cast<int>(clip.size()) * 3 / 4);
}

/// The bags hold the clip's frames as its decoder gave them: H.264's pixels in a lossless
/// container, said to be lossy as the clip itself is (--coding), so they are measured alike.
enclose::testing::CliResult replay_bag(const fs::path& bag, const fs::path& out, const std::string& extra = "") {
  return enclose::testing::run_cli("replay '" + bag.string() +
                                   "' --coding lossy --tf-frames odom --no-video --no-plots -q --out '" + out.string() +
                                   "' " + extra);
}

TEST(BagReplay, ZstdMcapWithRawImagesMeasuresAsTheClipDoes) {
  SKIP_WITHOUT_NODE();
  const fs::path dir = enclose::testing::fresh_temp_dir("bag_zstd");
  const fs::path bag = write_bag(dir, "clip.mcap", {});
  // Calibration from the bag's CameraInfo, pose from TF at each image's stamp.
  const enclose::testing::CliResult r = replay_bag(bag, dir / "out");
  ASSERT_EQ(r.code, 0) << r.err;
  expect_same_as_clip(measurements(dir / "out" / "measurements.csv"), 1e-9);
  const json summary = json::parse(enclose::testing::read_text(dir / "out" / "summary.json"));
  EXPECT_EQ(summary["image_topic"], "/camera/image_raw");
  EXPECT_EQ(summary["camera_info_topic"], "/camera/camera_info");
  EXPECT_EQ(summary["phi_frame"], "world");  // every frame's pose from TF
  // The camera used, on record: the bag's CameraInfo, the clip's calibration's values.
  const json& camera = summary["camera"];
  EXPECT_EQ(camera["source"]["camera_info_topic"], "/camera/camera_info");
  const enclose::perception::CameraModel clip =
      enclose::io::load_calibration(std::string(ENCLOSE_SOURCE_DIR) + "/datasets/footage/sample/camera.yaml");
  EXPECT_EQ(camera["width"], clip.intrinsics.width);
  EXPECT_EQ(camera["fx"].get<double>(), clip.intrinsics.fx);
  EXPECT_EQ(camera["cy"].get<double>(), clip.intrinsics.cy);
  EXPECT_EQ(camera["distortion_model"], "plumb_bob");
  EXPECT_EQ(camera["distortion"].get<std::vector<double>>(), clip.distortion.coefficients());
}

TEST(BagReplay, PhiWithoutACameraPoseIsNeverCalledTheWorlds) {
  // The shipped bag with its TF set aside (--tf-frames none; no odometry or telemetry):
  // phi is measured from the camera's optical axis, and summary.json and columns.json say so.
  const fs::path dir = enclose::testing::fresh_temp_dir("bag_bare");
  const enclose::testing::CliResult r = enclose::testing::run_cli(
      "replay '" + std::string(ENCLOSE_SOURCE_DIR) +
      "/datasets/footage/sample/clip.mcap' --tf-frames none --no-video --no-plots -q --out '" + (dir / "out").string() +
      "'");
  ASSERT_EQ(r.code, 0) << r.err;
  const json summary = json::parse(enclose::testing::read_text(dir / "out" / "summary.json"));
  EXPECT_EQ(summary["frames_with_camera_pose"], 0);
  EXPECT_EQ(summary["phi_frame"].get<std::string>().rfind("camera: ", 0), 0u) << summary["phi_frame"];
  EXPECT_TRUE(summary["camera_pose_source"].is_null());
  const json columns = json::parse(enclose::testing::read_text(dir / "out" / "columns.json"));
  const std::string meaning = columns["measurements.csv"]["phi"]["meaning"];
  EXPECT_EQ(meaning.find("world"), std::string::npos) << meaning;
  EXPECT_NE(meaning.find("camera"), std::string::npos) << meaning;
}

TEST(BagReplay, TheBagsOwnTfPlacesTheCameraByDefault) {
  // Replayed bare, the shipped bag's /tf holds the images' frame (camera_optical, under
  // odom): the camera's pose comes from the root of its tree, as --tf-frames odom gives it.
  const fs::path dir = enclose::testing::fresh_temp_dir("bag_tf_default");
  const std::string bag = std::string(ENCLOSE_SOURCE_DIR) + "/datasets/footage/sample/clip.mcap";
  const std::string common = " --no-video --no-plots -q --out '";
  ASSERT_EQ(enclose::testing::run_cli("replay '" + bag + "'" + common + (dir / "bare").string() + "'").code, 0);
  ASSERT_EQ(
      enclose::testing::run_cli("replay '" + bag + "' --tf-frames odom" + common + (dir / "odom").string() + "'").code,
      0);
  const json summary = json::parse(enclose::testing::read_text(dir / "bare" / "summary.json"));
  EXPECT_EQ(summary["frames_with_camera_pose"], summary["frames"]);
  EXPECT_EQ(summary["phi_frame"], "world");
  EXPECT_EQ(summary["camera_pose_source"], "TF: camera_optical in odom, the root of its tree");
  EXPECT_EQ(enclose::testing::read_text(dir / "bare" / "measurements.csv"),
            enclose::testing::read_text(dir / "odom" / "measurements.csv"));
}

TEST(BagReplay, ABagOtherToolsWroteIsPlacedByItsOwnTfByDefault) {
  // The oracle's bag (@mcap/core, @foxglove/rosmsg2-serialization: no code of enclose's)
  // holds odom -> base_link -> camera_optical on /tf. Replayed bare, its camera's pose comes
  // from the root of that tree: the same rows as --tf-frames odom, and as the clip.
  SKIP_WITHOUT_NODE();
  const fs::path dir = enclose::testing::fresh_temp_dir("bag_oracle_tf_default");
  const fs::path bag = write_bag(dir, "clip.mcap", {});
  const enclose::testing::CliResult bare = enclose::testing::run_cli(
      "replay '" + bag.string() + "' --coding lossy --no-video --no-plots -q --out '" + (dir / "bare").string() + "'");
  ASSERT_EQ(bare.code, 0) << bare.err;
  ASSERT_EQ(replay_bag(bag, dir / "odom").code, 0);
  EXPECT_EQ(enclose::testing::read_text(dir / "bare" / "measurements.csv"),
            enclose::testing::read_text(dir / "odom" / "measurements.csv"));
  expect_same_as_clip(measurements(dir / "bare" / "measurements.csv"), 1e-9);
  const json summary = json::parse(enclose::testing::read_text(dir / "bare" / "summary.json"));
  EXPECT_EQ(summary["phi_frame"], "world");
  EXPECT_EQ(summary["frames_with_camera_pose"], summary["frames"]);
  EXPECT_EQ(summary["camera_pose_source"], "TF: camera_optical in odom, the root of its tree");
}

TEST(BagReplay, Lz4UnchunkedAndSummaryLessBagsAndPngImagesToo) {
  SKIP_WITHOUT_NODE();
  const fs::path dir = enclose::testing::fresh_temp_dir("bag_lz4");
  BagSpec lz4;
  lz4.compression = "lz4";
  lz4.images = Images::png;  // lossless: the same pixels
  const enclose::testing::CliResult a = replay_bag(write_bag(dir, "lz4.mcap", lz4), dir / "a");
  ASSERT_EQ(a.code, 0) << a.err;
  expect_same_as_clip(measurements(dir / "a" / "measurements.csv"), 1e-9);
  BagSpec plain;
  plain.chunked = false;
  plain.summary = false;
  plain.images = Images::mono8;  // the grey perception makes of bgr8 itself
  const enclose::testing::CliResult b =
      replay_bag(write_bag(dir, "plain.mcap", plain), dir / "b", "--odom-topic /odom");  // heading from odometry
  ASSERT_EQ(b.code, 0) << b.err;
  // Grey images are measured on grey alone: where the clip's colour frames let the
  // shading-free plane read rows of an edge that grey cannot (perception's colour
  // fallback), its lines differ, by up to 2.8e-4 rad in this clip.
  const std::vector<Row> grey = measurements(dir / "b" / "measurements.csv");
  expect_same_as_clip(grey, 5e-4);
  // The same grey pixels through a PNG bag: mono8 is decoded as the grey it is.
  BagSpec grey_png;
  grey_png.images = Images::png;
  grey_png.grey = true;
  const enclose::testing::CliResult c = replay_bag(write_bag(dir, "grey_png.mcap", grey_png), dir / "c");
  ASSERT_EQ(c.code, 0) << c.err;
  expect_same_as_clip(measurements(dir / "c" / "measurements.csv"), 1e-9, grey, 0.0);
}

TEST(BagReplay, Sqlite3StorageAndARosbag2Folder) {
  SKIP_WITHOUT_NODE();
  const fs::path dir = enclose::testing::fresh_temp_dir("bag_db3");
  fs::create_directories(dir / "rosbag");
  const fs::path db3 = write_bag(dir / "rosbag", "rosbag_0.db3", {});
  std::ofstream(dir / "rosbag" / "metadata.yaml") << "rosbag2_bagfile_information:\n  version: 5\n"
                                                     "  storage_identifier: sqlite3\n  relative_file_paths:\n"
                                                     "    - rosbag_0.db3\n  compression_format: \"\"\n"
                                                     "  compression_mode: \"\"\n";
  const enclose::testing::CliResult r = replay_bag(dir / "rosbag", dir / "out");
  ASSERT_EQ(r.code, 0) << r.err;
  expect_same_as_clip(measurements(dir / "out" / "measurements.csv"), 1e-9);
  // JPEG: close, not equal.
  BagSpec jpeg;
  jpeg.images = Images::jpeg;
  const enclose::testing::CliResult j = replay_bag(write_bag(dir, "jpeg.db3", jpeg), dir / "jpeg");
  ASSERT_EQ(j.code, 0) << j.err;
  const std::vector<Row> rows = measurements(dir / "jpeg" / "measurements.csv");
  ASSERT_EQ(rows.size(), static_cast<std::size_t>(kFrames));
  for (std::size_t k = 0; k < rows.size(); ++k) {
    if (rows[k].valid && clip_measurements()[k].valid) { EXPECT_NEAR(rows[k].beta, clip_measurements()[k].beta, 2e-3); }
  }
}

// The shipped sample bag (datasets/footage/sample/clip.mcap: the whole clip as grey JPEG
// CompressedImages at quality 80 in zstd chunks, 2.9 MB, written by the oracle) measures
// the clip's truth as the clip itself does (Replay.SampleClipMeasuresTheTruth's bounds).
// ENCLOSE_WRITE_SAMPLE_BAG=1 writes it again first.
TEST(BagReplay, TheShippedSampleBagMeasuresTheTruth) {
  const fs::path shipped = kFootageSample / "clip.mcap";
  if (std::getenv("ENCLOSE_WRITE_SAMPLE_BAG")) {
    SKIP_WITHOUT_NODE();
    const fs::path dir = enclose::testing::fresh_temp_dir("bag_sample");
    BagSpec spec;
    spec.images = Images::jpeg;
    spec.grey = true;
    spec.jpeg_quality = 80;
    fs::copy_file(write_bag(dir, "clip.mcap", spec, load_sample(100000)), shipped,
                  fs::copy_options::overwrite_existing);
  }
  EXPECT_LE(fs::file_size(shipped), 3u << 20);
  const fs::path dir = enclose::testing::fresh_temp_dir("bag_shipped");
  const enclose::testing::CliResult r = replay_bag(shipped, dir / "out");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::vector<Row> bag = measurements(dir / "out" / "measurements.csv");
  std::ifstream truth_file(kFootageSample / "truth.csv");
  std::string line;
  std::getline(truth_file, line);
  std::size_t k = 0;
  int valid = 0;
  double sum_phi = 0, sum_beta = 0;
  while (std::getline(truth_file, line)) {
    ASSERT_LT(k, bag.size());
    double t, phi, beta;
    ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%lf,%lf", &t, &phi, &beta), 3);
    EXPECT_NEAR(bag[k].time, 1.7e9 + t, 1e-6);
    if (bag[k].valid) {
      ++valid;
      sum_phi += std::pow(std::remainder(bag[k].phi - phi, 2 * M_PI), 2);
      sum_beta += std::pow(bag[k].beta - beta, 2);
    }
    ++k;
  }
  EXPECT_EQ(k, bag.size());
  EXPECT_GE(valid, static_cast<int>(0.95 * bag.size()));
  EXPECT_LT(std::sqrt(sum_phi / valid), 1.5e-3);
  EXPECT_LT(std::sqrt(sum_beta / valid), 1.5e-3);
}

TEST(BagInfo, ListsTopicsCountsAndSpanFromTheSummaryOrAPass) {
  SKIP_WITHOUT_NODE();
  const fs::path dir = enclose::testing::fresh_temp_dir("bag_info");
  BagSpec no_summary;
  no_summary.summary = false;
  for (const auto& [name, spec, how] :
       {std::tuple<const char*, BagSpec, const char*>{"a.mcap", BagSpec{}, "the summary sections"},
        {"b.mcap", no_summary, "a pass over every message"}}) {
    const fs::path bag = write_bag(dir, name, spec);
    const std::string cmd =
        std::string(ENCLOSE_CLI) + " bag info '" + bag.string() + "' > '" + (dir / "info.txt").string() + "'";
    ASSERT_EQ(std::system(cmd.c_str()), 0);
    const std::string info = enclose::testing::read_text(dir / "info.txt");
    EXPECT_NE(info.find("Read from:         " + std::string(how)), std::string::npos) << info;
    EXPECT_NE(info.find("Topic: /camera/image_raw   | Type: sensor_msgs/msg/Image | Count: 40"), std::string::npos)
        << info;
    EXPECT_NE(info.find("Topic: /camera/camera_info | Type: sensor_msgs/msg/CameraInfo | Count: 1"), std::string::npos)
        << info;
    EXPECT_NE(info.find("Messages:          121"), std::string::npos) << info;
    EXPECT_NE(info.find("Duration:          1.300000000 s"), std::string::npos) << info;
  }
}

// Each bad bag: exit 2 and one line naming the file and where; the measurements before
// the bad record stay in measurements.csv.
TEST(BagReplay, BadBagsGetOneLineErrorsAndKeepWhatCameBefore) {
  SKIP_WITHOUT_NODE();
  const fs::path dir = enclose::testing::fresh_temp_dir("bag_bad");
  BagSpec small_chunks;
  const fs::path good = write_bag(dir, "good.mcap", small_chunks);
  std::string bytes = enclose::testing::read_text(good);
  auto write = [&](const std::string& name, const std::string& content) {
    std::ofstream(dir / name, std::ios::binary) << content;
    return dir / name;
  };
  auto rows = [&](const std::string& out) { return measurements(dir / out / "measurements.csv").size(); };
  auto one_line = [](const std::string& err) { return std::count(err.begin(), err.end(), '\n') == 1; };

  // Cut mid-record: a warning, the frames before it.
  const enclose::testing::CliResult cut =
      replay_bag(write("cut.mcap", bytes.substr(0, bytes.size() * 6 / 10)), dir / "cut");
  EXPECT_EQ(cut.code, 0) << cut.err;
  EXPECT_NE(cut.err.find("truncated at byte"), std::string::npos) << cut.err;
  EXPECT_GT(rows("cut"), 5u);
  EXPECT_LT(rows("cut"), static_cast<std::size_t>(kFrames));

  // A flipped byte inside the third chunk's compressed records: its CRC.
  std::vector<std::size_t> chunks;
  for (std::size_t at = 8; at + 9 <= bytes.size();) {
    std::uint64_t length = 0;
    for (int i = 0; i < 8; ++i) length |= std::uint64_t(static_cast<unsigned char>(bytes[at + 1 + i])) << (8 * i);
    if (bytes[at] == 0x06) chunks.push_back(at);
    at += 9 + length;
  }
  ASSERT_GE(chunks.size(), 3u);
  std::string flipped = bytes;
  flipped[chunks[2] + 200] ^= 0x40;
  const enclose::testing::CliResult crc = replay_bag(write("crc.mcap", flipped), dir / "crc");
  EXPECT_EQ(crc.code, 2) << crc.err;
  EXPECT_TRUE(one_line(crc.err)) << crc.err;
  EXPECT_NE(crc.err.find("crc.mcap: byte " + std::to_string(chunks[2])), std::string::npos) << crc.err;
  EXPECT_GT(rows("crc"), 0u);

  std::string unknown = bytes;
  const std::size_t z = unknown.find("zstd", chunks[1]);
  unknown.replace(z, 4, "zstx");
  const enclose::testing::CliResult comp = replay_bag(write("comp.mcap", unknown), dir / "comp");
  EXPECT_EQ(comp.code, 2);
  EXPECT_NE(comp.err.find("Chunk compression 'zstx' is not one MCAP defines"), std::string::npos) << comp.err;

  const enclose::testing::CliResult topic = replay_bag(good, dir / "t", "--image-topic /nope");
  EXPECT_EQ(topic.code, 2);
  EXPECT_NE(topic.err.find("--image-topic /nope: no such topic (image topics: /camera/image_raw)"), std::string::npos)
      << topic.err;

  BagSpec no_info;
  no_info.camera_info = false;
  const enclose::testing::CliResult info = replay_bag(write_bag(dir, "noinfo.mcap", no_info), dir / "i");
  EXPECT_EQ(info.code, 2);
  EXPECT_NE(info.err.find("the bag has no CameraInfo for it; give the calibration with --calib"), std::string::npos)
      << info.err;

  BagSpec yuv;
  yuv.encoding = "yuv422";
  const enclose::testing::CliResult enc = replay_bag(write_bag(dir, "yuv.mcap", yuv), dir / "y");
  EXPECT_EQ(enc.code, 2);
  EXPECT_NE(enc.err.find("topic /camera/image_raw (sensor_msgs/msg/Image)"), std::string::npos) << enc.err;
  EXPECT_NE(enc.err.find("image encoding 'yuv422' is not supported"), std::string::npos) << enc.err;

  BagSpec narrow;
  narrow.info_width = 700;
  const enclose::testing::CliResult size = replay_bag(write_bag(dir, "narrow.mcap", narrow), dir / "n");
  EXPECT_EQ(size.code, 2);
  EXPECT_NE(size.err.find("/camera/camera_info: image size 700x480 differs from the footage's 640x480"),
            std::string::npos)
      << size.err;

  fs::create_directories(dir / "folder");
  std::ofstream(dir / "folder" / "metadata.yaml")
      << "rosbag2_bagfile_information:\n  storage_identifier: mcap\n  relative_file_paths: [gone_0.mcap]\n";
  const enclose::testing::CliResult missing = replay_bag(dir / "folder", dir / "m");
  EXPECT_EQ(missing.code, 2);
  EXPECT_NE(missing.err.find("metadata.yaml: relative_file_paths names 'gone_0.mcap', which is missing"),
            std::string::npos)
      << missing.err;

  BagSpec backwards;
  backwards.swap_stamps_at = 20;
  const enclose::testing::CliResult order = replay_bag(write_bag(dir, "order.mcap", backwards), dir / "o");
  EXPECT_EQ(order.code, 2);
  EXPECT_NE(order.err.find("does not come after the previous image's"), std::string::npos) << order.err;
  EXPECT_EQ(rows("o"), 21u);  // frames 0..20 measured before the stamp that went back
}

// An MCAP file is valid with channels of any message encoding: `bag info` lists each with
// its encoding, and replay decodes the CDR ones and passes over the rest.
TEST(BagReplay, ChannelsOfOtherEncodingsAreListedAndPassedOver) {
  SKIP_WITHOUT_NODE();
  const fs::path dir = enclose::testing::fresh_temp_dir("bag_json");
  BagSpec with_json, unchunked;
  with_json.json_topic = true;
  unchunked.json_topic = true;
  unchunked.chunked = unchunked.summary = false;
  for (const auto& [name, spec] :
       {std::pair<const char*, BagSpec>{"json.mcap", with_json}, {"json_plain.mcap", unchunked}}) {
    const fs::path bag = write_bag(dir, name, spec);
    const std::string cmd =
        std::string(ENCLOSE_CLI) + " bag info '" + bag.string() + "' > '" + (dir / "info.txt").string() + "'";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << name;
    const std::string info = enclose::testing::read_text(dir / "info.txt");
    EXPECT_NE(info.find("Topic: /diagnostics        | Type: example.Status | Count: 40 | Serialization Format: json"),
              std::string::npos)
        << info;
    const enclose::testing::CliResult r = replay_bag(bag, dir / (std::string(name) + "_out"));
    ASSERT_EQ(r.code, 0) << name << ": " << r.err;
    expect_same_as_clip(measurements(dir / (std::string(name) + "_out") / "measurements.csv"), 1e-9);
  }
  const enclose::testing::CliResult image =
      replay_bag(dir / "json.mcap", dir / "as_image", "--image-topic /diagnostics");
  EXPECT_EQ(image.code, 2);
  EXPECT_NE(image.err.find("--image-topic /diagnostics is example.Status"), std::string::npos) << image.err;
}

bool have_rosbag() {
  return std::system(
             "/usr/bin/python3 -c 'import rosbag, roslz4, sensor_msgs.msg, nav_msgs.msg, tf2_msgs.msg' "
             ">/dev/null 2>&1") == 0;
}

#define SKIP_WITHOUT_ROSBAG()                                                                    \
  do {                                                                                           \
    if (!have_rosbag())                                                                          \
      GTEST_SKIP() << "ROS 1's python3-rosbag (and roslz4, sensor_msgs, nav_msgs, tf2_msgs) is " \
                      "missing: tools/setup.sh installs it";                                     \
  } while (0)

// Bags that ROS 1's own rosbag wrote, in each chunk compression and each image form, with
// the older tf/tfMessage and with TF2's: bare `replay BAG` (TF by default) measures them
// as the clip with its telemetry, at the images' header stamps.
TEST(Ros1Bag, BagsRosbagWroteReplayAsTheClipDoes) {
  SKIP_WITHOUT_ROSBAG();
  const fs::path dir = enclose::testing::fresh_temp_dir("ros1_bag");
  BagSpec none, bz2, lz4;
  none.compression = "none";
  bz2.compression = "bz2";
  bz2.images = Images::png;
  lz4.compression = "lz4";
  lz4.tf_type = "tf/tfMessage";
  for (const auto& [name, spec] :
       {std::pair<const char*, BagSpec>{"none.bag", none}, {"bz2.bag", bz2}, {"lz4.bag", lz4}}) {
    const fs::path bag = write_bag(dir, name, spec);
    const fs::path out = dir / (std::string(name) + "_out");
    const enclose::testing::CliResult r = enclose::testing::run_cli(
        "replay '" + bag.string() + "' --coding lossy --no-video --no-plots -q --out '" + out.string() + "'");
    ASSERT_EQ(r.code, 0) << name << ": " << r.err;
    expect_same_as_clip(measurements(out / "measurements.csv"), 1e-9);
    const json summary = json::parse(enclose::testing::read_text(out / "summary.json"));
    EXPECT_EQ(summary["camera_pose_source"], "TF: camera_optical in odom, the root of its tree") << name;
    EXPECT_EQ(summary["phi_frame"], "world") << name;
    EXPECT_EQ(summary["camera"]["source"]["camera_info_topic"], "/camera/camera_info") << summary["camera"].dump();
    EXPECT_EQ(summary["camera"]["distortion_model"], "plumb_bob") << name;
  }
  // Heading from the bag's nav_msgs/Odometry (ROS 1's layout), the pan from TF: the same.
  const enclose::testing::CliResult odom = replay_bag(dir / "none.bag", dir / "odom", "--odom-topic /odom");
  ASSERT_EQ(odom.code, 0) << odom.err;
  expect_same_as_clip(measurements(dir / "odom" / "measurements.csv"), 1e-9);
  const json summary = json::parse(enclose::testing::read_text(dir / "odom" / "summary.json"));
  EXPECT_EQ(summary["camera_pose_source"], "TF: camera_optical in odom; heading from /odom");
}

// `bag info` on a ROS 1 bag prints what `rosbag info` (ROS 1's own tool, on PATH from
// python3-rosbag) prints: the same rows, counts, types with their md5sums, compression.
TEST(Ros1Bag, BagInfoPrintsWhatRosbagInfoPrints) {
  SKIP_WITHOUT_ROSBAG();
  const fs::path dir = enclose::testing::fresh_temp_dir("ros1_info");
  BagSpec lz4;
  lz4.compression = "lz4";
  const fs::path bag = write_bag(dir, "info.bag", lz4);
  const std::string ours = std::string(ENCLOSE_CLI) + " bag info '" + bag.string() + "' > '" +
                           (dir / "ours.txt").string() + "'",
                    theirs = "rosbag info '" + bag.string() + "' > '" + (dir / "theirs.txt").string() + "'";
  ASSERT_EQ(std::system(ours.c_str()), 0);
  ASSERT_EQ(std::system(theirs.c_str()), 0);
  // Row by row, spaces collapsed; rosbag's rates (KB/s) are not printed here.
  auto rows = [](const fs::path& f) {
    std::map<std::string, std::vector<std::string>> out;
    std::ifstream in(f);
    std::string line, key;
    while (std::getline(in, line)) {
      if (line.size() > 13 && line[0] != ' ') key = line.substr(0, line.find(':'));
      std::string value = line.substr(std::min<std::size_t>(line.size(), 14)), collapsed;
      for (char c : value)
        if (c != ' ' || (!collapsed.empty() && collapsed.back() != ' ')) collapsed += c;
      while (!collapsed.empty() && collapsed.back() == ' ') collapsed.pop_back();
      out[key].push_back(collapsed);
    }
    return out;
  };
  const auto a = rows(dir / "ours.txt"), b = rows(dir / "theirs.txt");
  for (const char* key :
       {"path", "version", "duration", "start", "end", "size", "messages", "compression", "types", "topics"})
    EXPECT_EQ(a.count(key) ? a.at(key) : std::vector<std::string>{}, b.at(key)) << key;
  EXPECT_EQ(a.at("messages"), std::vector<std::string>{"121"});
}

// A bag a recorder did not close (no index) is read by a pass over its chunks, whole; one
// cut short mid-chunk keeps the frames before the cut, with a warning, as an MCAP file does.
TEST(Ros1Bag, UnindexedAndCutShortBagsKeepTheirFrames) {
  SKIP_WITHOUT_ROSBAG();
  const fs::path dir = enclose::testing::fresh_temp_dir("ros1_cut");
  BagSpec unindexed, cut;
  unindexed.compression = "bz2";
  unindexed.unindexed = true;
  cut.compression = "none";
  cut.cut_at = 0.6;
  const enclose::testing::CliResult whole = replay_bag(write_bag(dir, "unindexed.bag", unindexed), dir / "u");
  ASSERT_EQ(whole.code, 0) << whole.err;
  EXPECT_NE(whole.err.find("no index (index_pos 0"), std::string::npos) << whole.err;
  expect_same_as_clip(measurements(dir / "u" / "measurements.csv"), 1e-9);

  const enclose::testing::CliResult part = replay_bag(write_bag(dir, "cut.bag", cut), dir / "c");
  ASSERT_EQ(part.code, 0) << part.err;
  EXPECT_NE(part.err.find("cut short at byte"), std::string::npos) << part.err;
  const std::size_t rows = measurements(dir / "c" / "measurements.csv").size();
  EXPECT_GT(rows, 5u);
  EXPECT_LT(rows, static_cast<std::size_t>(kFrames));
  const std::string info = std::string(ENCLOSE_CLI) + " bag info '" + (dir / "cut.bag").string() + "' > '" +
                           (dir / "info.txt").string() + "' 2>/dev/null";
  ASSERT_EQ(std::system(info.c_str()), 0);
  const std::string printed = enclose::testing::read_text(dir / "info.txt");
  EXPECT_NE(printed.find("read from:    a pass over every chunk (no index)"), std::string::npos) << printed;
}

// Bad ROS 1 bags: exit 2, one line naming the file, where and what; the frames before stay.
TEST(Ros1Bag, BadBagsGetOneLineErrorsAndKeepWhatCameBefore) {
  SKIP_WITHOUT_ROSBAG();
  const fs::path dir = enclose::testing::fresh_temp_dir("ros1_bad");
  auto rows = [&](const std::string& out) { return measurements(dir / out / "measurements.csv").size(); };
  auto one_line = [](const std::string& err) { return std::count(err.begin(), err.end(), '\n') == 1; };

  // The second of several chunks claims a compression ROS 1 bags do not use.
  BagSpec small;
  small.compression = "bz2";
  const fs::path good = write_bag(dir, "good.bag", small);
  std::string bytes = enclose::testing::read_text(good);
  const std::size_t first = bytes.find("compression=bz2"), second = bytes.find("compression=bz2", first + 1);
  ASSERT_NE(second, std::string::npos) << "the bag has one chunk: make chunk_size smaller";
  bytes.replace(second, 15, "compression=xz2");
  std::ofstream(dir / "xz.bag", std::ios::binary) << bytes;
  const enclose::testing::CliResult comp = replay_bag(dir / "xz.bag", dir / "x");
  EXPECT_EQ(comp.code, 2) << comp.err;
  EXPECT_TRUE(one_line(comp.err)) << comp.err;
  EXPECT_NE(comp.err.find("xz.bag: byte "), std::string::npos) << comp.err;
  EXPECT_NE(comp.err.find("chunk compression 'xz2' is not one ROS 1 bags use (none, bz2, lz4)"), std::string::npos)
      << comp.err;
  EXPECT_GT(rows("x"), 0u);

  // A connection whose header carries no message definition, first used at frame 20.
  BagSpec no_definition;
  no_definition.compression = "none";
  no_definition.late_topic_at = 20;
  no_definition.no_definition_topic = "/late";
  const enclose::testing::CliResult def = replay_bag(write_bag(dir, "nodef.bag", no_definition), dir / "d");
  EXPECT_EQ(def.code, 2) << def.err;
  EXPECT_TRUE(one_line(def.err)) << def.err;
  EXPECT_NE(def.err.find("(topic /late) has no message definition in its header"), std::string::npos) << def.err;
  EXPECT_GE(rows("d"), 15u);
  EXPECT_LE(rows("d"), 21u);

  // An image of another size than the bag's CameraInfo.
  BagSpec narrow;
  narrow.compression = "lz4";
  narrow.info_width = 700;
  const enclose::testing::CliResult size = replay_bag(write_bag(dir, "narrow.bag", narrow), dir / "n");
  EXPECT_EQ(size.code, 2);
  EXPECT_NE(size.err.find("/camera/camera_info: image size 700x480 differs from the footage's 640x480"),
            std::string::npos)
      << size.err;

  // Not format 2.0, and not a bag at all.
  std::ofstream(dir / "old.bag", std::ios::binary) << "#ROSBAG V1.2\n" << std::string(100, '\0');
  const enclose::testing::CliResult old = replay_bag(dir / "old.bag", dir / "o");
  EXPECT_EQ(old.code, 2);
  EXPECT_NE(old.err.find("old.bag: ROS 1 bag format 1.2 is not read, only 2.0"), std::string::npos) << old.err;
  std::ofstream(dir / "text.bag") << "hello";
  const enclose::testing::CliResult text = replay_bag(dir / "text.bag", dir / "t");
  EXPECT_EQ(text.code, 2);
  EXPECT_NE(text.err.find("text.bag: not a ROS 1 bag"), std::string::npos) << text.err;
}

}  // namespace

namespace {

// footage make --format mcap: a bag that someone else's reader (@mcap/core, streamed and
// indexed, every CRC checked, each message decoded from the schema text the file carries)
// reads whole, and that replay measures as the truth says.
TEST(BagWriter, FootageMakeWritesABagOthersReadAndReplayMeasures) {
  SKIP_WITHOUT_NODE();
  const fs::path dir = enclose::testing::fresh_temp_dir("bag_writer");
  const enclose::testing::CliResult made =
      enclose::testing::run_cli("footage make --format mcap --duration 2 --out '" + (dir / "f").string() + "'");
  ASSERT_EQ(made.code, 0) << made.err;
  const fs::path bag = dir / "f" / "clip.mcap";
  ASSERT_TRUE(fs::exists(bag));
  EXPECT_FALSE(fs::exists(dir / "f" / "clip.mp4"));
  const std::string read = "node '" + kSourceDir + "/tests/bag_oracle/read_bag.js' '" + bag.string() + "' > '" +
                           (dir / "read.json").string() + "'";
  ASSERT_EQ(std::system(read.c_str()), 0) << read;
  const json r = json::parse(enclose::testing::read_text(dir / "read.json"));
  const int frames = 61;  // 2 s at 30 fps, both ends
  EXPECT_TRUE(r["stream"]["data_crc_ok"].get<bool>());
  EXPECT_EQ(r["stream"]["messages"], 5 * frames);
  EXPECT_EQ(r["statistics"]["message_count"], 5 * frames);
  const json& topics = r["topics"];
  for (const char* t : {"/robot1/camera/image_raw/compressed", "/robot1/camera/camera_info", "/tf", "/robot1/odom",
                        "/robot1/target_truth"})
    EXPECT_EQ(topics[t]["count"], frames) << t;
  EXPECT_EQ(topics["/robot1/camera/image_raw/compressed"]["first"]["format"], "png");
  EXPECT_EQ(topics["/robot1/target_truth"]["type"], "enclose_msgs/msg/TargetBearing");
  // What the oracle decoded is what the footage's own files say.
  const enclose::perception::CameraModel camera = enclose::io::load_calibration((dir / "f" / "camera.yaml").string());
  const json& info = topics["/robot1/camera/camera_info"]["first"];
  EXPECT_DOUBLE_EQ(info["k"]["0"].get<double>(), camera.intrinsics.fx);
  EXPECT_DOUBLE_EQ(info["k"]["5"].get<double>(), camera.intrinsics.cy);
  EXPECT_EQ(info["width"], camera.intrinsics.width);
  // The camera on record in the footage's summary.json: camera.yaml's values.
  const json summary = json::parse(enclose::testing::read_text(dir / "f" / "summary.json"));
  EXPECT_EQ(summary["frames"], frames);
  EXPECT_EQ(summary["camera"]["fx"].get<double>(), camera.intrinsics.fx);
  EXPECT_EQ(summary["camera"]["cy"].get<double>(), camera.intrinsics.cy);
  EXPECT_EQ(summary["camera"]["distortion_model"], enclose::perception::to_string(camera.distortion.model));
  EXPECT_EQ(summary["camera"]["distortion"].get<std::vector<double>>(), camera.distortion.coefficients());
  EXPECT_EQ(summary["camera"]["source"]["written"], "camera.yaml");
  const enclose::io::Telemetry telemetry = enclose::io::load_telemetry((dir / "f" / "telemetry.csv").string());
  const json& base = topics["/tf"]["first"]["transforms"][0];
  EXPECT_EQ(base["child_frame_id"], "robot1/base_link");
  EXPECT_DOUBLE_EQ(base["transform"]["translation"]["x"].get<double>(), telemetry.samples[0].x);
  EXPECT_DOUBLE_EQ(base["transform"]["translation"]["y"].get<double>(), telemetry.samples[0].y);
  std::ifstream truth_file(dir / "f" / "truth.csv");
  std::string line;
  std::getline(truth_file, line);
  std::getline(truth_file, line);
  double t0, phi0, beta0;
  ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%lf,%lf", &t0, &phi0, &beta0), 3);
  EXPECT_DOUBLE_EQ(topics["/robot1/target_truth"]["first"]["beta"].get<double>(), beta0);

  // Replayed with nothing but the bag: the truth, as the clip's own bounds.
  const enclose::testing::CliResult rep = replay_bag(bag, dir / "r");
  ASSERT_EQ(rep.code, 0) << rep.err;
  const std::vector<Row> m = measurements(dir / "r" / "measurements.csv");
  ASSERT_EQ(m.size(), static_cast<std::size_t>(frames));
  int valid = 0;
  double sum_phi = 0, sum_beta = 0;
  std::ifstream again(dir / "f" / "truth.csv");
  std::getline(again, line);
  for (const Row& row : m) {
    ASSERT_TRUE(std::getline(again, line));
    double t, phi, beta;
    ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%lf,%lf", &t, &phi, &beta), 3);
    EXPECT_NEAR(row.time, t, 1e-9);
    if (!row.valid) continue;
    ++valid;
    sum_phi += std::pow(std::remainder(row.phi - phi, 2 * M_PI), 2);
    sum_beta += std::pow(row.beta - beta, 2);
  }
  EXPECT_GE(valid, static_cast<int>(0.95 * frames));
  EXPECT_LT(std::sqrt(sum_phi / valid), 1.5e-3);
  EXPECT_LT(std::sqrt(sum_beta / valid), 1.5e-3);
}

}  // namespace

namespace {

// run --bag: replaying one robot's camera from the run's bag, with the compass and pan
// readings its TF and odometry carry, measures exactly what the run's perception did.
TEST(BagWriter, ARunsBagReplaysToTheRunsMeasurements) {
  SKIP_WITHOUT_NODE();
  const fs::path dir = enclose::testing::fresh_temp_dir("bag_run");
  const enclose::testing::CliResult run = enclose::testing::run_cli(
      "run " + kSourceDir +
      "/datasets/scenarios/paper_matlab_vision.yaml --duration 2 --bag --no-video --no-plots -q "
      "--out '" +
      (dir / "run").string() + "'");
  ASSERT_EQ(run.code, 0) << run.err;
  const fs::path bag = dir / "run" / "bag.mcap";
  const std::string read = "node '" + kSourceDir + "/tests/bag_oracle/read_bag.js' '" + bag.string() + "' > '" +
                           (dir / "read.json").string() + "'";
  ASSERT_EQ(std::system(read.c_str()), 0) << read;
  const json r = json::parse(enclose::testing::read_text(dir / "read.json"));
  EXPECT_TRUE(r["stream"]["data_crc_ok"].get<bool>());
  const int frames = 60;  // 2 s of a 30 Hz camera
  for (int i = 1; i <= 5; ++i)
    for (const char* t : {"/camera/image_raw/compressed", "/camera/camera_info", "/odom", "/measurement", "/cmd"})
      EXPECT_EQ(r["topics"]["/robot" + std::to_string(i) + t]["count"], frames) << i << t;
  EXPECT_EQ(r["topics"]["/tf"]["count"], frames);
  EXPECT_EQ(r["topics"]["/tf"]["first"]["transforms"].size(), 11u);  // 5 robots x (base, camera) + the target
  EXPECT_EQ(r["topics"]["/robot2/cmd"]["type"], "enclose_msgs/msg/UnicycleCommand");

  for (int robot : {1, 4}) {
    const std::string ns = "/robot" + std::to_string(robot);
    const fs::path out = dir / ("replay" + std::to_string(robot));
    const enclose::testing::CliResult rep = enclose::testing::run_cli(
        "replay '" + bag.string() + "' --image-topic " + ns + "/camera/image_raw/compressed --odom-topic " + ns +
        "/odom --tf-frames odom --no-video --no-plots -q --out '" + out.string() + "'");
    ASSERT_EQ(rep.code, 0) << rep.err;
    const std::vector<Row> replayed = measurements(out / "measurements.csv");
    ASSERT_EQ(replayed.size(), static_cast<std::size_t>(frames));
    // vision.csv: t,robot,valid,used,status,tracked,held,outlier,phi_meas,beta_meas,...
    std::ifstream vision(dir / "run" / "vision.csv");
    std::string line;
    std::getline(vision, line);
    std::size_t k = 0;
    int compared = 0;
    while (std::getline(vision, line)) {
      std::vector<std::string> c;
      std::stringstream s(line);
      for (std::string cell; std::getline(s, cell, ',');) c.push_back(cell);
      if (std::stoi(c[1]) != robot) continue;
      ASSERT_LT(k, replayed.size());
      EXPECT_NEAR(replayed[k].time, std::stod(c[0]), 1e-9);
      EXPECT_EQ(replayed[k].valid, std::stoi(c[2])) << "frame " << k;
      if (c[3] == "1") {  // used: phi_meas and beta_meas are perception's
        EXPECT_NEAR(replayed[k].phi, std::stod(c[8]), 1e-12) << "frame " << k;
        EXPECT_NEAR(replayed[k].beta, std::stod(c[9]), 1e-12) << "frame " << k;
        ++compared;
      }
      ++k;
    }
    EXPECT_EQ(k, replayed.size());
    EXPECT_GT(compared, frames * 3 / 4);
  }
}

}  // namespace
