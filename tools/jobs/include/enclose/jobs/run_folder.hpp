#pragma once
/// @file
/// A run folder: what `enclose run` and every run of a sweep write, through one writer.
// config.yaml (the resolved scenario) first, then the row files with their headers on disk
// from the start (trajectory.csv, events.csv, and where asked trajectory_long.csv and
// vision.csv), columns.json beside them, and summary.json at the end. Row files reach the
// disk in whole rows only (RowFile), flushed between output samples, so a run killed or
// failing midway leaves every file readable and ending on a whole row.
#include <nlohmann/json.hpp>

#include <filesystem>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include "enclose/sim/model.hpp"
#include "enclose/sim/report.hpp"
#include "enclose/sim/simulator.hpp"
#include "enclose/jobs/output_files.hpp"

namespace enclose::jobs {

/// Which tables a run folder holds.
struct RunTables {
  bool trajectory = true;    ///< trajectory.csv and events.csv
  bool long_format = false;  ///< trajectory_long.csv (with trajectory)
  bool vision = false;       ///< vision.csv: the vision source's per-frame log (vision_log())
};

/// Every file a run folder may hold: cleared from a folder before a run writes it, so none
/// of an earlier run survives beside this one's.
extern const std::vector<std::string> kRunFiles;

class RunFolder {
 public:
  /// Writes `dir`/config.yaml and opens the tables asked for, their headers on disk at once.
  RunFolder(const std::filesystem::path& dir, const sim::Model& model, const RunTables& tables);
  ~RunFolder();  ///< row files not finish()ed keep their whole rows (RowFile)
  RunFolder(const RunFolder&) = delete;
  RunFolder& operator=(const RunFolder&) = delete;

  /// The folder written (as given).
  const std::filesystem::path& dir() const { return dir_; }
  /// The resolved scenario written as config.yaml.
  const std::string& config_yaml() const { return config_; }
  /// The stream the vision source logs its frames to (vision.csv); nullptr without it.
  std::ostream* vision_log() { return vision_ ? &vision_->stream() : nullptr; }
  /// After the measurement source is made (its log's header is written then): every table's
  /// header on disk, and columns.json beside them.
  void tables_started();
  /// The writers of the tables, then the flusher that puts each output sample's rows on
  /// disk (`observers` runs in order; nothing added after these writes rows).
  void observe_with(sim::ObserverList& observers);
  /// The tables closed (OutputError where the last rows cannot be written) and
  /// summary.json written.
  void finish(const nlohmann::json& summary);

 private:
  class Flusher;
  std::filesystem::path dir_;
  std::string config_;
  std::unique_ptr<RowFile> trajectory_, long_, events_, vision_;
  std::unique_ptr<sim::TrajectoryCsvWriter> trajectory_writer_;
  std::unique_ptr<sim::EventLogWriter> event_writer_;
  std::unique_ptr<Flusher> flusher_;
  std::vector<RowFile*> row_files() const;
};

}  // namespace enclose::jobs
