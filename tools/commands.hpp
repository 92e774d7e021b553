#pragma once
// The enclose CLI's subcommands: each registers its options on the app and
// returns the function that runs it (exit code).
#include <CLI/CLI.hpp>
#include <filesystem>
#include <functional>
#include <limits>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "enclose/jobs/figures.hpp"
#include "enclose/jobs/output_files.hpp"
#include "enclose/jobs/output_level.hpp"
#include "enclose/jobs/report_page.hpp"
#include "enclose/jobs/sweep.hpp"

namespace enclose::tools {

using Command = std::function<int()>;

/// `cmd`'s flags filled into a `Flags` (by `add_flags(cmd, flags)`), and the command that
/// runs `run(flags)` on them once parsed: a subcommand as flags plus a job.
template <typename Flags, typename AddFlags, typename Run>
Command flags_command(CLI::App* cmd, AddFlags add_flags, Run run) {
  auto flags = std::make_shared<Flags>();
  add_flags(cmd, *flags);
  return [flags, run] { return run(*flags); };
}

Command add_run_command(CLI::App& app);
Command add_render_command(CLI::App& app);
Command add_dataset_command(CLI::App& app);
Command add_edge_bench_command(CLI::App& app);
Command add_footage_command(CLI::App& app);
Command add_replay_command(CLI::App& app);
Command add_bag_command(CLI::App& app);
Command add_sweep_command(CLI::App& app);
Command add_plot_command(CLI::App& app);
Command add_budget_command(CLI::App& app);

/// How a sweep folder's runs are scheduled (enclose/jobs/sweep.hpp).
using jobs::SweepBackend;
/// Registers --jobs, --backend, --resume, --slurm-option, --max-parallel, --wait (unless
/// the command always waits) and --wait-timeout on `cmd`.
void add_sweep_backend_options(CLI::App& cmd, SweepBackend& backend, bool always_waits);
/// An option of the backend not chosen is refused, not ignored: the sweep would not be the
/// one asked for (a --max-parallel that throttles nothing, a --wait that does not wait).
void refuse_other_backends_options(const CLI::App& cmd, const std::string& backend);
using jobs::holds_sweep;
using jobs::run_sweep_folder;
using jobs::StopSignals;
using jobs::write_sweep_folder_spec;
/// -q/--quiet and -v/--verbose, the same on every subcommand (enclose/jobs/output_level.hpp).
using jobs::output_level;
using jobs::OutputLevel;
using jobs::quiet;
using jobs::verbose_note;
/// Adds -q/--quiet and -v/--verbose to every subcommand of `app`, nested ones included.
void add_output_level_flags(CLI::App& app);
using jobs::default_out;  ///< runs/NAME (enclose/jobs/output_files.hpp)
/// Data files and figures, as every job finds them (enclose/jobs/figures.hpp).
using jobs::data_dir;
using jobs::data_path;
using jobs::draw_figures;
using jobs::python_for_plots;
using jobs::run_plot_script;
/// report.html beside a command's files (enclose/jobs/report_page.hpp).
using jobs::figure_text;
using jobs::rebuild_report_page;
using jobs::ReportPage;
using jobs::ReportRow;
using jobs::write_report_page;

/// A number option's rule, checked where it enters: the whole text must be a finite number
/// in [lo, hi] (open ends where `open`), so "nan", "inf", "-1" and "0.1junk" are refused
/// with CLI11's one-line message naming the option.
CLI::Validator finite_in(double lo, double hi, bool open_lo = false, const std::string& what = "");

/// A whole-number option's rule in the project's words (CLI11's own ranges print the
/// type's limits, 300 digits of a double): the whole text an integer in [lo, hi], or
/// >= lo where hi is the type's maximum. `what` names the unit or meaning ("1-based").
CLI::Validator integer_in(long long lo, long long hi = std::numeric_limits<long long>::max(),
                          const std::string& what = "");

/// Tag ids from "0,1,2"; throws std::runtime_error naming the option.
std::set<int> parse_tag_ids(const std::string& text, const std::string& option);

using jobs::write_text;  ///< atomic; OutputError naming the file (enclose/jobs/output_files.hpp)

/// Runs `parse` (a value parser that throws std::invalid_argument naming the value and the
/// rule) and puts the option or field it came from in front of its message.
template <typename Parse>
auto parse_for(const std::string& option, Parse&& parse) {
  try {
    return parse();
  } catch (const std::invalid_argument& e) { throw std::invalid_argument(option + ": " + e.what()); }
}

/// Creates `dir` (its parent must exist); std::runtime_error with a one-line message.
using jobs::make_output_dir;

}  // namespace enclose::tools
