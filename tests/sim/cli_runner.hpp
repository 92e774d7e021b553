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

inline CliResult run_cli(const std::string& args) {
  // A file per process and call: ctest runs the test cases in parallel processes.
  static int calls = 0;
  const std::filesystem::path err = std::filesystem::temp_directory_path() /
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
