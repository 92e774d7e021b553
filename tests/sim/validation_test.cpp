// Every validation rule of the scenario format, fed through the real CLI: the
// run must stop before any work with exit code 2 and one line on stderr naming
// the file, the key, the value and the rule.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "enclose/io/calibration.hpp"
#include "enclose/sim/scenario.hpp"
#include "enclose/sim/vision_readers.hpp"
#include "cli_runner.hpp"
#include "source_paths.hpp"

namespace {

namespace fs = std::filesystem;

using enclose::testing::read_text;

const std::string& matlab_text() {
  static const std::string t = read_text(enclose::testing::scenario_path("paper_matlab"));
  return t;
}

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto pos = text.find(from);
  EXPECT_NE(pos, std::string::npos) << "test bug: '" << from << "' not in the base scenario";
  if (pos != std::string::npos) text.replace(pos, from.size(), to);
  return text;
}

struct ScenarioRunResult {
  int exit_code;
  std::string err;
};

ScenarioRunResult run_scenario_text(const std::string& yaml, const std::string& out_dir = "") {
  const fs::path dir = fs::temp_directory_path() / ("enclose_validation_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path file = dir / "bad.yaml";
  std::ofstream(file) << yaml;
  const fs::path err = dir / "stderr.txt";
  const std::string cmd = std::string(ENCLOSE_CLI) + " run '" + file.string() + "' --no-plots -q --out '" +
                          (out_dir.empty() ? (dir / "out").string() : out_dir) + "' 2>'" + err.string() +
                          "' >/dev/null";
  const int status = std::system(cmd.c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, read_text(err.string())};
}

struct Rule {
  const char* name;
  std::string yaml;
  std::vector<std::string> expect;  // substrings of the one-line message
};

std::vector<Rule> rules() {
  const std::string& b = matlab_text();
  const std::string two_robots =
      replaced(replaced(replaced(b, "    - {pose: [-1.2, 4.8, pi/12]}\n", ""), "    - {pose: [-2.3, 1, pi/3]}\n", ""),
               "    - {pose: [-2.2, -3, 2*pi/3]}\n", "");
  return {
      {"OneRobot", replaced(two_robots, "    - {pose: [2, 3, 0]}\n", ""), {"robots.list", "1 robot(s)", "n >= 2"}},
      {"ZeroSensorOffsetWithoutHeadingLoop",
       replaced(replaced(b, "sensor_offset: 0.2", "sensor_offset: 0"), "wbar: 0.5", "wbar: 0.5\n  heading_loop: false"),
       {"controller.heading_loop", "false", "sensor_offset: 0", "Remark 6"}},
      {"ZeroSensorOffsetHeadingOutsideItsFunnel",
       replaced(b, "sensor_offset: 0.2", "sensor_offset: 0"),
       {"robots.list[3].pose", "robot 4", "e_theta(0)", "outside", "theta_des(0)", "Remark 6"}},
      {"HeadingFunnelAbovePiOver2",
       replaced(replaced(b, "sensor_offset: 0.2", "sensor_offset: 0"), "  alpha: {final: 0.012, rate: 0.3}\n",
                "  alpha: {final: 0.012, rate: 0.3}\n  theta: {initial: 1.6, final: 0.1}\n"),
       {"funnels.theta.initial", "1.6", "pi/2"}},
      {"HeadingFunnelFinalAboveInitial",
       replaced(replaced(b, "sensor_offset: 0.2", "sensor_offset: 0"), "  alpha: {final: 0.012, rate: 0.3}\n",
                "  alpha: {final: 0.012, rate: 0.3}\n  theta: {initial: 1.0, final: 1.2}\n"),
       {"funnels.theta.final", "1.2", "non-increasing"}},
      {"HeadingFunnelWithoutHeadingLoop",
       replaced(b, "  alpha: {final: 0.012, rate: 0.3}\n",
                "  alpha: {final: 0.012, rate: 0.3}\n  theta: {final: 0.1}\n"),
       {"funnels.theta", "only with the heading loop"}},
      {"HeadingLoopWithPositionLaw",
       replaced(replaced(b, "law: bearing", "law: position\n  heading_loop: true"), "beta: {final: 0.005, rate: 0.3}\n",
                ""),
       {"controller.heading_loop", "bearing"}},
      {"ZeroHeadingGain", replaced(b, "gains: {sigma: 0.1}", "gains: {k3: 0}"), {"robots.list[0].gains.k3", "> 0"}},
      {"HeadingSubstepsWithoutHeadingLoop",
       replaced(b, "  output_rate: 20", "  output_rate: 20\n  heading_substeps: 10"),
       {"simulation.heading_substeps", "only with the heading loop"}},
      {"BetaMaxAbovePiOver2", replaced(b, "max: pi/6}", "max: 1.6}"), {"robots.list[0].beta.max", "1.6", "pi/2"}},
      {"BetaDesOutsideBounds",
       replaced(b, "desired: pi/9", "desired: pi/5"),
       {"robots.list[0].beta", "beta_min < beta_des < beta_max"}},
      {"AlphaDesOutsideBounds",
       replaced(b, "desired: 2*pi/5", "desired: 0.4"),
       {"robots.list[0].alpha", "alpha_min < alpha_des < alpha_max"}},
      {"ClosingPairLowerBoundNotPositive",
       replaced(b, "max: 11*pi/24}", "max: 0.55*pi}"),
       {"alpha_{n,1}", "not positive"}},
      {"FunnelFinalNotPositive", replaced(b, "beta: {final: 0.005", "beta: {final: 0"), {"funnels.beta.final", "> 0"}},
      {"FunnelGrowing",
       replaced(b, "rate: 0.3}\n  alpha", "rate: -0.3}\n  alpha"),
       {"funnels.beta.rate", "-0.3", "may not grow"}},
      {"FunnelOutsideSafety",
       replaced(b, "beta: {final: 0.005, rate: 0.3}", "beta: {final: 0.005, rate: 0.3, initial_upper: 0.5}"),
       {"funnels.beta.initial_upper", "0.5", "safety bound"}},
      {"FunnelFinalAboveInitial",
       replaced(b, "alpha: {final: 0.012", "alpha: {final: 0.5"),
       {"funnels.alpha.final", "0.5", "non-increasing"}},
      {"Assumption1Beta",
       replaced(b, "- {pose: [2, 3, 0]}", "- {pose: [9, 9, 0]}"),
       {"robots.list[1].pose", "robot 2", "beta(0)", "outside", "by", "Assumption 1"}},
      {"Assumption1Alpha",
       replaced(b, "- {pose: [2, 3, 0]}", "- {pose: [3.5, 0.5, 0]}"),
       {"pair (1,2)", "alpha(0)", "outside", "Assumption 1"}},
      {"WrongDirection", replaced(b, "direction: -1", "direction: 1"), {"pair (1,2)", "Assumption 1", "s = 1"}},
      {"DirectionMissing", replaced(b, "direction: -1\n", ""), {"direction", "missing"}},
      {"NegativeGain", replaced(b, "gains: {k1: 2,", "gains: {k1: -2,"), {"robots.defaults.gains.k1", "-2", "> 0"}},
      {"ZeroGamma", replaced(b, "gains: {sigma: 0.1}", "gains: {gamma: 0}"), {"robots.list[0].gains.gamma", "> 0"}},
      {"NegativeEps", replaced(b, "eps: 0.01", "eps: -0.01"), {"controller.eps", "> 0"}},
      {"UnknownTopLevelKey", b + "duraton: 5\n", {"duraton", "unknown key"}},
      {"UnknownNestedKey",
       replaced(b, "gains: {k1: 2,", "gains: {kl: 1, k1: 2,"),
       {"robots.defaults.gains.kl", "unknown key", "k1, k2, k3, gamma, sigma"}},
      {"NaNValue", replaced(b, "wbar: 0.5", "wbar: .nan"), {"controller.wbar", "nan"}},
      {"WrongType", replaced(b, "duration: 60", "duration: [60]"), {"duration", "must be a number"}},
      {"WrongTypeBool", replaced(b, "precision: true", "precision: maybe"), {"controller.precision", "true or false"}},
      {"PoseWrongLength",
       replaced(b, "- {pose: [2, 3, 0]}", "- {pose: [2, 3]}"),
       {"robots.list[1].pose", "list of 3 numbers"}},
      {"DriverWithAlpha",
       replaced(b, "- {pose: [-2.2, -3, 2*pi/3]}", "- {pose: [-2.2, -3, 2*pi/3], alpha: {max: 1}}"),
       {"robots.list[4].alpha", "driver"}},
      {"UnknownMotion", replaced(b, "type: sine_drift", "type: zigzag"), {"target.motion.type", "zigzag"}},
      {"NoiseInContinuousMode",
       replaced(b, "  source: ideal", "  source: ideal\n  noise: {phi_std: 0.01}"),
       {"measurement.noise", "sampled"}},
      {"NegativeNoise",
       replaced(replaced(b, "  source: ideal", "  source: ideal\n  noise: {beta_std: -1}"), "mode: continuous",
                "mode: sampled"),
       {"measurement.noise.beta_std", "-1", ">= 0"}},
      {"NegativeDuration", replaced(b, "duration: 60", "duration: -1"), {"duration", "-1", "> 0"}},
      {"NotYaml", "robots: [unclosed\n", {"not valid YAML"}},
  };
}

class ValidationTest : public ::testing::TestWithParam<Rule> {};

TEST_P(ValidationTest, OneLineErrorAndExitCode2) {
  const Rule& rule = GetParam();
  const ScenarioRunResult r = run_scenario_text(rule.yaml);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  ASSERT_FALSE(r.err.empty());
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;  // exactly one line
  EXPECT_NE(r.err.find("bad.yaml"), std::string::npos) << r.err;        // names the file
  for (const std::string& s : rule.expect)
    EXPECT_NE(r.err.find(s), std::string::npos) << "'" << s << "' not in: " << r.err;
}

INSTANTIATE_TEST_SUITE_P(EveryRule, ValidationTest, ::testing::ValuesIn(rules()),
                         [](const ::testing::TestParamInfo<Rule>& param_info) {
                           return std::string(param_info.param.name);
                         });

// Every number option is checked where it enters: whole, finite and in range, or a
// one-line error naming the option, exit 2, before any work.
struct OptionCase {
  const char* name;
  std::string args;
  std::string option;
};

class OptionValidation : public ::testing::TestWithParam<OptionCase> {};

TEST_P(OptionValidation, OneLineErrorNamingTheOptionAndExitCode2) {
  const OptionCase& c = GetParam();
  const fs::path dir = fs::temp_directory_path() / ("enclose_options_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path err = dir / "stderr.txt";
  const std::string cmd = std::string(ENCLOSE_CLI) + " " + c.args + " 2>'" + err.string() + "' >/dev/null";
  const int status = std::system(cmd.c_str());
  const std::string message = read_text(err.string());
  EXPECT_EQ(WEXITSTATUS(status), 2) << message;
  EXPECT_EQ(std::count(message.begin(), message.end(), '\n'), 1) << message;
  EXPECT_NE(message.find(c.option), std::string::npos) << message;
}

std::string in_source(const std::string& p) { return std::string(ENCLOSE_SOURCE_DIR) + "/" + p; }

INSTANTIATE_TEST_SUITE_P(
    EveryNumberOption, OptionValidation,
    ::testing::Values(
        OptionCase{"RunDurationNegative", "run " + in_source("datasets/scenarios/paper_matlab.yaml") + " --duration -1",
                   "--duration"},
        OptionCase{"RunDurationZero", "run " + in_source("datasets/scenarios/paper_matlab.yaml") + " --duration 0",
                   "--duration"},
        OptionCase{"RunDurationNaN", "run " + in_source("datasets/scenarios/paper_matlab.yaml") + " --duration nan",
                   "--duration"},
        OptionCase{"RunDurationInf", "run " + in_source("datasets/scenarios/paper_matlab.yaml") + " --duration inf",
                   "--duration"},
        OptionCase{"RunDurationJunk",
                   "run " + in_source("datasets/scenarios/paper_matlab.yaml") + " --duration 0.1junk", "--duration"},
        OptionCase{"RunRtolNegative", "run " + in_source("datasets/scenarios/paper_matlab.yaml") + " --rtol -1",
                   "--rtol"},
        OptionCase{"RunRtolNaN", "run " + in_source("datasets/scenarios/paper_matlab.yaml") + " --rtol nan", "--rtol"},
        OptionCase{"RunSeedNegative", "run " + in_source("datasets/scenarios/paper_matlab.yaml") + " --seed -3",
                   "--seed"},
        OptionCase{"RenderTimeNaN", "render --time nan --out /tmp/x", "--time"},
        OptionCase{"RenderRobotNegative", "render --robot -2 --out /tmp/x", "--robot"},
        OptionCase{"FootageFpsHuge", "footage make --fps 1e9 --out /tmp/x", "--fps"},
        OptionCase{"FootageDurationInf", "footage make --duration inf --out /tmp/x", "--duration"},
        OptionCase{"FootageRobotZero", "footage make --robot 0 --out /tmp/x", "--robot"},
        OptionCase{"ReplayTargetRadiusNaN", "replay x.mp4 --calib c.yaml --target-radius nan", "--target-radius"},
        OptionCase{"ReplayFpsNegative", "replay x.mp4 --calib c.yaml --fps -30", "--fps"},
        OptionCase{"EdgeBenchTargetRadiusNegative", "edge-bench some_set --target-radius -1", "--target-radius"},
        OptionCase{"DatasetLimitZero", "dataset make spec.yaml --out /tmp/x --limit 0", "--limit"},
        OptionCase{"SweepJobsZero", "sweep s.yaml --jobs 0", "--jobs"}),
    [](const ::testing::TestParamInfo<OptionCase>& p) { return std::string(p.param.name); });

TEST(Cli, VersionNamesTheBuild) {
  const fs::path out = fs::temp_directory_path() / ("enclose_version_" + std::to_string(::getpid()) + ".txt");
  const int status = std::system((std::string(ENCLOSE_CLI) + " --version >'" + out.string() + "'").c_str());
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_EQ(read_text(out.string()).rfind("enclose 0.", 0), 0u) << read_text(out.string());
}

TEST(Cli, MissingScenarioFileAndMissingOutputParent) {
  const std::string cmd = std::string(ENCLOSE_CLI) + " run /nonexistent/x.yaml -q --no-plots 2>/dev/null";
  const int s1 = std::system(cmd.c_str());
  EXPECT_EQ(WEXITSTATUS(s1), 2);
  const ScenarioRunResult r = run_scenario_text(matlab_text(), "/nonexistent/dir/out");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("does not exist"), std::string::npos) << r.err;
}

TEST(Cli, AGoodScenarioRunsAndWritesItsRunFolder) {
  const fs::path out = fs::temp_directory_path() / ("enclose_run_" + std::to_string(::getpid()));
  fs::remove_all(out);
  const std::string cmd = std::string(ENCLOSE_CLI) + " run " + ENCLOSE_SOURCE_DIR +
                          "/datasets/scenarios/paper_matlab.yaml --duration 2 --no-plots -q --out '" + out.string() +
                          "'";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  for (const char* f : {"config.yaml", "trajectory.csv", "summary.json"}) EXPECT_TRUE(fs::exists(out / f)) << f;
  const std::string summary = read_text((out / "summary.json").string());
  EXPECT_NE(summary.find("\"violated_safety\": false"), std::string::npos);
  EXPECT_NE(summary.find("\"duration_s\": 2.0"), std::string::npos);
}

}  // namespace

