#pragma once
// Runs the real `enclose` binary for the CLI tests: exit code and stderr.
#include <unistd.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace enclose::testing {

struct CliResult {
  int code;
  std::string err;  ///< everything the command wrote to stderr
};

/// The whole file as text ("" when it cannot be read).
inline std::string read_text(const std::filesystem::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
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

}  // namespace enclose::testing
