#pragma once
/// @file
/// The error every configuration reader throws (scenario files, image-set specs, sweep
/// files, calibration and telemetry checks): its message is the whole one-line diagnosis,
/// naming the file, the key, the value and the rule.

#include <stdexcept>

namespace enclose::config {

/// Bad configuration or input: the message is the whole one-line diagnosis.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A failure of Assumption 1 (or of Remark 6's heading condition) at t = 0: the initial
/// layout, not the rest of the file, is what is wrong. The generator of initial conditions
/// (robots.generate) rejects such draws and tries again.
class InitialConditionError : public ConfigError {
 public:
  using ConfigError::ConfigError;
};

}  // namespace enclose::config
