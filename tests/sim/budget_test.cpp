// enclose budget end to end: the steps run as a sweep's cases, the first equal to
// `enclose run` of the scenario with ideal continuous measurements and the last to the
// full vision run, to the last digit; the files it writes; what it refuses. (The sweep
// file's `cases:` and seed lists it is built on: sweep_test.cpp.)
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "cli_runner.hpp"
#include "enclose/sim/budget.hpp"
#include "enclose/sim/scenario.hpp"
#include "enclose/sim/sweep.hpp"

namespace enclose::sim {
namespace {

namespace fs = std::filesystem;
using enclose::testing::fresh_temp_dir;
using enclose::testing::read_text;
using enclose::testing::run_cli;

const std::string kVision = std::string(ENCLOSE_SOURCE_DIR) + "/datasets/scenarios/paper_gazebo_vision.yaml";

nlohmann::json read_json(const fs::path& p) { return nlohmann::json::parse(read_text(p)); }

/// The budget row's figures against a run's summary.json: the same doubles, bit for bit.
void expect_row_equals_run(const nlohmann::json& row, const fs::path& run_dir) {
  const nlohmann::json s = read_json(run_dir / "summary.json");
  const RunFigures f = run_figures(s);
  SCOPED_TRACE(row["name"].get<std::string>() + " against " + run_dir.string());
  EXPECT_EQ(row["max_abs_e_beta_tail"].get<double>(), s["max_abs_e_beta_tail"].get<double>());
  EXPECT_EQ(row["max_abs_e_alpha_tail"].get<double>(), s["max_abs_e_alpha_tail"].get<double>());
  EXPECT_EQ(row["max_abs_e_alpha_closing_tail"].get<double>(), s["max_abs_e_alpha_closing_tail"].get<double>());
  EXPECT_EQ(row["min_safety_margin"].get<double>(), f.min_safety_margin);
  EXPECT_EQ(row["min_precision_margin"].get<double>(), f.min_precision_margin);
  EXPECT_EQ(row["safety_kept"].get<bool>(), !s["violated_safety"].get<bool>());
}

TEST(Budget, StepsRunAsCasesFirstEqualsTheIdealContinuousRunLastTheVisionRun) {
  const fs::path dir = fresh_temp_dir("budget");
  const std::string common = kVision + " --duration 3 --no-plots -q";
  ASSERT_EQ(run_cli("budget " + common + " --out " + (dir / "b").string()).code, 0);
  ASSERT_EQ(run_cli("run " + common + " --mode continuous --set 'measurement={source: ideal}' --out " +
                    (dir / "ideal").string())
                .code,
            0);
  ASSERT_EQ(run_cli("run " + common + " --no-video --out " + (dir / "vision").string()).code, 0);
  ASSERT_EQ(run_cli("run " + common + " --no-video --set measurement.perception=geometry --out " +
                    (dir / "geometry").string())
                .code,
            0);
  const nlohmann::json b = read_json(dir / "b" / "budget.json");
  ASSERT_EQ(b["steps"].size(), 7u);
  for (const nlohmann::json& row : b["steps"]) EXPECT_EQ(row["state"], "ok") << row.dump();
  EXPECT_EQ(b["steps"][0]["name"], "ideal_continuous");
  EXPECT_EQ(b["steps"][6]["name"], "perception");
  expect_row_equals_run(b["steps"][0], dir / "ideal");
  expect_row_equals_run(b["steps"][5], dir / "geometry");
  expect_row_equals_run(b["steps"][6], dir / "vision");
  // Each step's change is its figure minus the step before's.
  for (int i = 1; i < 7; ++i)
    EXPECT_EQ(
        b["steps"][i]["change_from_step_before"]["max_abs_e_alpha_tail"].get<double>(),
        b["steps"][i]["max_abs_e_alpha_tail"].get<double>() - b["steps"][i - 1]["max_abs_e_alpha_tail"].get<double>());
  // Only the camera steps have measurement errors; the exact ones have none in beta.
  EXPECT_TRUE(b["steps"][2]["measurement_error_rms"]["phi"].is_null());
  EXPECT_EQ(b["steps"][3]["measurement_error_rms"]["beta"].get<double>(), 0.0);
  EXPECT_GT(b["steps"][6]["measurement_error_rms"]["beta"].get<double>(), 0.0);
  // budget.csv: a header and a row per step, described in columns.json; the page.
  std::ifstream csv(dir / "b" / "budget.csv");
  int lines = 0;
  for (std::string line; std::getline(csv, line);) ++lines;
  EXPECT_EQ(lines, 8);
  const nlohmann::json columns = read_json(dir / "b" / "columns.json");
  EXPECT_TRUE(columns.contains("budget.csv"));
  EXPECT_TRUE(columns["sweep.csv"].contains("case"));
  EXPECT_NE(read_text(dir / "b" / "report.html").find("ideal_continuous"), std::string::npos);
  // The folder is a sweep: collect reads it again.
  EXPECT_EQ(run_cli("sweep collect " + (dir / "b").string() + " --no-plots -q").code, 0);
  fs::remove_all(dir);
}

TEST(Budget, RefusesAScenarioWithoutCamerasInOneLine) {
  const fs::path dir = fresh_temp_dir("budget_refuse");
  const auto r = run_cli("budget " + std::string(ENCLOSE_SOURCE_DIR) + "/datasets/scenarios/paper_matlab.yaml --out " +
                         (dir / "b").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("paper_matlab.yaml: measurement.source = ideal"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_EQ(run_cli("budget " + kVision + " --jobs 2 --max-parallel 3 --out " + (dir / "c").string()).code, 2);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace enclose::sim
