#include "enclose/jobs/run_folder.hpp"

#include "enclose/sim/columns.hpp"
#include "enclose/sim/scenario.hpp"

namespace fs = std::filesystem;

namespace enclose::jobs {

const std::vector<std::string> kRunFiles = {"config.yaml", "trajectory.csv", "trajectory_long.csv", "events.csv",
                                            "vision.csv",  "summary.json",   "columns.json",        "trajectories.png",
                                            "inputs.png",  "errors.png",     "video.mp4",           "bag.mcap"};

/// Flushes the row files between rows at every output sample, so a kill leaves each ending
/// on a whole row; a failed write stops the run at once (OutputError). Linux stops a
/// write() to a file at a page boundary when a fatal signal arrives, so a SIGKILL during a
/// flush of 20 rows' worth (tens of KiB of vision.csv, a dozen pages) could leave a partial
/// row (seen once in the kill test); a flush per output sample writes a row or a few,
/// within one or two pages. The cost: one write() per file per output sample.
class RunFolder::Flusher final : public sim::Observer {
 public:
  explicit Flusher(std::vector<RowFile*> files) : files_(std::move(files)) {}
  void observe(const sim::Model&, const sim::Snapshot& snap) override {
    if (!snap.is_output) return;
    for (RowFile* f : files_) f->flush();
  }

 private:
  std::vector<RowFile*> files_;
};

RunFolder::RunFolder(const fs::path& dir, const sim::Model& model, const RunTables& tables)
    : dir_(dir), config_(sim::resolved_scenario_yaml(model)) {
  write_text(dir_ / "config.yaml", config_);
  if (tables.trajectory) {
    trajectory_ = std::make_unique<RowFile>(dir_ / "trajectory.csv");
    if (tables.long_format) long_ = std::make_unique<RowFile>(dir_ / "trajectory_long.csv");
    trajectory_writer_ = std::make_unique<sim::TrajectoryCsvWriter>(trajectory_->stream(), /*flush_every=*/1 << 30,
                                                                    long_ ? &long_->stream() : nullptr);
    trajectory_writer_->write_header(model);
    events_ = std::make_unique<RowFile>(dir_ / "events.csv");
    event_writer_ = std::make_unique<sim::EventLogWriter>(events_->stream());
  }
  if (tables.vision) { vision_ = std::make_unique<RowFile>(dir_ / "vision.csv"); }
  for (RowFile* f : row_files()) f->flush();  // the headers written so far
}

RunFolder::~RunFolder() = default;

std::vector<RowFile*> RunFolder::row_files() const {
  std::vector<RowFile*> files;
  for (const auto* f : {&trajectory_, &events_, &vision_, &long_})
    if (*f) files.push_back(f->get());
  return files;
}

void RunFolder::tables_started() {
  for (RowFile* f : row_files()) f->flush();
  // Beside the headers from the start: a run killed midway still says what its columns
  // are (in this order: the tables this run has not opened are absent, and left out).
  if (!row_files().empty())
    sim::write_columns_json(dir_.string(), {"trajectory.csv", "trajectory_long.csv", "events.csv", "vision.csv"});
}

void RunFolder::observe_with(sim::ObserverList& observers) {
  if (trajectory_writer_) observers.add(*trajectory_writer_);
  if (event_writer_) observers.add(*event_writer_);
  flusher_ = std::make_unique<Flusher>(row_files());
  observers.add(*flusher_);
}

void RunFolder::finish(const nlohmann::json& summary) {
  for (RowFile* f : row_files()) f->close();
  write_text(dir_ / "summary.json", sim::json_text(summary));
}

}  // namespace enclose::jobs
