#pragma once
// The enclose CLI's subcommands: each registers its options on the app and
// returns the function that runs it (exit code).
#include <CLI/CLI.hpp>
#include <functional>

namespace enclose::tools {

using Command = std::function<int()>;

Command add_run_command(CLI::App& app);
Command add_render_command(CLI::App& app);
Command add_dataset_command(CLI::App& app);

/// Creates `dir` (its parent must exist); throws std::runtime_error with a one-line message.
void make_output_dir(const std::string& dir, const std::string& option);

}  // namespace enclose::tools
