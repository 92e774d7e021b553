#pragma once
/// @file
/// What a run leaves behind: trajectory rows (CSV) and the summary (JSON).
/// Writers take streams; the tools own the files.

#include <nlohmann/json.hpp>
#include <ostream>
#include <string>

#include "enclose/sim/metrics.hpp"

namespace enclose::sim {

/// Writes one CSV row per output sample, header first. Each row is flushed
/// every `flush_every` rows so an interrupted run leaves a readable file whose
/// last line is complete.
class TrajectoryCsvWriter final : public Observer {
 public:
  explicit TrajectoryCsvWriter(std::ostream& out, int flush_every = 50);
  void observe(const Model& model, const Snapshot& snap) override;
  static std::string header(const Model& model);
  /// The header line now, before any row (a file killed before its first row still
  /// says what its columns are); otherwise it comes with the first row.
  void write_header(const Model& model);
  long rows() const { return rows_; }

 private:
  std::ostream& out_;
  int flush_every_;
  long rows_ = 0;
  bool header_written_ = false;
};

/// Writes one CSV row per closed-loop event (events.csv): each time the barrier
/// guard held a measured error inside its funnel, and each unusable measurement.
/// Rows come from the law evaluations the run's counters count, so the file and
/// summary.json agree.
class EventLogWriter final : public Observer {
 public:
  explicit EventLogWriter(std::ostream& out);
  void observe(const Model& model, const Snapshot& snap) override;
  long rows() const { return rows_; }

 private:
  std::ostream& out_;
  long rows_ = 0;
};

/// Everything summary.json holds.
struct RunInfo {
  double wall_time_s = 0.0;
  bool interrupted = false;
};

/// Writes a whole-file result (config.yaml, summary.json, ...) to a temporary name beside
/// `path` and renames it over `path`, so a reader never sees half a file; throws
/// std::runtime_error "<path>: cannot write (<OS error>)".
/// A JSON document as every output file holds it: indented, a final newline, and any
/// text that is not UTF-8 (a path from the command line) replaced rather than thrown on.
std::string json_text(const nlohmann::json& document);

void write_file_atomically(const std::string& path, const std::string& text);

nlohmann::json summary_json(const Model& model, const MetricsRecorder& metrics, const State& final_state,
                            const RunInfo& info);

}  // namespace enclose::sim
