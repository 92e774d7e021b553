#pragma once
/// @file
/// `enclose run SCENARIO` as a library call: the scenario simulated into its run folder
/// (run_folder.hpp: config.yaml, trajectory.csv, events.csv, vision.csv for a vision run,
/// columns.json, summary.json), the figures and report.html. What a program adds beside the
/// folder's tables (the CLI's video, bag, progress line, second render process) comes in
/// as RunAddOns.
#include <atomic>
#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "enclose/config/field_rules.hpp"
#include "enclose/jobs/run_folder.hpp"
#include "enclose/sim/model.hpp"
#include "enclose/sim/report.hpp"
#include "enclose/sim/scenario.hpp"
#include "enclose/sim/simulator.hpp"
#include "enclose/sim/state.hpp"
#include "enclose/sim/vision_source.hpp"

namespace enclose::jobs {

struct RunConfig {
  std::string scenario;              ///< the scenario file
  sim::ScenarioOverrides overrides;  ///< --duration, --mode, --rtol, --set, --seed
  std::string out;                   ///< the run folder ("": runs/<scenario name>; its parent must exist)
  bool long_format = false;          ///< trajectory_long.csv too
  bool plots = true;                 ///< the PNG figures (python3 with matplotlib)
};

/// The field list (enclose/sim/archive.hpp walks it): the run as a file (the scenario's
/// own settings are the scenario's; these are what the command line adds to them).
template <class A>
void describe(A& a, RunConfig& c) {
  a.text("scenario", c.scenario);
  a.group(
      "overrides",
      [&](auto& o) {
        sim::ScenarioOverrides& v = c.overrides;
        o.number("duration", v.duration);  // < 0: the scenario's
        o.optional_text("mode", v.mode);
        o.number("rtol", v.rtol);
        o.words("set", v.set, {}, "");
        double seed = static_cast<double>(v.seed);
        o.number("seed", seed,
                 config::Rule{config::Rule::Kind::whole, -1, 9007199254740992.0}.worded(
                     "must be an integer 0 .. 2^53 (-1: the scenario's)"));
        v.seed = static_cast<long long>(seed);
      },
      config::Style::block);
  a.optional_text("out", c.out);
  a.flag("long_format", c.long_format);
  a.flag("plots", c.plots);
}

/// What a program adds to a run beside its folder's tables. Each call may throw (naming
/// its option) for a run it cannot serve; the run folder then holds what was written.
class RunAddOn {
 public:
  virtual ~RunAddOn() = default;
  /// The measurement source is made (`vision`: its camera loop; nullptr for an ideal run),
  /// before the tables' headers are complete.
  virtual void source_made(const sim::Model&, sim::VisionMeasurementSource* /*vision*/) {}
  /// Its observers, after the folder's tables and the metrics, before the first step.
  virtual void observe(const sim::Model&, sim::VisionMeasurementSource* /*vision*/,
                       const std::filesystem::path& /*out*/, sim::ObserverList&) {}
  /// The simulation has ended (run out, interrupted, or failed midway, the run's error then
  /// rethrown after every add-on's close): its files closed, before the summary, while the
  /// measurement source is alive.
  virtual void close() {}
};

struct RunReport {
  std::string out;  ///< the run folder written (absolute)
  sim::Model model;
  nlohmann::json summary;  ///< summary.json
  sim::RunInfo info;
  sim::State final_state;
  double simulated_until = 0;  ///< the last time observed [s]
  bool violated_safety = false, violated_precision = false;
  std::size_t vision_images = 0;  ///< camera images rendered and perceived (0: an ideal run)
};

/// Loads the scenario (throws naming the file and key) and runs it into its folder (an
/// earlier run's files there removed first; a folder another run writes is refused). A
/// failed write throws OutputError naming the file; every row file keeps whole rows. `stop`,
/// where set, ends the simulation at its next step and the folder is finished with what was
/// simulated (report.info.interrupted).
RunReport run(const RunConfig& config, const std::atomic<bool>* stop = nullptr,
              const std::vector<RunAddOn*>& add_ons = {});

/// One scenario simulated into its folder, what run() and every run of a sweep do: the
/// metrics, the measurement source (the cameras, their frames logged to the folder's
/// vision.csv where it holds one, or the ideal source), the add-ons, the simulation and
/// summary.json. `scenario` is the file the model came from (summary.json names it).
/// The report's `model` is left empty (the caller has it).
RunReport execute_run(const sim::Model& model, RunFolder& folder, const std::string& scenario,
                      const std::atomic<bool>* stop, const std::vector<RunAddOn*>& add_ons = {});

/// The scenario `config` names with its overrides applied (what run() simulates).
sim::Model load_run_model(const RunConfig& config);

}  // namespace enclose::jobs
