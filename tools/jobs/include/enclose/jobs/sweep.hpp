#pragma once
/// @file
/// `enclose sweep` as library calls: a sweep folder (sweep.yaml and one run folder per run
/// under runs/) run on a local pool of worker processes or submitted to Slurm as one job
/// array (each task `enclose sweep task DIR I`), and collected into sweep.csv and
/// sweep_summary.json (sim/sweep.hpp). What each run writes is the run folder writer's
/// (run_folder.hpp), as `enclose run` writes it.
#include <atomic>
#include <filesystem>
#include <string>
#include <vector>

#include "enclose/config/field_rules.hpp"
#include "enclose/jobs/output_files.hpp"

namespace enclose::jobs {

/// How a sweep folder's runs are scheduled: `enclose sweep`'s options, and `enclose budget`'s.
struct SweepBackend {
  std::string backend = "local";  ///< local (a process pool) or slurm (one job array)
  int jobs = 0;                   ///< local: worker processes (0: the core count)
  int max_parallel = 0;           ///< slurm: %M of --array (0: no limit)
  bool resume = false;            ///< keep finished runs of the same scenario and build
  bool wait = false;              ///< slurm: wait for the array, then collect
  double wait_timeout = 3600;
  std::vector<std::string> slurm_options;
};

/// The field list (enclose/sim/archive.hpp walks it): how a sweep is scheduled, as a file.
template <class A>
void describe(A& a, SweepBackend& b) {
  a.choice("backend", b.backend, config::Names<std::string>{{"local", "local"}, {"slurm", "slurm"}});
  a.whole("jobs", b.jobs, 0, 4096, "must be a number of worker processes (0: the core count)");
  a.whole("max_parallel", b.max_parallel, 0, 1000000, "must be a number of tasks at once (0: no limit)");
  a.flag("resume", b.resume);
  a.flag("wait", b.wait);
  a.number("wait_timeout", b.wait_timeout, config::greater_than(0, "s"));
  a.words("slurm_options", b.slurm_options, {}, "");
}

/// The build's version (git describe): what --resume compares a finished run against.
std::string build_version();

/// Copies `sweep_file` into the folder `out` ("": runs/<sweep name>) and runs it
/// (run_sweep_folder). A folder holding a sweep already is refused unless backend.resume.
int start_sweep(const std::string& sweep_file, const std::string& out, const SweepBackend& backend, bool plots,
                const StopSignals& stop);
/// Runs the sweep that `dir`/sweep.yaml holds on the chosen backend and collects it
/// (sweep.csv, sweep_summary.json; the plots unless `plots` is false). Returns the exit
/// code: 0 every run finished, 1 a run failed or is missing, 130 / 143 interrupted
/// (`resume_hint`, the command that continues, is printed then); slurm without wait: 0
/// once submitted.
int run_sweep_folder(const std::filesystem::path& dir, const SweepBackend& backend, bool plots,
                     const std::string& resume_hint, const StopSignals& stop);
/// Runs run `index` of the folder's sweep (what each Slurm array task does): 0 when it
/// finished, 1 when it failed (its status.json says why).
int run_sweep_task(const std::filesystem::path& dir, int index, const std::atomic<bool>* stop);
/// Aggregates the folder's finished runs (failed and missing ones listed): 0 when every
/// run finished.
int collect_sweep_folder(const std::filesystem::path& dir, bool plots);
/// Writes `text` as `dir`'s sweep (dir/sweep.yaml), what run_sweep_folder and every task read.
void write_sweep_folder_spec(const std::filesystem::path& dir, const std::string& text);
/// Whether `dir` holds a sweep already.
bool holds_sweep(const std::filesystem::path& dir);

}  // namespace enclose::jobs
