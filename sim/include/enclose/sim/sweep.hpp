#pragma once
/// @file
/// Parameter studies: a sweep file (a base scenario, grid and random axes, seeds or
/// samples) expanded into independent runs, one run executed into its own folder, and
/// the runs' summaries aggregated into sweep.csv and sweep_summary.json. How the runs are
/// scheduled (a local process pool, a Slurm job array) is the CLI's business
/// (tools/sweep_command.cpp); everything here is deterministic in the sweep file alone,
/// so any process can execute run i of a sweep and get the same run. The format is
/// documented in datasets/sweeps/README.md.

#include <nlohmann/json.hpp>

#include <atomic>
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "enclose/config/field_rules.hpp"

namespace enclose::sim {

struct SweepSpec;
namespace detail {
class Reader;
/// `seeds:` as its YAML text: a count, or a non-empty list of seeds (sweep.cpp).
void read_seeds(const Reader& r, const std::string& text, SweepSpec& s);
}  // namespace detail

/// One random axis: uniform [a, b], normal (mean a, std b), or a choice among values.
struct RandomAxis {
  enum class Kind { uniform, normal, choice };
  std::string key;
  Kind kind = Kind::uniform;
  double a = 0.0, b = 0.0;
  std::vector<std::string> choices;  ///< YAML text of each value
};

/// A named set of overrides (`cases:`).
struct SweepCase {
  std::string name;
  std::vector<std::pair<std::string, std::string>> set;  ///< KEY.PATH -> VALUE (YAML text), in the file's order
};

struct SweepSpec {
  std::string file;  ///< the sweep file, for messages
  std::string name;
  std::string base;  ///< the base scenario's path (relative paths are relative to the sweep file)
  std::vector<std::pair<std::string, std::string>> fixed;  ///< `set:` KEY.PATH -> VALUE applied to every run
  std::vector<std::pair<std::string, std::vector<std::string>>> grid;  ///< key -> values (YAML text)
  /// `cases:`: the grid's first axis, named "case", whose values are the cases' names (a
  /// run's params hold the name; set() expands it into the case's overrides).
  std::vector<SweepCase> cases;
  std::vector<RandomAxis> random;
  int seeds = 0;                     ///< > 0: every grid point run with --seed 1..seeds (or seed_list's)
  std::vector<long long> seed_list;  ///< `seeds: [7, 9]`: these seeds, not 1..seeds
  int samples = 0;                   ///< > 0: this many runs per grid point, each with its own draws and seed
  std::uint64_t seed = 1;            ///< of the random axes' draws and of the samples' seeds
  bool all_outputs = false;          ///< outputs: all (trajectory.csv and events.csv per run too)

  /// Runs per grid point.
  int repeats() const { return seeds > 0 ? seeds : (samples > 0 ? samples : 1); }
  /// Runs in all: the grid's points times repeats() (a sweep file may hold at most 1000000).
  long long runs() const {
    long long total = repeats();
    for (const auto& axis : grid) {
      total *= static_cast<long long>(axis.second.size());
      if (total > 1000000000000ll) break;  // past any limit already; no overflow
    }
    return total;
  }
};

/// The field lists (enclose/sim/archive.hpp walks them); the rules between fields, and the
/// cases' axis, are sweep.cpp's (check_sweep).
template <class A>
void describe(A& a, RandomAxis& x) {
  // One of three keys names the distribution; each list is read only where given.
  std::vector<double> uniform, normal;
  if (x.kind == RandomAxis::Kind::uniform) uniform = {x.a, x.b};
  if (x.kind == RandomAxis::Kind::normal) normal = {x.a, x.b};
  a.values("uniform", uniform);
  a.values("normal", normal);
  a.texts("choice", x.choices, "must be a non-empty list of values");
  a.check([&](const auto& r, const auto& map, const std::string& path) {
    if (map.size() != 1)
      r.fail(path, r.excerpt(map), "must be one of {uniform: [a, b]}, {normal: [mean, std]}, {choice: [...]}");
    const bool is_uniform = map["uniform"].IsDefined(), is_normal = map["normal"].IsDefined();
    x.kind = is_uniform ? RandomAxis::Kind::uniform : is_normal ? RandomAxis::Kind::normal : RandomAxis::Kind::choice;
    if (x.kind == RandomAxis::Kind::choice) return;
    const std::vector<double>& ab = is_uniform ? uniform : normal;
    const std::string at = r.join(path, is_uniform ? "uniform" : "normal");
    if (ab.size() != 2) r.fail(at, r.excerpt(map.begin()->second), "must be a list of 2 numbers");
    x.a = ab[0];
    x.b = ab[1];
    if (is_uniform && !(x.a <= x.b)) r.fail(at, r.excerpt(map["uniform"]), "must be [a, b] with a <= b");
    if (is_normal && !(x.b >= 0)) r.fail(at, r.excerpt(map["normal"]), "must be [mean, std] with std >= 0");
  });
}

template <class A>
void describe(A& a, SweepCase& c) {
  a.required("name", "missing (required): the case's name");
  a.text("name", c.name);
  a.entries("set", c.set, "must be a mapping of keys",
            [](auto& e, std::string& value, const std::string&) { e.text(value); });
}

template <class A>
void describe(A& a, SweepSpec& s) {
  a.text("name", s.name);
  a.required("base", "missing (required): the base scenario file");
  a.text("base", s.base);
  a.entries("set", s.fixed, "must be a mapping of keys",
            [](auto& e, std::string& value, const std::string&) { e.text(value); });
  a.list(
      "cases", s.cases, "must be a non-empty list of {name: NAME, set: {KEY.PATH: VALUE}} ([]: none)",
      [](auto& c, SweepCase& k, int, int) { describe(c, k); }, [](int, int) { return SweepCase(); });
  // The file's grid: the spec's axes but the cases' ("case", first; check_sweep adds it).
  std::vector<std::pair<std::string, std::vector<std::string>>> grid(
      s.grid.begin() + (!s.cases.empty() && !s.grid.empty() && s.grid.front().first == "case"), s.grid.end());
  a.entries("grid", grid, "must be a mapping of keys",
            [](auto& e, std::vector<std::string>& values, const std::string&) {
              e.texts(values, "must be a non-empty list of values");
            });
  s.grid = grid;
  std::vector<std::pair<std::string, RandomAxis>> random;
  for (const RandomAxis& x : s.random) random.emplace_back(x.key, x);
  a.entries("random", random, "must be a mapping of keys", [](auto& e, RandomAxis& x, const std::string& key) {
    x.key = key;
    e.fields([&](auto& f) { describe(f, x); });
  });
  s.random.clear();
  for (const auto& kv : random) s.random.push_back(kv.second);
  // `seeds:` a count (--seed 1..N) or a list of seeds: its text, read by check_sweep.
  std::string seeds = s.seed_list.empty() ? std::to_string(s.seeds) : "";
  for (std::size_t i = 0; i < s.seed_list.size(); ++i)
    seeds += (i ? ", " : "[") + std::to_string(s.seed_list[i]) + (i + 1 == s.seed_list.size() ? "]" : "");
  a.value("seeds", [&](auto& e) { e.text(seeds); });
  a.check([&](const auto& r, const auto&, const std::string&) { detail::read_seeds(r, seeds, s); });
  a.whole("samples", s.samples, 0, 1000000);
  a.count("seed", s.seed);
  a.choice("outputs", s.all_outputs, config::Names<bool>{{"summary", false}, {"all", true}});
}

/// One run of a sweep: what it overrides in the base scenario.
struct SweepRun {
  int index = 0;
  std::vector<std::pair<std::string, std::string>> params;  ///< every axis: key -> value (YAML text)
  long long seed = 1;
  int grid_point = 0;  ///< index into the grid's cartesian product

