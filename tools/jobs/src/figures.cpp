// Where the data a job defaults to lives, and the Python that draws the figures
// (tools/plot_*.py), found on PATH or in ENCLOSE_PYTHON.
#include "enclose/jobs/figures.hpp"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <stdexcept>
#include <vector>

#include "enclose/jobs/output_level.hpp"

namespace fs = std::filesystem;

namespace enclose::jobs {

std::string data_dir() {
  // An installed enclose (PREFIX/bin/enclose) reads PREFIX/share/enclose; a build tree's
  // reads the source tree it was built from. ENCLOSE_DATA_DIR overrides both.
  if (const char* env = std::getenv("ENCLOSE_DATA_DIR")) return env;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path installed = exe.parent_path().parent_path() / "share" / "enclose";
    if (fs::is_directory(installed / "datasets", ec)) return installed.string();
  }
  return ENCLOSE_SOURCE_DIR;
}

std::string data_path(const std::string& relative) { return data_dir() + "/" + relative; }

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

}  // namespace enclose::jobs