// The simulation core reads YAML only: a scenario's camera.calibration is read through the
// FileReaders the program passes (the vision layer's read it with enclose::io), and a
// program without them is told so by name, not handed a wrong camera.
TEST(FileReaders, ACalibrationFileIsReadByTheVisionLayersReadersAndRefusedWithoutThem) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "enclose_file_readers_test";
  std::filesystem::create_directories(dir);
  enclose::perception::CameraModel camera;
  camera.intrinsics = {800, 600, 330.5, 331.25, 401.5, 297.75};
  { std::ofstream(dir / "cam.yaml") << enclose::io::ros_camera_info_yaml(camera, "cam"); }
  std::ifstream in(std::string(ENCLOSE_SOURCE_DIR) + "/datasets/scenarios/paper_matlab_vision.yaml");
  std::stringstream text;
  text << in.rdbuf();
  std::string yaml = text.str();
  const std::string old_camera = "camera: {width: 640, height: 480, hfov: 90 deg,";
  ASSERT_NE(yaml.find(old_camera), std::string::npos);
  yaml.replace(yaml.find(old_camera), old_camera.size(), "camera: {calibration: cam.yaml,");
  const std::string file = (dir / "scenario.yaml").string();
  const enclose::sim::Model read = enclose::sim::parse_scenario(yaml, file, {}, enclose::sim::vision_file_readers());
  EXPECT_EQ(read.vision.mount.model.intrinsics.width, 800);
  EXPECT_EQ(read.vision.mount.model.intrinsics.fx, 330.5);
  EXPECT_EQ(read.vision.mount.model.intrinsics.cy, 297.75);
  try {
    enclose::sim::parse_scenario(yaml, file);
    ADD_FAILURE() << "a calibration file was read without a reader";
  } catch (const enclose::sim::ConfigError& e) {
    EXPECT_EQ(std::string(e.what()), file + ": camera.calibration = '" + (dir / "cam.yaml").string() +
                                         "': this program reads no calibration files (it links the simulation core "
                                         "without enclose::io): give width, height and fx, fy, cx, cy");
  }
  std::filesystem::remove_all(dir);
}