  /// The --set list of this run: the sweep's fixed overrides, then its axes (a case: its
  /// overrides, in the order written).
  std::vector<std::string> set(const SweepSpec& spec) const;
};

/// Reads and validates a sweep file; ConfigError with the usual one-line messages. The
/// base scenario is loaded once with its first run's overrides, so a bad key or value
/// fails here, before any run starts.
SweepSpec load_sweep_spec(const std::string& path);

/// The runs, in index order: grid points in row-major order (first axis slowest), each
/// repeated SweepSpec::repeats() times.
std::vector<SweepRun> expand_sweep(const SweepSpec& spec);

/// What a finished (or failed) run left in its folder's status.json.
struct RunStatus {
  std::string state;  ///< "ok", "failed", "interrupted", or "missing" (no status.json)
  std::string error;  ///< the one-line message of a failed run
  std::string config_hash;
  std::string version;
  double wall_time_s = 0.0;
};

/// The folder of run i under a sweep folder: DIR/runs/000042.
std::string run_folder(const std::string& sweep_dir, int index);

// Executing a run into its folder is the CLI's (tools/sweep_command.cpp): the same run
// folder writer as `enclose run` (tools/run_folder.hpp).

/// The hash of a resolved scenario's text (FNV-1a, 16 hex digits): status.json's config_hash.
std::string config_hash(const std::string& config_yaml);

/// The resolved scenario of a run and its hash, as --resume compares them.
std::string run_config_hash(const SweepSpec& spec, const SweepRun& run);

RunStatus read_run_status(const std::string& sweep_dir, int index);

/// What one finished run's summary.json says of its constraints; absent fields are NaN.
struct RunFigures {
  bool safety_kept = false, precision_kept = false;
  double tail_radial = NAN, tail_alpha = NAN, tail_closing = NAN;  ///< max |e| over the tail window
  double min_safety_margin = NAN, min_precision_margin = NAN;      ///< over robots and pairs
  double guard_events = NAN, wall = NAN, min_robot_target = NAN, min_robot_robot = NAN;
};
RunFigures run_figures(const nlohmann::json& summary);

/// The q-quantile of `v` by linear interpolation between order statistics (numpy's
/// default); NaN for an empty `v`.
double quantile(std::vector<double> v, double q);

/// 95% Wilson score interval of k successes in n trials.
std::pair<double, double> wilson_interval(long long k, long long n, double z = 1.959963984540054);

/// sweep.csv (one row per run: index, seed, axes, state, summary fields, error) and
/// sweep_summary.json (rates with Wilson intervals, quantiles, per grid-axis value,
/// failed and missing runs) from the runs' folders.
nlohmann::json collect_sweep(const SweepSpec& spec, const std::vector<SweepRun>& runs, const std::string& sweep_dir);

}  // namespace enclose::sim
