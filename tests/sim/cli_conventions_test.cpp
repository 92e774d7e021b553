// What every subcommand shares, driven through the real CLI: -q and -v, the --out
// default, defaults in --help, and `enclose plot` with its interpreter rules.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/videoio.hpp>

#include "cli_runner.hpp"
#include "source_paths.hpp"

namespace {

namespace fs = std::filesystem;

struct Output {
  int code;
  std::string out, err;
};

// `enclose ARGS` run in folder `cwd`, with `env` (VAR=VALUE ...) before it; both streams kept.
Output run_in(const fs::path& cwd, const std::string& args, const std::string& env = "") {
  const fs::path o = cwd / ".stdout", e = cwd / ".stderr";
  const std::string cmd = "cd '" + cwd.string() + "' && " + env + " " + ENCLOSE_CLI + " " + args + " >'" + o.string() +
                          "' 2>'" + e.string() + "'";
  const int status = std::system(cmd.c_str());
  Output r{WEXITSTATUS(status), enclose::testing::read_text(o), enclose::testing::read_text(e)};
  fs::remove(o);
  fs::remove(e);
  return r;
}

using enclose::testing::kSourceDir;

TEST(CliConventions, QuietPrintsNothingAndVerboseSaysWhatIsWritten) {
  const fs::path dir = enclose::testing::fresh_temp_dir("cli_qv");
  const std::string run = "run " + kSourceDir + "/datasets/scenarios/paper_matlab.yaml --duration 2 --no-plots --out r";
  const Output normal = run_in(dir, run);
  ASSERT_EQ(normal.code, 0) << normal.err;
  EXPECT_NE(normal.out.find("safety     kept"), std::string::npos);
  const Output quiet = run_in(dir, run + " -q");
  EXPECT_EQ(quiet.code, 0);
  EXPECT_EQ(quiet.out, "");
  const Output verbose = run_in(dir, run + " -v");
  EXPECT_EQ(verbose.code, 0);
  EXPECT_NE(verbose.err.find("enclose: writing " + (dir / "r" / "summary.json").string()), std::string::npos)
      << verbose.err;
  // Both at once is a usage error; every subcommand has them.
  EXPECT_EQ(run_in(dir, run + " -q -v").code, 2);
  for (const char* sub : {"render", "dataset make", "edge-bench", "footage make", "replay", "sweep", "plot"}) {
    const Output help = run_in(dir, std::string(sub) + " --help");
    EXPECT_NE(help.out.find("-q,--quiet"), std::string::npos) << sub;
    EXPECT_NE(help.out.find("-v,--verbose"), std::string::npos) << sub;
  }
}

TEST(CliConventions, OutDefaultsToRunsSlashTheInputsName) {
  const fs::path dir = enclose::testing::fresh_temp_dir("cli_out");
  const Output run =
      run_in(dir, "run " + kSourceDir + "/datasets/scenarios/paper_matlab.yaml --duration 1 --no-plots -q");
  ASSERT_EQ(run.code, 0) << run.err;
  EXPECT_TRUE(fs::exists(dir / "runs" / "paper_matlab" / "summary.json"));
  const Output render = run_in(dir, "render " + kSourceDir + "/datasets/scenarios/paper_gazebo.yaml --robot 1 -q");
  ASSERT_EQ(render.code, 0) << render.err;
  EXPECT_TRUE(fs::exists(dir / "runs" / "paper_gazebo_render" / "camera_1.png"));
  const Output bench =
      run_in(dir, "edge-bench " + kSourceDir + "/datasets/image_sets/edges_small --edge-method area --no-plots -q");
  ASSERT_EQ(bench.code, 0) << bench.err;
  EXPECT_TRUE(fs::exists(dir / "runs" / "edges_small_edge_bench" / "results.csv"));
}

TEST(CliConventions, FailOnViolationExitsThreeOnlyWhenAConstraintWasCrossed) {
  const fs::path dir = enclose::testing::fresh_temp_dir("cli_violation");
  const std::string run =
      "run " + kSourceDir + "/datasets/scenarios/paper_matlab.yaml --no-plots -q --out r --duration 20";
  // Robots held to 5 cm/s cannot keep the formation's funnels.
  const Output slow = run_in(dir, run + " --set robots.max_speed=0.05 --fail-on-violation");
  EXPECT_EQ(slow.code, 3) << slow.err;
  EXPECT_NE(slow.err.find("(--fail-on-violation): exit 3"), std::string::npos);
  EXPECT_TRUE(fs::exists(dir / "r" / "summary.json"));
  EXPECT_EQ(run_in(dir, run + " --set robots.max_speed=0.05").code, 0);  // a result, not a failure
  EXPECT_EQ(run_in(dir, run + " --fail-on-violation").code, 0);          // the paper's run keeps them
}

// The video takes every k-th camera frame (k = control_rate / --video-fps), in H.264, and
// draws its camera tiles itself: the loop's cameras render only where perception reads,
// and the measurements are the same with any video rate or none.
TEST(CliConventions, TheVideoAtItsOwnRateLeavesTheMeasurementsAlone) {
  const fs::path dir = enclose::testing::fresh_temp_dir("cli_video");
  const std::string run =
      "run " + kSourceDir + "/datasets/scenarios/paper_matlab_vision.yaml --duration 2 --no-plots -q";
  ASSERT_EQ(run_in(dir, run + " --no-video --out none").code, 0);
  ASSERT_EQ(run_in(dir, run + " --out ten").code, 0);  // the default, 10 fps
  ASSERT_EQ(run_in(dir, run + " --video-fps 30 --out thirty").code, 0);
  const std::string measured = enclose::testing::read_text(dir / "none" / "vision.csv");
  ASSERT_GT(measured.size(), 1000u);
  EXPECT_EQ(enclose::testing::read_text(dir / "ten" / "vision.csv"), measured);
  EXPECT_EQ(enclose::testing::read_text(dir / "thirty" / "vision.csv"), measured);
  EXPECT_EQ(enclose::testing::read_text(dir / "ten" / "trajectory.csv"),
            enclose::testing::read_text(dir / "none" / "trajectory.csv"));
  const long camera_frames = std::count(measured.begin(), measured.end(), '\n') - 1;  // rows: robots x frames
  const long per_robot = camera_frames / 5;
  for (const auto& [name, every] : {std::pair<const char*, long>{"ten", 3}, {"thirty", 1}}) {
    cv::VideoCapture video((dir / name / "video.mp4").string(), cv::CAP_FFMPEG);
    ASSERT_TRUE(video.isOpened()) << name;
    EXPECT_EQ(static_cast<long>(video.get(cv::CAP_PROP_FRAME_COUNT)), (per_robot + every - 1) / every) << name;
    const int fourcc = static_cast<int>(video.get(cv::CAP_PROP_FOURCC));
    EXPECT_EQ(std::string({char(fourcc & 255), char((fourcc >> 8) & 255), char((fourcc >> 16) & 255),
                           char((fourcc >> 24) & 255)}),
              "avc1")
        << name;
  }
}

// The video's camera tiles are drawn in a process of their own (tools/tile_process.hpp):
// the same frames as drawn in the run's own process (ENCLOSE_VIDEO_TILES=here), and no
// warning that it could not be started.
TEST(CliConventions, TheVideoTilesOwnProcessDrawsWhatTheRunWouldHave) {
  const fs::path dir = enclose::testing::fresh_temp_dir("cli_video_tiles");
  const std::string run =
      "run " + kSourceDir + "/datasets/scenarios/paper_matlab_vision.yaml --duration 2 --no-plots -q";
  const Output own = run_in(dir, run + " --out own");
  ASSERT_EQ(own.code, 0) << own.err;
  EXPECT_EQ(own.err, "");
  const Output here = run_in(dir, run + " --out here", "ENCLOSE_VIDEO_TILES=here");
  ASSERT_EQ(here.code, 0) << here.err;
  cv::VideoCapture a((dir / "own" / "video.mp4").string(), cv::CAP_FFMPEG);
  cv::VideoCapture b((dir / "here" / "video.mp4").string(), cv::CAP_FFMPEG);
  ASSERT_TRUE(a.isOpened() && b.isOpened());
  int frames = 0;
  for (cv::Mat fa, fb; a.read(fa);) {
    ASSERT_TRUE(b.read(fb)) << "frame " << frames;
    EXPECT_EQ(cv::norm(fa, fb, cv::NORM_INF), 0.0) << "frame " << frames;
    ++frames;
  }
  EXPECT_EQ(frames, 20);  // 2 s at 10 fps
  EXPECT_EQ(enclose::testing::read_text(dir / "own" / "vision.csv"),
            enclose::testing::read_text(dir / "here" / "vision.csv"));
}

// Two of the five cameras' region frames are drawn by a second render process
// (tools/render_process.hpp), in parallel with the loop's own: byte for byte the frames
// the loop would have drawn, so the run is the same as with every frame drawn in the run's
// own process (ENCLOSE_LOOP_RENDER=here).
TEST(CliConventions, TheSecondRenderProcessDrawsTheLoopsOwnFrames) {
  const fs::path dir = enclose::testing::fresh_temp_dir("cli_frames");
  const std::string run =
      "run " + kSourceDir + "/datasets/scenarios/paper_gazebo_vision.yaml --duration 3 --no-plots --no-video -q";
  const Output both = run_in(dir, run + " --out both");
  ASSERT_EQ(both.code, 0) << both.err;
  EXPECT_EQ(both.err, "");
  ASSERT_EQ(run_in(dir, run + " --out here", "ENCLOSE_LOOP_RENDER=here").code, 0);
  const std::string measured = enclose::testing::read_text(dir / "here" / "vision.csv");
  ASSERT_GT(measured.size(), 1000u);
  EXPECT_EQ(enclose::testing::read_text(dir / "both" / "vision.csv"), measured);
  EXPECT_EQ(enclose::testing::read_text(dir / "both" / "trajectory.csv"),
            enclose::testing::read_text(dir / "here" / "trajectory.csv"));
  auto remote = [&](const char* name) {
    const nlohmann::json s = nlohmann::json::parse(enclose::testing::read_text(dir / name / "summary.json"));
    return s["vision"]["time_split"]["images_rendered_by_a_second_process"].get<long>();
  };
  EXPECT_GT(remote("both"), 170);  // 2 of 5 cameras x 90 frames, less their whole ones (178 measured)
  EXPECT_EQ(remote("here"), 0);
}

// The MP4 is fragmented (a fragment per 2 s key frame): a run killed outright, with no
// chance to write a trailer, still leaves a video that plays up to its last fragment.
TEST(CliConventions, AVideoKilledMidwayStillPlays) {
  const fs::path dir = enclose::testing::fresh_temp_dir("cli_video_kill");
  const std::string script =
      "cd '" + dir.string() + "' && (" + ENCLOSE_CLI + " run " + kSourceDir +
      "/datasets/scenarios/paper_matlab_vision.yaml --out k -q --no-plots & pid=$!; "
      "for i in $(seq 1200); do s=$(stat -c%s k/video.mp4 2>/dev/null || echo 0); [ \"$s\" -gt 400000 ] && break; "
      "sleep 0.05; done; kill -9 $pid; wait $pid; echo $? > status)";
  ASSERT_EQ(std::system(script.c_str()), 0);
  ASSERT_EQ(enclose::testing::read_text(dir / "status"), "137\n") << "the run ended before it was killed";
  cv::VideoCapture video((dir / "k" / "video.mp4").string(), cv::CAP_FFMPEG);
  ASSERT_TRUE(video.isOpened());
  cv::Mat frame;
  int frames = 0;
  while (video.read(frame)) {
    ASSERT_EQ(frame.size(), cv::Size(1440, 480));
    ++frames;
  }
  EXPECT_GE(frames, 20);  // at least one whole fragment (2 s at 10 fps)
}

TEST(CliConventions, HelpShowsEveryDefault) {
  const fs::path dir = enclose::testing::fresh_temp_dir("cli_help");
  EXPECT_NE(run_in(dir, "edge-bench --help").out.find("=tags"), std::string::npos);
  EXPECT_NE(run_in(dir, "footage make --help").out.find("=30"), std::string::npos);
}

// Every number option of every subcommand (as --help lists them: INT or FLOAT), given a
// value out of any range, a word and an overflow: exit 2 with one line naming the option
// and the value in the project's words, never CLI11's own text (its ranges printed the
// type's limits, a 300-digit double, for --bench 0, --seed -1, --max-parallel -1).
TEST(CliConventions, EveryNumberOptionRefusesBadValuesInTheProjectsWords) {
  const fs::path dir = enclose::testing::fresh_temp_dir("cli_numbers");
  const std::vector<std::pair<std::string, std::string>> commands = {
      {"run", "none.yaml"},          {"render", "none.yaml"}, {"dataset make", "none.yaml"}, {"edge-bench", "none"},
      {"footage make", "none.yaml"}, {"replay", "none.mp4"},  {"sweep", "none.yaml"}};
  int options = 0;
  for (const auto& [sub, positional] : commands) {
    std::istringstream help(run_in(dir, sub + " --help").out);
    for (std::string line; std::getline(help, line);) {
      std::istringstream words(line);
      std::string name, type;
      words >> name >> type;
      if (name.rfind("-j,", 0) == 0) name = name.substr(3);
      if (name.rfind("--", 0) != 0 || (type.rfind("INT", 0) != 0 && type.rfind("FLOAT", 0) != 0)) continue;
      ++options;
      const bool integer = type.rfind("INT", 0) == 0;
      for (const std::string& value :
           {std::string("-1"), std::string("abc"), std::string(integer ? "99999999999999999999" : "1e400")}) {
        const Output r = run_in(dir, sub + " " + positional + " " + name + "=" + value);
        const std::string what = sub + " " + name + "=" + value + ": " + r.err;
        EXPECT_EQ(r.code, 2) << what;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << what;
        EXPECT_NE(r.err.find(name + ": '" + value + "' is "), std::string::npos) << what;
        for (const char* library : {"Value ", "not in range", "Could not convert", "std::"})
          EXPECT_EQ(r.err.find(library), std::string::npos) << what;
        EXPECT_EQ(r.err.find("0000000000000000"), std::string::npos) << what;
      }
    }
  }
  EXPECT_GE(options, 24);  // measured: 24
}

TEST(CliConventions, AnOptionOfTheOtherSweepBackendIsRefused) {
  const fs::path dir = enclose::testing::fresh_temp_dir("cli_backends");
  const std::string sweep = "sweep " + kSourceDir + "/datasets/sweeps/" + "none.yaml --out s ";
  for (const char* option : {"--slurm-option=--partition=debug", "--max-parallel 2", "--wait", "--wait-timeout 5"}) {
    const Output r = run_in(dir, sweep + option);
    EXPECT_EQ(r.code, 2) << option;
    const std::string name = std::string(option).substr(0, std::string(option).find_first_of(" ="));
    EXPECT_NE(r.err.find(name + ": an option of the slurm backend; this sweep runs on --backend local"),
              std::string::npos)
        << r.err;
  }
  const Output jobs = run_in(dir, sweep + "--backend slurm --jobs 2");
  EXPECT_EQ(jobs.code, 2);
  EXPECT_NE(jobs.err.find("--jobs: an option of the local backend"), std::string::npos) << jobs.err;
  EXPECT_FALSE(fs::exists(dir / "s"));  // refused before anything is written
}

TEST(CliConventions, PlotRedrawsARunAndSaysWhatIsMissing) {
  const fs::path dir = enclose::testing::fresh_temp_dir("cli_plot");
  ASSERT_EQ(
      run_in(dir, "run " + kSourceDir + "/datasets/scenarios/paper_matlab.yaml --duration 2 --no-plots -q --out r")
          .code,
      0);
  EXPECT_FALSE(fs::exists(dir / "r" / "errors.png"));
  const std::string page_before = enclose::testing::read_text(dir / "r" / "report.html");
  EXPECT_EQ(page_before.find("data:image/png"), std::string::npos);
  EXPECT_NE(page_before.find("none drawn"), std::string::npos);
  const Output plot = run_in(dir, "plot r");
  ASSERT_EQ(plot.code, 0) << plot.err;
  for (const char* png : {"errors.png", "inputs.png", "trajectories.png"}) EXPECT_TRUE(fs::exists(dir / "r" / png));
  // The page is drawn again around the new figures, its table and texts as they were.
  const std::string page_after = enclose::testing::read_text(dir / "r" / "report.html");
  std::size_t figures = 0;
  for (std::size_t at = 0; (at = page_after.find("data:image/png", at)) != std::string::npos; ++at) ++figures;
  EXPECT_EQ(figures, 3u);
  EXPECT_EQ(page_after.find("none drawn"), std::string::npos);
  for (const char* kept : {"<title>enclose run: paper_matlab</title>", "safety bounds (7), (11)", "Resolved config"})
    EXPECT_NE(page_after.find(kept), std::string::npos) << kept;
  // An interpreter without matplotlib: a clear message and exit 1, the folder untouched.
  const Output no_mpl = run_in(dir, "plot r", "ENCLOSE_PYTHON=/bin/false");
  EXPECT_EQ(no_mpl.code, 1);
  EXPECT_EQ(no_mpl.err,
            "enclose: error: ENCLOSE_PYTHON = '/bin/false' has no matplotlib (its pip install matplotlib, or apt-get "
            "install python3-matplotlib and unset ENCLOSE_PYTHON)\n");
  // A folder no command wrote is an input error.
  const Output empty = run_in(dir, "plot .");
  EXPECT_EQ(empty.code, 2);
  EXPECT_NE(empty.err.find("not a folder of enclose run, replay, edge-bench, budget or sweep"), std::string::npos);
}

}  // namespace
