#pragma once
/// @file
/// What each column of enclose's CSV outputs holds: its unit and meaning, one table
/// for every file (trajectory.csv, events.csv, vision.csv, measurements.csv,
/// commands.csv, telemetry.csv, truth.csv, results.csv, sweep.csv, budget.csv), written beside them
/// as columns.json.

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace enclose::sim {

struct ColumnDoc {
  std::string unit;  ///< "rad", "m/s", "1" (dimensionless), "" (text or a flag)
  std::string meaning;
};

/// The description of column `name` of the file named `file` (its file name only);
/// robot-numbered names (x_3, e_beta_2) resolve through their quantity. nullopt: not a
/// column enclose writes there.
std::optional<ColumnDoc> describe_column(const std::string& file, const std::string& name);

/// columns.json for the given CSV files of one folder: {"file": {"column": {"unit",
/// "meaning"}}}, the columns read from each file's header line, in order. Files that do
/// not exist are left out; a column with no description throws std::logic_error (a writer
/// added a column without saying what it is).
nlohmann::ordered_json columns_json(const std::string& dir, const std::vector<std::string>& files);

/// Writes columns_json(dir, files) to dir/columns.json (atomically).
void write_columns_json(const std::string& dir, const std::vector<std::string>& files);

}  // namespace enclose::sim
