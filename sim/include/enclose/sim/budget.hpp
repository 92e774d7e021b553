#pragma once
/// @file
/// The vision loop's error budget: a vision scenario run again with the loop's
/// imperfections added one at a time (ideal continuous measurements; sampled at the
/// control rate; prediction between frames; the camera loop with its pan servo; encoder
/// noise; the neighbour link; perception), so that the change from one step to the next
/// is what that imperfection costs. The steps run as the cases of a sweep (sweep.hpp), so
/// the local pool or Slurm runs them and any one is reproduced by `enclose run` with the
/// step's overrides. `enclose budget` (tools/) schedules them; this file says what each
/// step is and turns the finished runs into budget.json and budget.csv.

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "enclose/sim/model.hpp"
#include "enclose/sim/sweep.hpp"

namespace enclose::sim {

/// One step of the budget: the imperfection it adds, and the --set overrides of the
/// scenario that make its run (applied after the budget's own fixed overrides).
struct BudgetStep {
  std::string name;  ///< "ideal_continuous", "sampled", ...: the sweep's case name
  std::string adds;  ///< what this step adds to the one before, for people
  std::vector<std::string> set;
};

/// The seven steps for `model`, the last the scenario itself. ConfigError (one line,
/// naming `scenario_file`) when the scenario is not a vision scenario.
std::vector<BudgetStep> budget_steps(const Model& model, const std::string& scenario_file);

/// The sweep file that runs the steps: the scenario as base, `fixed` ("KEY=VALUE", the
/// command's --set and --duration) for every step, each step a case run with each of
/// `seeds` (the scenario's own measurement seed first keeps each step's first run equal
/// to `enclose run` of the scenario with that step's overrides).
std::string budget_sweep_yaml(const std::string& scenario_path, const std::string& name,
                              const std::vector<std::string>& fixed, const std::vector<BudgetStep>& steps,
                              const std::vector<long long>& seeds);

/// budget.json and budget.csv in `dir` (the sweep's folder) from its finished runs, and
/// the budget as JSON: one row per step (medians over its seeds' runs) with the tail figures (max |e_beta|, |e_alpha|
/// of the controlled pairs and of the closing pair over the tail window), the minimum
/// safety and precision margins, whether safety and precision were kept, the change
/// from the step before, and the measurement errors of the vision steps; then, per tail
/// figure, the step that adds the most to it. A step whose run failed or is missing has
/// its state and no figures.
nlohmann::json collect_budget(const SweepSpec& spec, const std::vector<SweepRun>& runs, const std::string& dir,
                              const std::vector<BudgetStep>& steps);

}  // namespace enclose::sim
