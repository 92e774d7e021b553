#pragma once
/// @file
/// Scenario files (YAML) to a validated sim::Model, and back.
///
/// Every rule is checked before any work starts; a failure throws ConfigError
/// whose message is one line naming the file, the key, the value and the rule.
/// The format is documented in datasets/scenarios/README.md.

#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "enclose/config/config_error.hpp"
#include "enclose/config/scalar_expression.hpp"
#include "enclose/sim/file_readers.hpp"
#include "enclose/sim/model.hpp"

namespace YAML {
class Node;
}

namespace enclose::sim {

/// Bad configuration or input (config/config_error.hpp): sim's name for it.
using ConfigError = config::ConfigError;
using InitialConditionError = config::InitialConditionError;

/// Command-line overrides applied before validation, so they are validated too.
struct ScenarioOverrides {
  double duration = -1.0;  ///< < 0: keep the file's
  std::string mode;        ///< "": keep; else "continuous" or "sampled"
  double rtol = -1.0;      ///< < 0: keep
  /// "KEY.PATH=VALUE" (--set): VALUE is YAML (a number, an expression such as pi/3, a list
  /// [1, 2, pi/3], a mapping) written at KEY.PATH of the document before it is read, so
  /// it meets the file's own validation. Path components are map keys or list indices
  /// from 0 (robots.list.2.pose or robots.list[2].pose).
  std::vector<std::string> set;
  /// >= 0 (--seed): measurement.seed and robots.generate.seed, from which every random
  /// stream of the run is derived.
  long long seed = -1;
};

/// Applies ScenarioOverrides::set to a parsed document; ConfigError naming the option.
void apply_set_overrides(YAML::Node& root, const std::vector<std::string>& set);

/// Loads and validates a scenario file. `readers` read the other files it may name (a
/// camera calibration): the vision layer's sim::vision_file_readers() in programs that
/// have it; without them such a key is refused.
Model load_scenario(const std::string& path, const ScenarioOverrides& overrides = {}, const FileReaders& readers = {});

/// Parses and validates scenario text; `name_for_messages` stands in for the file name.
Model parse_scenario(const std::string& yaml_text, const std::string& name_for_messages,
                     const ScenarioOverrides& overrides = {}, const FileReaders& readers = {});

/// Every field of a model, derived law settings included, as (path, exact value) rows in a
/// fixed order: two models are equal when their rows are, and the first differing row
/// names the field (the config round-trip test compares loaded, emitted and reloaded
/// models with it).
std::vector<std::pair<std::string, std::string>> model_fields(const Model& m);

/// The fully resolved scenario (every default filled in, angles in radians) as
/// YAML that parse_scenario() reads back to the same model.
std::string resolved_scenario_yaml(const Model& model);

using config::parse_scalar_expression;  ///< scalar_expression.hpp

}  // namespace enclose::sim
