#pragma once
/// @file
/// What a run leaves behind: trajectory rows (CSV) and the summary (JSON).
/// Writers take streams; the tools own the files.

#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include "enclose/perception/camera.hpp"
#include "enclose/sim/metrics.hpp"

namespace enclose::sim {

/// Every CSV file enclose writes spells its numbers one way: the shortest decimal text
/// that reads back to the same double (0.2, not 0.20000000000000001; nothing lost), NaN
/// as `nan` and the infinities as `inf` / `-inf` (as pandas and numpy read them).
std::string csv_number(double v);
/// `out << csv(x)` writes csv_number(x).
struct CsvNumber {
  double value;
};
inline CsvNumber csv(double v) { return {v}; }
std::ostream& operator<<(std::ostream& out, CsvNumber n);

/// Writes one CSV row per output sample, header first. Each row is flushed
/// every `flush_every` rows so an interrupted run leaves a readable file whose
/// last line is complete. With a `long_out` stream it also writes the same samples in
/// long format (trajectory_long.csv: t,robot,quantity,value, one row per value; robot is
/// empty for the target's columns), the layout pandas' pivot and seaborn take.
class TrajectoryCsvWriter final : public Observer {
 public:
  explicit TrajectoryCsvWriter(std::ostream& out, int flush_every = 50, std::ostream* long_out = nullptr);
  void observe(const Model& model, const Snapshot& snap) override;
  static std::string header(const Model& model);
  /// The header line now, before any row (a file killed before its first row still
  /// says what its columns are); otherwise it comes with the first row.
  void write_header(const Model& model);
  long rows() const { return rows_; }

 private:
  void write_long(const std::vector<double>& row);
  std::ostream& out_;
  int flush_every_;
  std::ostream* long_out_;
  long rows_ = 0;
  bool header_written_ = false;
  /// The long format's (robot, quantity) of each wide column after t.
  std::vector<std::pair<std::string, std::string>> long_columns_;
  std::vector<double> row_;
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

/// A JSON document as every output file holds it: indented, a final newline, and any
/// text that is not UTF-8 (a path from the command line) replaced rather than thrown on.
std::string json_text(const nlohmann::json& document);

/// Writes a whole-file result (config.yaml, summary.json, an image, ...) so that a reader
/// never sees half a file, and a run killed midway or a power cut leaves the old file or
/// the whole new one: an unnamed file in the folder, fsync'ed, named when whole (renamed
/// over an existing file through `.NAME.tmp`; a named temporary where the file system has
/// no O_TMPFILE), the folder fsync'ed after; throws RunError (a runtime failure: exit 1)
/// "<path>: cannot write (<OS error>)".
void write_file_atomically(const std::string& path, const std::string& text);
/// The same, the file left open for writing on at its end: its descriptor, the caller's
/// to close (a row file's first rows, to which later rows are appended).
int write_whole_file_and_keep(const std::string& path, const std::string& text);
/// fsync of a folder (its entries: names just created or renamed); false with errno set.
bool sync_folder(const std::string& dir);

nlohmann::json summary_json(const Model& model, const MetricsRecorder& metrics, const State& final_state,
                            const RunInfo& info);

/// The camera a run, a replay or a footage make used, as its summary.json records it:
/// width, height, fx, fy, cx, cy, distortion_model and the coefficients as read (JSON's
/// shortest round-trip numbers), and `source` (where it came from: a file and which camera
/// in it, a bag's CameraInfo topic, a scenario).
nlohmann::json camera_json(const perception::CameraModel& camera, const nlohmann::json& source);

}  // namespace enclose::sim
