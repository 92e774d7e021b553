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
#include "report_page.hpp"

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

std::string default_out(const std::string& name) {
  std::error_code ec;
  fs::create_directories("runs", ec);
  if (ec)
    throw std::runtime_error("--out: not given, and its default folder runs/ cannot be created (" + ec.message() + ")");
  return "runs/" + name;
}

namespace {

// Every executable `name` on PATH, in PATH's order.
std::vector<std::string> on_path(const std::string& name) {
  const char* path = std::getenv("PATH");
  const std::string dirs = path ? path : "/usr/local/bin:/usr/bin:/bin";
  std::vector<std::string> found;
  std::size_t start = 0;
  while (start <= dirs.size()) {
    std::size_t end = dirs.find(':', start);
    if (end == std::string::npos) end = dirs.size();
    const std::string dir = dirs.substr(start, end - start);
    const fs::path candidate = fs::path(dir.empty() ? "." : dir) / name;
    if (::access(candidate.c_str(), X_OK) == 0 && !fs::is_directory(candidate)) found.push_back(candidate.string());
    start = end + 1;
  }
  return found;
}

// Runs argv (argv[0] a path) and returns its exit status (127 when it cannot start);
// `silent` sends its output to /dev/null.
int run_process(const std::vector<std::string>& argv, bool silent) {
  std::cout.flush();
  std::cerr.flush();
  const pid_t pid = ::fork();
  if (pid < 0) return 127;
  if (pid == 0) {
    if (silent) {
      const int null = ::open("/dev/null", O_WRONLY);
      if (null >= 0) {
        ::dup2(null, STDOUT_FILENO);
        ::dup2(null, STDERR_FILENO);
      }
    }
    std::vector<char*> args;
    args.reserve(argv.size() + 1);
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    ::execv(args[0], args.data());
    ::_exit(127);
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {}
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

}  // namespace

namespace {
bool has_matplotlib(const std::string& python) { return run_process({python, "-c", "import matplotlib"}, true) == 0; }
}  // namespace

std::string python_for_plots() {
  if (const char* env = std::getenv("ENCLOSE_PYTHON"); env && *env) {
    std::string py = env;
    if (py.find('/') == std::string::npos) {
      const std::vector<std::string> found = on_path(py);
      if (!found.empty()) py = found.front();
    }
    if (::access(py.c_str(), X_OK) != 0)
      throw std::runtime_error(std::string("ENCLOSE_PYTHON = '") + env + "': not an executable interpreter");
    if (!has_matplotlib(py))
      throw std::runtime_error("ENCLOSE_PYTHON = '" + py + "' has no matplotlib (its pip install matplotlib, or " +
                               "apt-get install python3-matplotlib and unset ENCLOSE_PYTHON)");
    return py;
  }
  // The first python3 on PATH that has matplotlib: a virtual environment or pyenv shim
  // ahead of Debian's python3 may lack it.
  std::vector<std::string> candidates = on_path("python3");
  for (const std::string& py : on_path("python")) candidates.push_back(py);
  for (const std::string& py : candidates)
    if (has_matplotlib(py)) return py;
  if (candidates.empty())
    throw std::runtime_error("no python3 on PATH (apt-get install python3-matplotlib, or set ENCLOSE_PYTHON)");
  throw std::runtime_error("no python3 on PATH has matplotlib (tried " + candidates.front() +
                           (candidates.size() > 1 ? " and " + std::to_string(candidates.size() - 1) + " more" : "") +
                           "; apt-get install python3-matplotlib, or set ENCLOSE_PYTHON)");
}

void draw_figures(const std::string& script_name, const char* override_env, const fs::path& dir) {
  const char* env = std::getenv(override_env);
  const std::string script = env ? env : data_path("tools/" + script_name);
  const std::string python = python_for_plots();
  verbose_note("drawing: " + python + " " + script + " " + dir.string());
  const int rc = run_process({python, script, dir.string()}, output_level() == OutputLevel::quiet);
  if (rc != 0)
    throw std::runtime_error(script + " " + dir.string() + " failed (exit " + std::to_string(rc) +
                             (output_level() == OutputLevel::quiet ? "; run without -q to see why)" : ")"));
}

void run_plot_script(const std::string& script_name, const char* override_env, const fs::path& dir,
                     const std::string& complete_files) {
  try {
    draw_figures(script_name, override_env, dir);
  } catch (const std::runtime_error& e) {
    std::cerr << "enclose: warning: no figures: " << e.what() << "; " << complete_files << " are complete\n";
  }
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
