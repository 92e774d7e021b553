// What every subcommand shares: -q/-v, the --out default, and the Python that draws the
// figures (tools/plot_*.py), found on PATH or in ENCLOSE_PYTHON.
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cmath>
#include <limits>
#include <sstream>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <optional>
#include <vector>

#include "commands.hpp"
#include "output_files.hpp"

namespace fs = std::filesystem;

namespace enclose::tools {

void add_output_level_flags(CLI::App& app) {
  for (CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
    CLI::Option* quiet = sub->add_flag_callback(
        "-q,--quiet", [] { output_level() = OutputLevel::quiet; },
        "print only warnings and errors (no report on stdout, no progress line)");
    CLI::Option* verbose = sub->add_flag_callback(
        "-v,--verbose", [] { output_level() = OutputLevel::verbose; },
        "also say on stderr what is read, written and run (files, folders, the plotting command)");
    quiet->excludes(verbose);
    add_output_level_flags(*sub);
  }
}

CLI::Validator finite_in(double lo, double hi, bool open_lo, const std::string& what) {
  std::ostringstream name;
  name << (what.empty() ? "NUMBER" : what) << " in " << (open_lo ? "(" : "[") << lo << ", " << hi << "]";
  return CLI::Validator(
      [lo, hi, open_lo, label = name.str()](std::string& text) -> std::string {
        char* end = nullptr;
        errno = 0;
        const double v = std::strtod(text.c_str(), &end);
        if (text.empty() || *end != '\0' || errno == ERANGE || !std::isfinite(v))
          return "'" + text + "' is not a finite number (" + label + ")";
        if (v < lo || v > hi || (open_lo && v == lo)) return "'" + text + "' is outside " + label;
        return "";
      },
      name.str());
}

CLI::Validator integer_in(long long lo, long long hi, const std::string& what) {
  std::ostringstream name;
  name << "INTEGER";
  if (hi == std::numeric_limits<long long>::max())
    name << " >= " << lo;
  else
    name << " in [" << lo << ", " << hi << "]";
  if (!what.empty()) name << " (" << what << ")";
  return CLI::Validator(
      [lo, hi, label = name.str()](std::string& text) -> std::string {
        char* end = nullptr;
        errno = 0;
        const long long v = std::strtoll(text.c_str(), &end, 10);
        if (text.empty() || *end != '\0' || errno == ERANGE) return "'" + text + "' is not an " + label;
        if (v < lo || v > hi) return "'" + text + "' is outside " + label;
        return "";
      },
      name.str());
}

Command add_plot_command(CLI::App& app) {
  auto dir = std::make_shared<std::string>();
  CLI::App* cmd = app.add_subcommand(
      "plot", "Re-draw the figures of a run, a replay, an edge-bench, a budget or a sweep folder from its files");
  cmd->add_option("dir", *dir, "the folder (enclose run, replay, edge-bench, budget or sweep wrote it)")->required();
  return [dir]() -> int {
    const fs::path d(*dir);
    if (!fs::is_directory(d)) throw std::invalid_argument(*dir + ": not a folder");
    struct Kind {
      const char* marker;  ///< the file that says which command wrote the folder
      const char* script;
      const char* env;
      const char* figures;
    };
    const Kind kinds[] = {
        {"trajectory.csv", "plot_run.py", "ENCLOSE_PLOT_SCRIPT", "trajectories.png, inputs.png, errors.png"},
        {"measurements.csv", "plot_replay.py", "ENCLOSE_PLOT_REPLAY", "measurements.png"},
        {"results.csv", "plot_edge_bench.py", "ENCLOSE_PLOT_EDGE_BENCH", "error_vs_distance.png, error_vs_noise.png"},
        {"budget.csv", "plot_budget.py", "ENCLOSE_PLOT_BUDGET_SCRIPT", "budget.png"},  // before sweep.csv: it has both
        {"sweep.csv", "plot_sweep.py", "ENCLOSE_PLOT_SWEEP_SCRIPT", "the sweep's figures"},
    };
    for (const Kind& k : kinds) {
      if (!fs::exists(d / k.marker)) continue;
      try {
        draw_figures(k.script, k.env, d);
      } catch (const std::runtime_error& e) {
        throw OutputError(e.what());  // the folder is fine; the plotting is not: exit 1
      }
      if (!quiet()) std::cout << "figures    " << d.string() << "/ (" << k.figures << ")\n";
      // The page embeds its figures: drawn again around the new ones.
      if (rebuild_report_page(d) && !quiet()) std::cout << "page       " << (d / "report.html").string() << "\n";
      return 0;
    }
    throw std::invalid_argument(*dir +
                                ": no trajectory.csv, measurements.csv, results.csv, budget.csv or sweep.csv: not a "
                                "folder of enclose run, replay, edge-bench, budget or sweep");
  };
}

}  // namespace enclose::tools
