#pragma once
// The enclose CLI's subcommands: each registers its options on the app and
// returns the function that runs it (exit code).
#include <CLI/CLI.hpp>
#include <filesystem>
#include <functional>
#include <set>
#include <stdexcept>
#include <string>

namespace enclose::tools {

using Command = std::function<int()>;

Command add_run_command(CLI::App& app);
Command add_render_command(CLI::App& app);
Command add_dataset_command(CLI::App& app);
Command add_edge_bench_command(CLI::App& app);
Command add_footage_command(CLI::App& app);
Command add_replay_command(CLI::App& app);
Command add_sweep_command(CLI::App& app);

/// A number option's rule, checked where it enters: the whole text must be a finite number
/// in [lo, hi] (open ends where `open`), so "nan", "inf", "-1" and "0.1junk" are refused
/// with CLI11's one-line message naming the option.
CLI::Validator finite_in(double lo, double hi, bool open_lo = false, const std::string& what = "");

/// Tag ids from "0,1,2"; throws std::runtime_error naming the option.
std::set<int> parse_tag_ids(const std::string& text, const std::string& option);

/// Runs tools/SCRIPT_NAME (or $OVERRIDE_ENV) on `dir` with Debian's python3 (matplotlib):
/// a missing plotter is a warning naming `complete_files`, never fatal.
void run_plot_script(const std::string& script_name, const char* override_env, const std::filesystem::path& dir,
                     bool quiet, const std::string& complete_files);

/// Writes `text` to `path`; throws std::runtime_error naming the file when it cannot.
void write_text(const std::filesystem::path& path, const std::string& text);

/// Creates `dir` (its parent must exist); throws std::runtime_error with a one-line message.
/// Runs `parse` (a value parser that throws std::invalid_argument naming the value and the
/// rule) and puts the option or field it came from in front of its message.
template <typename Parse>
auto parse_for(const std::string& option, Parse&& parse) {
  try {
    return parse();
  } catch (const std::invalid_argument& e) { throw std::invalid_argument(option + ": " + e.what()); }
}

/// Where the data the CLI defaults to lives (scenarios, sample footage, plotting
/// scripts): PREFIX/share/enclose when installed, else the source tree; ENCLOSE_DATA_DIR
/// overrides.
std::string data_dir();
/// data_dir() + "/" + relative.
std::string data_path(const std::string& relative);

void make_output_dir(const std::string& dir, const std::string& option);

}  // namespace enclose::tools
