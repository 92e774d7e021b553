// Fuzz target: sweep files (sim::load_sweep_spec, its base scenario loaded with run 0's
// overrides, and the runs it expands to). The input is written as sweeps/input.yaml beside
// a scenarios/ link to the shipped scenarios, so the shipped sweeps' `base:
// ../scenarios/...` resolve as they do in the repository.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "enclose/sim/sweep.hpp"
#include "fuzz_check.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace fs = std::filesystem;
  static const fs::path root = [] {
    const fs::path dir = fs::temp_directory_path() / ("enclose_fuzz_sweep_" + std::to_string(getpid()));
    fs::create_directories(dir / "sweeps");
    std::error_code ignored;
    fs::create_directory_symlink(fs::path(ENCLOSE_SOURCE_DIR) / "datasets" / "scenarios", dir / "scenarios", ignored);
    return dir;
  }();
  const std::string path = (root / "sweeps" / "input.yaml").string();
  enclose::fuzz::write_input(path, data, size);
  enclose::fuzz::expect_parsed_or_named_error(path.c_str(), [&] {
    const enclose::sim::SweepSpec spec = enclose::sim::load_sweep_spec(path);
    // The loader bounds a sweep at a million runs; expanded here only up to 1000, which
    // exercises every path of the expansion at a few ms an input (10000 ran at 11 inputs/s
    // under the sanitizers).
    if (spec.runs() <= 1000) enclose::sim::expand_sweep(spec);
  });
  return 0;
}
