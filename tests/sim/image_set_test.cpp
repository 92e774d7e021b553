// enclose dataset make / enclose render through the real CLI: bad input gets one line
// and exit 2; a small set is written with one label line per image, the same bytes
// for the same spec.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "cli_runner.hpp"
#include <sstream>

namespace fs = std::filesystem;

namespace {

using Result = enclose::testing::CliResult;
using enclose::testing::run_cli;

fs::path write_spec(const std::string& name, const std::string& text) {
  fs::path p = fs::temp_directory_path() / name;
  std::ofstream(p) << text;
  return p;
}

using enclose::testing::read_text;

TEST(DatasetMake, BadSpecsGetOneLineErrors) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"name: x\nbogus: 1\ngroups: [{distance: [3]}]\n", "bogus: unknown key"},
      {"name: x\ncamera: {width: 0}\ngroups: [{distance: [3]}]\n", "camera.width = '0'"},
      {"name: x\ncamera: {fx: -5, width: 640, height: 480}\ngroups: [{distance: [3]}]\n", "camera.fx = -5"},
      {"name: x\ncamera: {cx: 900, fx: 300}\ngroups: [{distance: [3]}]\n", "camera.cx = 900"},
      {"name: x\ngroups: [{distance: [0.5]}]\n",
       "groups[0].distance[0] = 0.5: the camera must stand outside the target"},
      {"name: x\nscene: {degradations: {vignetting: 2}}\ngroups: [{distance: [3]}]\n",
       "scene.degradations.vignetting = 2"},
      {"name: x\ngroups: [{lighting: [sunset]}]\n", "groups[0].lighting[0] = 'sunset'"},
      {"name: x\ngroups: [{shading: [shiny]}]\n", "groups[0].shading[0] = 'shiny': must be matte or glossy"},
      {"name: x\ngroups: [{encoding: [rec709]}]\n", "groups[0].encoding[0] = 'rec709': must be linear or srgb"},
      {"name: x\ngroups: [{tag_turns: [4]}]\n", "groups[0].tag_turns[0] = 4: must be 0..3"},
      {"name: x\ngroups: []\n", "groups"},
  };
  int i = 0;
  for (const auto& [text, expect] : cases) {
    const fs::path spec = write_spec("enclose_bad_spec_" + std::to_string(i++) + ".yaml", text);
    const fs::path out = fs::temp_directory_path() / "enclose_bad_out";
    fs::remove_all(out);
    const Result r = run_cli("dataset make '" + spec.string() + "' --out '" + out.string() + "'");
    EXPECT_EQ(r.code, 2) << text;
    EXPECT_NE(r.err.find(expect), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(spec.string()), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(fs::exists(out)) << "nothing is written for a bad spec";
  }
}

TEST(DatasetMake, MissingOutputParentIsRefused) {
  const Result r = run_cli("dataset make " + std::string(ENCLOSE_SOURCE_DIR) +
                           "/datasets/image_sets/edges_small.yaml --out /nonexistent/parent/set");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("parent folder '/nonexistent/parent' does not exist"), std::string::npos) << r.err;
}

TEST(DatasetMake, WritesImagesAndOneLabelLineEachDeterministically) {
  const fs::path spec = write_spec("enclose_small_spec.yaml",
                                   "name: tiny\nseed: 3\ncolor: false\n"
                                   "groups:\n  - {name: d, distance: [3, 6], noise: [0.02]}\n"
                                   "  - {name: negatives, target: false, robots_in_view: [2]}\n");
  std::vector<std::string> labels;
  for (int k = 0; k < 2; ++k) {
    const fs::path out = fs::temp_directory_path() / ("enclose_tiny_" + std::to_string(k));
    fs::remove_all(out);
    const Result r = run_cli("dataset make '" + spec.string() + "' --out '" + out.string() + "'");
    ASSERT_EQ(r.code, 0) << r.err;
    std::ifstream f(out / "labels.jsonl");
    std::string line;
    std::vector<nlohmann::json> rows;
    while (std::getline(f, line)) rows.push_back(nlohmann::json::parse(line));
    ASSERT_EQ(rows.size(), 4u);  // header + 3 images
    EXPECT_EQ(rows[0]["format"], "enclose-image-set");
    EXPECT_TRUE(rows[1]["truth"]["target_present"].get<bool>());
    EXPECT_NEAR(rows[1]["truth"]["beta"].get<double>(), std::asin(1.0 / 3.0), 1e-9);
    EXPECT_FALSE(rows[3]["truth"]["target_present"].get<bool>());
    for (std::size_t i = 1; i < rows.size(); ++i) EXPECT_TRUE(fs::exists(out / rows[i]["file"].get<std::string>()));
    labels.push_back(read_text(out / "labels.jsonl").substr(read_text(out / "labels.jsonl").find('\n')));
    if (k == 1) {
      const fs::path first = fs::temp_directory_path() / "enclose_tiny_0";
      EXPECT_EQ(read_text(first / "images/000001.png"), read_text(out / "images/000001.png"));
    }
  }
  EXPECT_EQ(labels[0], labels[1]);
}

