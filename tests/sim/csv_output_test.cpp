// The CSV files a user reads: one number rule (shortest round-trip) in every file,
// columns.json naming each column's unit and meaning, and the long format of --long
// holding the same values as trajectory.csv. Each case drives the real CLI.
#include <gtest/gtest.h>

#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "cli_runner.hpp"
#include "enclose/sim/columns.hpp"
#include "enclose/sim/report.hpp"

namespace {

namespace fs = std::filesystem;

using enclose::testing::read_csv;

// A cell is a number written by the rule when it is the shortest text of its double.
bool written_by_the_rule(const std::string& cell) {
  if (cell == "nan" || cell == "inf" || cell == "-inf") return true;
  double v;
  const auto r = std::from_chars(cell.data(), cell.data() + cell.size(), v);
  if (r.ec != std::errc() || r.ptr != cell.data() + cell.size()) return true;  // text (a status), not a number
  return enclose::sim::csv_number(v) == cell;
}

class CsvOutputs : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    out_ = enclose::testing::fresh_temp_dir("csv").string();
    const std::string s = std::string(ENCLOSE_SOURCE_DIR) + "/datasets/scenarios/paper_matlab_vision.yaml";
    const auto r =
        enclose::testing::run_cli("run " + s + " --duration 1 --long --no-video --no-plots -q --out " + out_);
    ASSERT_EQ(r.code, 0) << r.err;
  }
  static std::string out_;
};
std::string CsvOutputs::out_;

TEST_F(CsvOutputs, EveryNumberIsItsShortestRoundTripText) {
  for (const char* f : {"trajectory.csv", "events.csv", "vision.csv", "trajectory_long.csv"}) {
    const auto rows = read_csv(fs::path(out_) / f);
    std::size_t numbers = 0;
    for (std::size_t k = 1; k < rows.size(); ++k)
      for (const std::string& cell : rows[k]) {
        EXPECT_TRUE(written_by_the_rule(cell)) << f << ": " << cell;
        numbers += !cell.empty() && (std::isdigit(static_cast<unsigned char>(cell[0])) || cell[0] == '-');
      }
    if (std::string(f) != "events.csv") { EXPECT_GT(numbers, 100u) << f; }
  }
  // The rule itself: exact, and short where the double allows.
  EXPECT_EQ(enclose::sim::csv_number(0.2), "0.2");
  EXPECT_EQ(enclose::sim::csv_number(0.1 + 0.2), "0.30000000000000004");
  EXPECT_EQ(enclose::sim::csv_number(NAN), "nan");
}

TEST_F(CsvOutputs, ColumnsJsonGivesEveryColumnAUnitAndAMeaning) {
  const nlohmann::json cols = nlohmann::json::parse(enclose::testing::read_text(fs::path(out_) / "columns.json"));
  for (const char* f : {"trajectory.csv", "events.csv", "vision.csv", "trajectory_long.csv"}) {
    ASSERT_TRUE(cols.contains(f)) << f;
    const auto header = read_csv(fs::path(out_) / f).front();
    EXPECT_EQ(cols[f].size(), header.size()) << f;
    for (const std::string& name : header) {
      ASSERT_TRUE(cols[f].contains(name)) << f << ": " << name;
      EXPECT_FALSE(cols[f][name]["meaning"].get<std::string>().empty()) << f << ": " << name;
    }
  }
  EXPECT_EQ(cols["trajectory.csv"]["e_beta_3"]["unit"], "rad");
  EXPECT_EQ(cols["trajectory.csv"]["v_2"]["unit"], "m/s");
  EXPECT_EQ(cols["vision.csv"]["pan"]["unit"], "rad");
  // A column no one described is an error, not a silent gap.
  EXPECT_FALSE(enclose::sim::describe_column("trajectory.csv", "zeta_1").has_value());
  const fs::path odd = enclose::testing::fresh_temp_dir("csv_odd");
  std::ofstream(odd / "trajectory.csv") << "t,zeta_1\n0,1\n";
  EXPECT_THROW(enclose::sim::columns_json(odd.string(), {"trajectory.csv"}), std::logic_error);
}

TEST_F(CsvOutputs, TheLongFormatHoldsTrajectoryCsvsValues) {
  const auto wide = read_csv(fs::path(out_) / "trajectory.csv");
  const auto longf = read_csv(fs::path(out_) / "trajectory_long.csv");
  ASSERT_GT(wide.size(), 2u);
  const std::vector<std::string>& header = wide.front();
  ASSERT_EQ(longf.size() - 1, (wide.size() - 1) * (header.size() - 1));
  // Pivot the long rows back and compare cell by cell.
  std::map<std::string, std::string> by_key;  // "t|column" -> value
  for (std::size_t k = 1; k < longf.size(); ++k) {
    const auto& r = longf[k];
    ASSERT_EQ(r.size(), 4u);
    std::string column = r[1].empty() ? (r[2] == "target_x" ? "x0" : "y0") : r[2] + "_" + r[1];
    by_key[r[0] + "|" + column] = r[3];
  }
  for (std::size_t k = 1; k < wide.size(); ++k)
    for (std::size_t c = 1; c < header.size(); ++c)
      ASSERT_EQ(by_key[wide[k][0] + "|" + header[c]], wide[k][c]) << header[c] << " at t = " << wide[k][0];
}

}  // namespace
