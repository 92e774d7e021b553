// Parameter studies: --set / --seed overrides, the initial-condition generator, the
// sweep expansion and statistics, and `enclose sweep` end to end (local pool, resume,
// the folder lock, an interrupted sweep). The Slurm backend has its own test against a
// real single-node cluster (tests/sweep/slurm_cluster_test.sh).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "cli_runner.hpp"
#include "enclose/sim/scenario.hpp"
#include "enclose/sim/sweep.hpp"
#include "source_paths.hpp"

namespace enclose::sim {
namespace {

namespace fs = std::filesystem;

using enclose::testing::scenario_path;

TEST(Overrides, SetReachesKeysAndListIndicesAndIsValidatedLikeTheFile) {
  ScenarioOverrides ov;
  ov.set = {"measurement.noise.phi_std=0.001", "simulation.mode=sampled", "robots.list[2].pose=[-1.2, 4.8, pi/6]",
            "robots.list.0.gains.k1=3"};
  ov.seed = 42;
  const Model m = load_scenario(scenario_path("paper_matlab"), ov);
  EXPECT_DOUBLE_EQ(m.noise.phi_std, 0.001);
  EXPECT_EQ(m.integrator.mode, TimeMode::sampled);
  EXPECT_DOUBLE_EQ(m.robots[2].initial_pose.z(), M_PI / 6);
  EXPECT_DOUBLE_EQ(m.robots[0].law.gains.k1, 3.0);
  EXPECT_DOUBLE_EQ(m.robots[1].law.gains.k1, 2.0);
  EXPECT_EQ(m.seed, 42u);
  // The resolved config records the overrides and reads back to the same model.
  const std::string resolved = resolved_scenario_yaml(m);
  EXPECT_NE(resolved.find("--set robots.list[2].pose=[-1.2, 4.8, pi/6]"), std::string::npos);
  EXPECT_NE(resolved.find("--seed 42"), std::string::npos);
  const std::string again = resolved_scenario_yaml(parse_scenario(resolved, "resolved.yaml"));
  EXPECT_EQ(again.substr(again.find("name:")), resolved.substr(resolved.find("name:")));

  auto message = [&](const std::string& set) {
    ScenarioOverrides bad;
    bad.set = {set};
    try {
      load_scenario(scenario_path("paper_matlab"), bad);
    } catch (const ConfigError& e) { return std::string(e.what()); }
    return std::string("no error");
  };
  EXPECT_NE(message("controller.eps=-1").find("controller.eps = -1: must be > 0"), std::string::npos);
  EXPECT_NE(message("controller.eps=-1").find("(with --set/--seed)"), std::string::npos);
  EXPECT_NE(message("robots.list.7.pose=[0,0,0]").find("not an index of this list (0 to 4)"), std::string::npos);
  EXPECT_NE(message("duration.x=1").find("duration is a value"), std::string::npos);
  EXPECT_NE(message("no_equals").find("KEY.PATH=VALUE"), std::string::npos);
  EXPECT_NE(message("typo_key=1").find("unknown key"), std::string::npos);
  EXPECT_NE(message("robots.list.1.pose=[9, 9, 0]").find("Assumption 1"), std::string::npos);
}

std::string generated_scenario(const std::string& generate) {
  std::string text = enclose::testing::read_text(scenario_path("paper_matlab"));
  const auto a = text.find("  list:\n");
  const auto b = text.find("simulation:");
  text.replace(a, b - a, "  generate: " + generate + "\n");
  return text;
}

TEST(Generator, DrawsAdmissibleLayoutsReproduciblyAndReportsRejections) {
  for (const char* layout : {"ring", "random", "box"}) {
    const std::string text = generated_scenario(std::string("{count: 5, layout: ") + layout +
                                                ", radius: [2.2, 6.5], heading: random, seed: 9}");
    const Model a = parse_scenario(text, "gen.yaml");
    const Model b = parse_scenario(text, "gen.yaml");
    ASSERT_EQ(a.n(), 5) << layout;
    for (int i = 0; i < 5; ++i) EXPECT_EQ(a.robots[i].initial_pose, b.robots[i].initial_pose) << layout;
    EXPECT_GE(a.generated_rejections, 0);
    EXPECT_NE(a.generated_from.find(layout), std::string::npos);
    // The resolved config holds the drawn list: it loads back to the same robots, no generator.
    const Model c = parse_scenario(resolved_scenario_yaml(a), "resolved.yaml");
    EXPECT_TRUE(c.generated_from.empty());
    for (int i = 0; i < 5; ++i) EXPECT_EQ(c.robots[i].initial_pose, a.robots[i].initial_pose) << layout;
    // Another seed, another layout.
    ScenarioOverrides ov;
    ov.seed = 10;
    EXPECT_NE(parse_scenario(text, "gen.yaml", ov).robots[0].initial_pose, a.robots[0].initial_pose);
  }
  // Tangent headings are perpendicular to the target direction.
  const Model t =
      parse_scenario(generated_scenario("{count: 4, layout: ring, radius: [3, 3.5], heading: tangent}"), "t.yaml");
  for (const RobotSpec& r : t.robots) {
    const Eigen::Vector2d to = r.initial_pose.head<2>();  // the target starts at the origin
    EXPECT_NEAR(std::cos(r.initial_pose.z() - std::atan2(to.y(), to.x())), 0.0, 1e-9);
  }
  try {
    parse_scenario(generated_scenario("{count: 5, layout: box, radius: [20, 30]}"), "far.yaml");
    ADD_FAILURE() << "an impossible request was accepted";
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("robots.generate"), std::string::npos) << m;
    EXPECT_NE(m.find("no layout of 20000 draws met Assumption 1"), std::string::npos) << m;
    EXPECT_EQ(m.find('\n'), std::string::npos);
  }
  EXPECT_THROW(parse_scenario(generated_scenario("{count: 1, radius: [2, 3]}"), "one.yaml"), ConfigError);
  EXPECT_THROW(parse_scenario(generated_scenario("{count: 5, layout: spiral, radius: [2, 3]}"), "spiral.yaml"),
               ConfigError);
}

TEST(SweepStatistics, WilsonIntervalMatchesReferenceValues) {
  // Reference values of the score interval (Wilson 1927), z = 1.959964.
  auto [lo, hi] = wilson_interval(8, 10);
  EXPECT_NEAR(lo, 0.4901624, 1e-6);
  EXPECT_NEAR(hi, 0.9433178, 1e-6);
  std::tie(lo, hi) = wilson_interval(500, 500);
  EXPECT_NEAR(lo, 0.9923757, 1e-6);
  EXPECT_DOUBLE_EQ(hi, 1.0);
  std::tie(lo, hi) = wilson_interval(0, 20);
  EXPECT_DOUBLE_EQ(lo, 0.0);
  EXPECT_NEAR(hi, 0.1611251, 1e-6);
}

fs::path write_sweep(const fs::path& dir, const std::string& body) {
  fs::path p = dir / "study.yaml";
  std::ofstream(p) << "base: " << scenario_path("paper_matlab") << "\n" << body;
  return p;
}

TEST(SweepExpansion, GridOrderRepeatsAndDrawsAreDeterministic) {
  const fs::path dir = enclose::testing::fresh_temp_dir("expand");
  const SweepSpec spec =
      load_sweep_spec(write_sweep(dir,
                                  "grid:\n  controller.wbar: [0.4, 0.5, 0.6]\n  controller.eps: [0.01, 0.02]\n"
                                  "random:\n  robots.defaults.gains.k2: {uniform: [4, 6]}\n"
                                  "seeds: 2\n")
                          .string());
  const std::vector<SweepRun> runs = expand_sweep(spec);
  ASSERT_EQ(runs.size(), 12u);
  EXPECT_EQ(runs[0].params[0].second, "0.4");
  EXPECT_EQ(runs[0].params[1].second, "0.01");
  EXPECT_EQ(runs[2].params[1].second, "0.02");  // the last axis varies fastest
  EXPECT_EQ(runs[4].params[0].second, "0.5");
  EXPECT_EQ(runs[0].seed, 1);
  EXPECT_EQ(runs[1].seed, 2);
  EXPECT_EQ(runs[1].grid_point, 0);
  const double k2 = std::stod(runs[5].params[2].second);
  EXPECT_GE(k2, 4.0);
  EXPECT_LE(k2, 6.0);
  EXPECT_EQ(expand_sweep(spec)[5].params[2].second, runs[5].params[2].second);
  EXPECT_NE(runs[4].params[2].second, runs[5].params[2].second);
  // Bad sweep files: one line naming the key.
  auto message = [&](const std::string& body) {
    try {
      load_sweep_spec(write_sweep(dir, body).string());
    } catch (const ConfigError& e) { return std::string(e.what()); }
    return std::string("no error");
  };
  EXPECT_NE(message("grid: {controller.eps: []}\n").find("grid.controller.eps"), std::string::npos);
  EXPECT_NE(message("seeds: 2\nsamples: 3\n").find("not both"), std::string::npos);
  EXPECT_NE(message("random: {controller.eps: {uniform: [2, 1]}}\n").find("a <= b"), std::string::npos);
  EXPECT_NE(message("grid: {controller.eps: [-1]}\n").find("run 0 of the sweep"), std::string::npos);
  EXPECT_NE(message("grid: {controller.eps: [-1]}\n").find("controller.eps = -1"), std::string::npos);
  EXPECT_NE(message("sedes: 3\n").find("unknown key"), std::string::npos);
}

TEST(SweepCases, NamedOverrideSetsAreTheFirstAxisAndSeedsCanBeListed) {
  const fs::path dir = enclose::testing::fresh_temp_dir("cases");
  const SweepSpec spec = load_sweep_spec(
      write_sweep(dir,
                  "set: {duration: 5}\n"
                  "cases:\n  - {name: wide, set: {controller.wbar: 0.5, controller.eps: 0.02}}\n  - {name: plain}\n"
                  "grid: {robots.defaults.gains.k2: [4, 6]}\n"
                  "seeds: [7, 9]\n")
          .string());
  const std::vector<SweepRun> runs = expand_sweep(spec);
  ASSERT_EQ(runs.size(), 8u);  // 2 cases x 2 grid values x 2 seeds, cases slowest
  EXPECT_EQ(runs[0].params[0], std::make_pair(std::string("case"), std::string("wide")));
  EXPECT_EQ(runs[4].params[0].second, "plain");
  EXPECT_EQ(runs[0].seed, 7);
  EXPECT_EQ(runs[1].seed, 9);
  const std::vector<std::string> set = runs[0].set(spec);
  EXPECT_EQ(set, (std::vector<std::string>{"duration=5", "controller.wbar=0.5", "controller.eps=0.02",
                                           "robots.defaults.gains.k2=4"}));
  EXPECT_EQ(runs[4].set(spec), (std::vector<std::string>{"duration=5", "robots.defaults.gains.k2=4"}));
  auto message = [&](const std::string& body) {
    try {
      load_sweep_spec(write_sweep(dir, body).string());
    } catch (const ConfigError& e) { return std::string(e.what()); }
    return std::string("no error");
  };
  EXPECT_NE(message("cases: [{name: a}, {name: a}]\n").find("cases[1].name = 'a': names another case"),
            std::string::npos);
  EXPECT_NE(message("cases: [{set: {controller.eps: 0.02}}]\n").find("cases[0].name"), std::string::npos);
  EXPECT_NE(message("cases: [{name: 'a b'}]\n").find("letters, digits"), std::string::npos);
  EXPECT_NE(message("cases: [{name: a, set: {controller.eps: -1}}]\n").find("controller.eps = -1"), std::string::npos);
  // An empty list is no cases (as the sweep's file, written back, says it).
  EXPECT_EQ(message("cases: []\n"), "no error");
  EXPECT_NE(message("cases: {name: a}\n").find("must be a non-empty list"), std::string::npos);
  EXPECT_NE(message("cases: [{name: a}]\ngrid: {case: [1]}\n").find("grid.case"), std::string::npos);
  EXPECT_NE(message("seeds: [1, -2]\n").find("seeds[1] = -2"), std::string::npos);
  fs::remove_all(dir);
}

int run_quiet(const std::string& args) {
  return WEXITSTATUS(std::system((std::string(ENCLOSE_CLI) + " " + args + " >/dev/null 2>&1").c_str()));
}

TEST(SweepCli, LocalPoolCollectsResumesAndRefusesASecondWriter) {
  const fs::path dir = enclose::testing::fresh_temp_dir("local");
  const fs::path file = write_sweep(dir, "set: {duration: 3}\ngrid:\n  controller.wbar: [0.4, 0.6]\nseeds: 2\n");
  const fs::path out = dir / "out";
  ASSERT_EQ(run_quiet("sweep '" + file.string() + "' --out '" + out.string() + "' --jobs 2 --no-plots"), 0);
  const std::string csv = enclose::testing::read_text(out / "sweep.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 5);  // header + 4 runs
  EXPECT_EQ(csv.rfind("index,seed,controller.wbar,state,", 0), 0u) << csv;
  const nlohmann::json s = nlohmann::json::parse(enclose::testing::read_text(out / "sweep_summary.json"));
  EXPECT_EQ(s["finished"], 4);
  EXPECT_EQ(s["all"]["safety"]["kept"], 4);
  EXPECT_EQ(s["per_axis_value"]["controller.wbar"].size(), 2u);
  for (int i = 0; i < 4; ++i) {
    const fs::path run = run_folder(out.string(), i);
    EXPECT_TRUE(fs::exists(fs::path(run) / "config.yaml"));
    EXPECT_TRUE(fs::exists(fs::path(run) / "summary.json"));
    EXPECT_EQ(read_run_status(out.string(), i).state, "ok");
  }
  EXPECT_FALSE(fs::exists(out / ".lock"));  // released at exit
  // A second sweep into the same folder without --resume is refused.
  EXPECT_EQ(run_quiet("sweep '" + file.string() + "' --out '" + out.string() + "'"), 2);
  // --resume keeps the finished runs (their status files are not rewritten) and reruns a
  // run whose folder was damaged.
  const auto before = fs::last_write_time(fs::path(run_folder(out.string(), 0)) / "status.json");
  fs::remove(fs::path(run_folder(out.string(), 3)) / "status.json");
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_EQ(run_quiet("sweep '" + file.string() + "' --out '" + out.string() + "' --resume --no-plots"), 0);
  EXPECT_EQ(fs::last_write_time(fs::path(run_folder(out.string(), 0)) / "status.json"), before);
  EXPECT_EQ(read_run_status(out.string(), 3).state, "ok");
  // A live owner's lock refuses a writer, and collect, naming the owner.
  const int held = testing::hold_folder_lock(out);
  ASSERT_GE(held, 0);
  const testing::CliResult locked =
      testing::run_cli("sweep '" + file.string() + "' --out '" + out.string() + "' --resume --no-plots");
  const testing::CliResult collect_locked = testing::run_cli("sweep collect '" + out.string() + "' --no-plots");
  ::close(held);
  EXPECT_EQ(locked.code, 2);
  EXPECT_NE(locked.err.find("in use by another sweep (pid " + std::to_string(::getpid())), std::string::npos)
      << locked.err;
  EXPECT_EQ(collect_locked.code, 2);
  EXPECT_NE(collect_locked.err.find("in use by another sweep"), std::string::npos) << collect_locked.err;
  // A lock file whose process is dead on this host: collect takes it over.
  std::ofstream(out / ".lock") << 999999999 << " " << [] {
    char h[256] = {};
    gethostname(h, sizeof h - 1);
    return std::string(h);
  }() << "\n";
  EXPECT_EQ(run_quiet("sweep collect '" + out.string() + "' --no-plots"), 0);
  EXPECT_FALSE(fs::exists(out / ".lock"));
  // A failed run is listed with its message and excluded from the rates.
  const fs::path bad = write_sweep(dir, "set: {duration: 2}\ngrid:\n  robots.list.1.pose: [[2, 3, 0], [9, 9, 0]]\n");
  const fs::path out2 = dir / "out2";
  EXPECT_EQ(run_quiet("sweep '" + bad.string() + "' --out '" + out2.string() + "' --no-plots"), 1);
  const nlohmann::json s2 = nlohmann::json::parse(enclose::testing::read_text(out2 / "sweep_summary.json"));
  ASSERT_EQ(s2["failed_runs"].size(), 1u);
  EXPECT_EQ(s2["failed_runs"][0]["index"], 1);
  EXPECT_NE(s2["failed_runs"][0]["error"].get<std::string>().find("Assumption 1"), std::string::npos);
  EXPECT_EQ(s2["all"]["safety"]["runs"], 1);
}

/// `enclose sweep FILE --out OUT --jobs 2` started in the background; its pid.
pid_t start_sweep(const fs::path& file, const fs::path& out) {
  const pid_t pid = fork();
  if (pid == 0) {
    const std::string o = out.string(), f = file.string();
    execl(ENCLOSE_CLI, ENCLOSE_CLI, "sweep", f.c_str(), "--out", o.c_str(), "--jobs", "2", "--no-plots", "-q",
          static_cast<char*>(nullptr));
    _exit(127);
  }
  return pid;
}

TEST(SweepCli, InterruptStopsCleanlyAndResumeFinishes) {
  const fs::path dir = enclose::testing::fresh_temp_dir("interrupt");
  const fs::path file = write_sweep(dir, "set: {duration: 60}\nseeds: 40\n");
  const fs::path out = dir / "out";
  const pid_t pid = start_sweep(file, out);
  ASSERT_GE(pid, 0);
  // Let a few runs finish, then Ctrl-C.
  for (int k = 0; k < 200 && read_run_status(out.string(), 2).state != "ok"; ++k)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ::kill(pid, SIGINT);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 130);
  EXPECT_FALSE(fs::exists(out / ".lock"));
  const nlohmann::json s = nlohmann::json::parse(enclose::testing::read_text(out / "sweep_summary.json"));
  EXPECT_GT(s["missing_runs"].size(), 0u);  // not run, or interrupted: to be resumed, not failed
  EXPECT_EQ(s["failed_runs"].size(), 0u);
  ASSERT_EQ(run_quiet("sweep '" + file.string() + "' --out '" + out.string() + "' --resume --no-plots"), 0);
  const nlohmann::json done = nlohmann::json::parse(enclose::testing::read_text(out / "sweep_summary.json"));
  EXPECT_EQ(done["finished"], 40);
}

// A worker killed outright (the OOM killer, kill -9) fails only the run it held: the pool
// starts another worker and every other run finishes; the dead worker's run says why.
TEST(SweepCli, AKilledWorkerFailsOnlyItsRun) {
  const fs::path dir = enclose::testing::fresh_temp_dir("killed_worker");
  const fs::path file = write_sweep(dir, "set: {duration: 120}\nseeds: 12\n");
  const fs::path out = dir / "out";
  const pid_t pid = start_sweep(file, out);
  ASSERT_GE(pid, 0);
  for (int k = 0; k < 500 && read_run_status(out.string(), 1).state != "ok"; ++k)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  // The sweep's worker processes are its children (Linux lists them under /proc).
  std::ifstream children("/proc/" + std::to_string(pid) + "/task/" + std::to_string(pid) + "/children");
  pid_t worker = 0;
  ASSERT_TRUE(children >> worker) << "no worker process of the sweep";
  ASSERT_EQ(::kill(worker, SIGKILL), 0);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  const nlohmann::json s = nlohmann::json::parse(enclose::testing::read_text(out / "sweep_summary.json"));
  EXPECT_EQ(s["missing_runs"].size(), 0u);
  // The worker held a run when it died (a run takes ~100x longer than its hand-over).
  ASSERT_EQ(s["failed_runs"].size(), 1u) << s.dump();
  EXPECT_EQ(s["finished"], 11);
  EXPECT_EQ(WEXITSTATUS(status), 1);
  EXPECT_EQ(read_run_status(out.string(), s["failed_runs"][0]["index"].get<int>()).error, "worker killed by signal 9");
}

}  // namespace
}  // namespace enclose::sim
