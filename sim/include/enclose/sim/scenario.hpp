#pragma once
/// @file
/// Scenario files (YAML) to a validated sim::Model, and back.
///
/// Every rule is checked before any work starts; a failure throws ConfigError
/// whose message is one line naming the file, the key, the value and the rule.
/// The format is documented in datasets/scenarios/README.md.

#include <stdexcept>
#include <string>

#include "enclose/sim/model.hpp"

namespace YAML {
class Node;
}

namespace enclose::sim {

/// Bad configuration or input: the message is the whole one-line diagnosis.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Command-line overrides applied before validation, so they are validated too.
struct ScenarioOverrides {
  double duration = -1.0;  ///< < 0: keep the file's
  std::string mode;        ///< "": keep; else "continuous" or "sampled"
  double rtol = -1.0;      ///< < 0: keep
};

/// Loads and validates a scenario file.
Model load_scenario(const std::string& path, const ScenarioOverrides& overrides = {});

/// Parses and validates scenario text; `name_for_messages` stands in for the file name.
Model parse_scenario(const std::string& yaml_text, const std::string& name_for_messages,
                     const ScenarioOverrides& overrides = {});

/// The fully resolved scenario (every default filled in, angles in radians) as
/// YAML that parse_scenario() reads back to the same model.
std::string resolved_scenario_yaml(const Model& model);

/// Parses an angle or length scalar: a number, or an expression such as
/// "pi/9", "-2*pi/3", "11*pi/24", "7 deg". Throws std::invalid_argument.
double parse_scalar_expression(const std::string& text);

}  // namespace enclose::sim