TEST(Render, ScenarioCameraImagesAtATime) {
  const fs::path out = fs::temp_directory_path() / "enclose_render_cli";
  fs::remove_all(out);
  const Result r = run_cli("render " + std::string(ENCLOSE_SOURCE_DIR) +
                           "/datasets/scenarios/paper_gazebo.yaml --time 5 --out '" + out.string() + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  for (int i = 1; i <= 5; ++i) EXPECT_TRUE(fs::exists(out / ("camera_" + std::to_string(i) + ".png")));
  std::ifstream f(out / "labels.jsonl");
  std::string header, first;
  std::getline(f, header);
  std::getline(f, first);
  const auto rec = nlohmann::json::parse(first);
  // The pan tracks the target: its centre lies on the optical axis.
  EXPECT_LT(std::abs(rec["truth"]["phi_C"].get<double>()), 1e-9);
  EXPECT_GT(rec["truth"]["beta"].get<double>(), 0.1);
  EXPECT_EQ(rec["params"]["robot"].get<int>(), 1);
}

// Robot numbers are 1-based on every subcommand: --robot 2 is camera_2.png, the second
// robot's camera; the scenario's last robot is 5, and 6 is refused naming the range.
TEST(Render, RobotNumbersAreOneBased) {
  const fs::path out = fs::temp_directory_path() / "enclose_render_one_robot";
  fs::remove_all(out);
  const std::string scenario = std::string(ENCLOSE_SOURCE_DIR) + "/datasets/scenarios/paper_gazebo.yaml";
  const Result r = run_cli("render " + scenario + " --robot 2 --out '" + out.string() + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::exists(out / "camera_2.png"));
  EXPECT_FALSE(fs::exists(out / "camera_1.png"));
  EXPECT_FALSE(fs::exists(out / "camera_0.png"));
  std::ifstream f(out / "labels.jsonl");
  std::string header, first;
  std::getline(f, header);
  std::getline(f, first);
  EXPECT_EQ(nlohmann::json::parse(first)["params"]["robot"].get<int>(), 2);
  const Result bad = run_cli("render " + scenario + " --robot 6 --out '" + out.string() + "'");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("--robot = 6: the scenario has robots 1..5"), std::string::npos) << bad.err;
}

}  // namespace

#include "enclose/sim/image_set.hpp"

namespace {

// A spec is made one image at a time: the streamed images are expand_image_set's, in
// its order, each the same however many come before it (its own seed), and the count
// is known without making any.
TEST(ImageSetSpec, StreamedImagesAreTheExpandedOnesAndCountedWithoutMaking) {
  const enclose::sim::ImageSetSpec spec =
      enclose::sim::load_image_set_spec(std::string(ENCLOSE_SOURCE_DIR) + "/datasets/image_sets/edges_small.yaml");
  const std::vector<enclose::sim::ImageItem> all = enclose::sim::expand_image_set(spec);
  EXPECT_EQ(enclose::sim::image_set_size(spec), all.size());
  std::size_t seen = 0;
  enclose::sim::for_each_image_item(spec, 7, [&](std::size_t i, const enclose::sim::ImageItem& item) {
    EXPECT_EQ(i, seen++);
    EXPECT_EQ(item.group, all[i].group);
    EXPECT_EQ(item.seed, all[i].seed);
    EXPECT_EQ(item.params.dump(), all[i].params.dump());
    EXPECT_TRUE(item.scene.camera.T_WC.isApprox(all[i].scene.camera.T_WC, 0));
    return true;
  });
  EXPECT_EQ(seen, 7u);
  // Stopping early is honoured.
  seen = 0;
  enclose::sim::for_each_image_item(spec, 100, [&](std::size_t, const enclose::sim::ImageItem&) { return ++seen < 3; });
  EXPECT_EQ(seen, 3u);
  // A spec of a billion images is counted, not expanded.
  enclose::sim::ImageSetSpec huge = spec;
  huge.groups.resize(1);
  huge.groups[0].distance.assign(1000, 4.0);
  huge.groups[0].noise.assign(100, 0.0);
  huge.groups[0].count = 10000;
  EXPECT_EQ(enclose::sim::image_set_size(huge), 1000u * 100u * 10000u * huge.groups[0].image_offset.size() *
                                                    huge.groups[0].tilt.size() * huge.groups[0].camera_height.size() *
                                                    huge.groups[0].blur.size() * huge.groups[0].motion_blur.size() *
                                                    huge.groups[0].lighting.size() * huge.groups[0].occluders.size() *
                                                    huge.groups[0].robots_in_view.size());
}

}  // namespace
