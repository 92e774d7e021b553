#pragma once
// Runs the real `enclose` binary for the CLI tests: exit code and stderr.
#include <fcntl.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace enclose::testing {

struct CliResult {
  int code;
  std::string err;  ///< everything the command wrote to stderr
};

/// The whole file, byte for byte ("" when it cannot be read).
inline std::string read_text(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

/// A CSV file's rows, each split at its commas (a trailing comma ends in an empty cell); no
/// quoting, as the project's own tables have none.
inline std::vector<std::vector<std::string>> read_csv(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::vector<std::vector<std::string>> rows;
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> cells;
    std::istringstream cells_of(line);
    for (std::string cell; std::getline(cells_of, cell, ',');) cells.push_back(cell);
    if (!line.empty() && line.back() == ',') cells.emplace_back();
    rows.push_back(cells);
  }
  return rows;
}

/// An empty folder of this test process under the temporary directory.
inline std::filesystem::path fresh_temp_dir(const std::string& tag) {
  std::filesystem::path d =
      std::filesystem::temp_directory_path() / ("enclose_" + tag + "_" + std::to_string(getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

inline CliResult run_cli(const std::string& args) {
  // A file per process and call: ctest runs the test cases in parallel processes.
  static int calls = 0;
  const std::filesystem::path err =
      std::filesystem::temp_directory_path() /
      ("enclose_cli_" + std::to_string(getpid()) + "_" + std::to_string(calls++) + ".err");
  const std::string cmd = std::string(ENCLOSE_CLI) + " " + args + " >/dev/null 2>'" + err.string() + "'";
  const int status = std::system(cmd.c_str());
  std::ifstream f(err);
  std::stringstream s;
  s << f.rdbuf();
  std::filesystem::remove(err);
  return {WEXITSTATUS(status), s.str()};
}

/// Holds `dir`/.lock as a live enclose does (flock on an open descriptor, its pid and host
/// in the file) until the returned descriptor is closed; -1 where it cannot.
inline int hold_folder_lock(const std::filesystem::path& dir) {
  const int fd = ::open((dir / ".lock").c_str(), O_CREAT | O_RDWR, 0644);
  if (fd < 0) return -1;
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd);
    return -1;
  }
  char host[256] = {};
  gethostname(host, sizeof host - 1);
  const std::string text = std::to_string(::getpid()) + " " + host + "\n";
  if (::write(fd, text.data(), text.size()) != static_cast<ssize_t>(text.size())) {
    ::close(fd);
    return -1;
  }
  return fd;
}

}  // namespace enclose::testing
