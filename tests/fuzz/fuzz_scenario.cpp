// Fuzz target: scenario files (sim::parse_scenario), every check of the loader included.
#include <cstddef>
#include <cstdint>
#include <string>

#include "enclose/sim/scenario.hpp"
#include "fuzz_check.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  enclose::fuzz::expect_parsed_or_named_error("scenario.yaml", [&] {
    const enclose::sim::Model model = enclose::sim::parse_scenario(text, "scenario.yaml", {});
    // What was accepted must emit and read back (config.yaml of every run).
    enclose::sim::parse_scenario(enclose::sim::resolved_scenario_yaml(model), "scenario.yaml", {});
  });
  return 0;
}
