#pragma once
/// @file
/// Where the data a job defaults to lives (scenarios, sample footage, plotting scripts),
/// and the figures a job draws beside its files with tools/plot_*.py.
#include <filesystem>
#include <string>

namespace enclose::jobs {

/// PREFIX/share/enclose when installed, else the source tree; ENCLOSE_DATA_DIR overrides.
std::string data_dir();
/// data_dir() + "/" + relative.
std::string data_path(const std::string& relative);

/// The interpreter that draws figures: $ENCLOSE_PYTHON, else python3 (or python) on PATH;
/// throws std::runtime_error saying how to get one.
std::string python_for_plots();
/// Runs tools/SCRIPT_NAME (or $OVERRIDE_ENV) on `dir`; throws std::runtime_error with a
/// one-line reason (no interpreter, no matplotlib, the script failed).
void draw_figures(const std::string& script_name, const char* override_env, const std::filesystem::path& dir);
/// draw_figures after a job's own files: a failure is a warning naming `complete_files`,
/// never fatal.
void run_plot_script(const std::string& script_name, const char* override_env, const std::filesystem::path& dir,
                     const std::string& complete_files);

}  // namespace enclose::jobs
