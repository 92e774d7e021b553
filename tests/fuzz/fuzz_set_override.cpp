// Fuzz target: `--set KEY.PATH=VALUE` overrides (sim::apply_set_overrides, then the
// scenario's own validation of what they wrote), on the README's default scenario. Each
// line of the input is one --set value. An error must be one line, naming the option
// (`--set ...`) or the scenario file the value landed in.
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>
#include <vector>

#include "enclose/sim/scenario.hpp"
#include "fuzz_check.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string scenario = std::string(ENCLOSE_SOURCE_DIR) + "/datasets/scenarios/paper_matlab.yaml";
  std::vector<std::string> set;
  std::istringstream lines(std::string(reinterpret_cast<const char*>(data), size));
  for (std::string line; std::getline(lines, line) && set.size() < 16;) set.push_back(line);
  enclose::sim::ScenarioOverrides overrides;
  overrides.set = set;
  enclose::fuzz::expect_parsed_or_named_error({"--set ", scenario},
                                              [&] { enclose::sim::load_scenario(scenario, overrides); });
  return 0;
}
