#include "enclose/sim/vision_readers.hpp"
#include "enclose/sim/sweep.hpp"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <random>
#include <sstream>

#include "enclose/sim/metrics.hpp"
#include "enclose/sim/columns.hpp"
#include "enclose/sim/report.hpp"
#include "enclose/sim/scenario.hpp"
#include "enclose/sim/simulator.hpp"
#include "enclose/sim/vision_source.hpp"
#include "enclose/config/input_checks.hpp"
#include "enclose/sim/archive.hpp"

namespace fs = std::filesystem;

namespace enclose::sim {

using detail::num_str;
using detail::Reader;
using detail::show;

namespace {

// FNV-1a: a hash that is the same in every build, for --resume.
std::string fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

void write_atomically(const fs::path& p, const std::string& text) { write_file_atomically(p.string(), text); }

/// The rules between a sweep file's fields (its field list is sweep.hpp's): the base made
/// absolute, the cases' names and their axis, seeds or samples, the size.
void check_sweep(const Reader& r, SweepSpec& s) {
  const fs::path base = s.base;
  s.base =
      fs::absolute(base.is_absolute() ? base : fs::path(r.file()).parent_path() / base).lexically_normal().string();
  for (const auto& axis : s.grid)
    if (axis.first == "case") r.fail("grid.case", "", "'case' is the axis of `cases:`; name the key otherwise");
  std::vector<std::string> names;
  for (std::size_t i = 0; i < s.cases.size(); ++i) {
    const std::string& name = s.cases[i].name;
    const std::string path = "cases[" + std::to_string(i) + "].name";
    const bool plain = !name.empty() && std::all_of(name.begin(), name.end(), [](unsigned char ch) {
      return std::isalnum(ch) || ch == '_' || ch == '-' || ch == '.';
    });
    if (!plain) r.fail(path, "'" + config::printable(name) + "'", "must be letters, digits, _ - or .");
    if (std::find(names.begin(), names.end(), name) != names.end())
      r.fail(path, "'" + name + "'", "names another case already");
    names.push_back(name);
  }
  if (!s.cases.empty()) s.grid.insert(s.grid.begin(), {"case", names});
  if (s.seeds > 0 && s.samples > 0) r.fail("samples", num_str(s.samples), "give seeds or samples, not both");
  const long long total = s.runs();
  if (total > 1000000) r.fail("grid", std::to_string(total) + " runs", "a sweep may hold at most 1000000 runs");
}

SweepSpec build_sweep_spec(const YAML::Node& root, const Reader& r) {
  r.require_map(root, "");
  SweepSpec s;
  s.file = r.file();
  s.name = fs::path(r.file()).stem().string();
  detail::read_fields(r, root, "", s);
  check_sweep(r, s);
  return s;
}

}  // namespace

std::vector<std::string> SweepRun::set(const SweepSpec& spec) const {
  std::vector<std::string> out;
  for (const auto& [key, value] : spec.fixed) out.push_back(key + "=" + value);
  for (const auto& param : params) {  // (not a structured binding: C++17 lambdas cannot capture one)
    const std::string& value = param.second;
    const auto c = std::find_if(spec.cases.begin(), spec.cases.end(), [&](const auto& e) { return e.name == value; });
    if (param.first == "case" && c != spec.cases.end())
      for (const auto& [key, v] : c->set) out.push_back(key + "=" + v);
    else
      out.push_back(param.first + "=" + value);
  }
  return out;
}

std::vector<SweepRun> expand_sweep(const SweepSpec& spec) {
  long long points = 1;
  for (const auto& g : spec.grid) points *= static_cast<long long>(g.second.size());
  const int R = spec.repeats();
  std::vector<SweepRun> runs;
  runs.reserve(static_cast<std::size_t>(points * R));
  for (long long g = 0; g < points; ++g) {
    for (int k = 0; k < R; ++k) {
      SweepRun run;
      run.index = static_cast<int>(g * R + k);
      run.grid_point = static_cast<int>(g);
      long long rest = g;
      std::vector<std::pair<std::string, std::string>> grid_params(spec.grid.size());
      for (std::size_t a = spec.grid.size(); a-- > 0;) {
        const auto& values = spec.grid[a].second;
        grid_params[a] = {spec.grid[a].first,
                          values[static_cast<std::size_t>(rest % static_cast<long long>(values.size()))]};
        rest /= static_cast<long long>(values.size());
      }
      run.params = grid_params;
      // Each run's draws come from its own stream: any process can expand run i alone.
      std::mt19937_64 rng(spec.seed * 0x9E3779B97F4A7C15ull +
                          static_cast<std::uint64_t>(run.index) * 0xBF58476D1CE4E5B9ull + 1);
      for (const RandomAxis& a : spec.random) {
        std::string v;
        if (a.kind == RandomAxis::Kind::uniform)
          v = detail::shortest_str(std::uniform_real_distribution<double>(a.a, a.b)(rng));
        else if (a.kind == RandomAxis::Kind::normal)
          v = detail::shortest_str(std::normal_distribution<double>(a.a, a.b)(rng));
        else
          v = a.choices[std::uniform_int_distribution<std::size_t>(0, a.choices.size() - 1)(rng)];
        run.params.emplace_back(a.key, v);
      }
      run.seed = !spec.seed_list.empty() ? spec.seed_list[static_cast<std::size_t>(k)]
                 : spec.seeds > 0        ? k + 1
                                         : static_cast<long long>(rng() % 1000000007ull);
      runs.push_back(run);
    }
  }
  return runs;
}

void detail::read_seeds(const Reader& r, const std::string& text, SweepSpec& s) {
  const YAML::Node seeds = YAML::Load(text);
  s.seed_list.clear();
  if (!seeds.IsSequence()) {
    const double v = r.number(seeds, "seeds");
    if (!(v >= 0 && v <= 1000000 && v == std::floor(v)))
      r.fail("seeds", num_str(v), "must be a whole number from 0 to 1000000");
    s.seeds = static_cast<int>(v);
    return;
  }
  if (seeds.size() == 0 || seeds.size() > 1000000)
    r.fail("seeds", show(seeds), "must be a count or a non-empty list of seeds");
  for (std::size_t i = 0; i < seeds.size(); ++i) {
    const double v = r.number(seeds[i], "seeds[" + std::to_string(i) + "]");
    if (!(v >= 0 && v == std::floor(v) && v <= 9007199254740992.0))
      r.fail("seeds[" + std::to_string(i) + "]", num_str(v), "must be an integer 0 .. 2^53");
    s.seed_list.push_back(static_cast<long long>(v));
  }
  s.seeds = static_cast<int>(s.seed_list.size());
}

SweepSpec load_sweep_spec(const std::string& path) {
  SweepSpec spec = detail::parse_document(detail::read_config_file(path, "sweep file"), path, build_sweep_spec);
  // The error_code overload: a name too long for the file system is no such file, not a
  // filesystem_error escaping unnamed (fuzz_sweep's first find).
  std::error_code ec;
  if (!fs::is_regular_file(spec.base, ec))
    throw ConfigError(path + ": base = '" + config::printable(spec.base) + "': no such scenario file");
  const std::vector<SweepRun> runs = expand_sweep(spec);
  ScenarioOverrides ov;
  ov.set = runs.front().set(spec);
  ov.seed = runs.front().seed;
  try {
    load_scenario(spec.base, ov, vision_file_readers());
  } catch (const InitialConditionError&) {
    // A random draw may miss Assumption 1; that run fails on its own, not the sweep.
  } catch (const ConfigError& e) { throw ConfigError(path + ": run 0 of the sweep: " + e.what()); }
  return spec;
}

std::string run_folder(const std::string& sweep_dir, int index) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%06d", index);
  return (fs::path(sweep_dir) / "runs" / buf).string();
}

std::string run_config_hash(const SweepSpec& spec, const SweepRun& run) {
  ScenarioOverrides ov;
  ov.set = run.set(spec);
  ov.seed = run.seed;
  return config_hash(resolved_scenario_yaml(load_scenario(spec.base, ov, vision_file_readers())));
}

std::string config_hash(const std::string& config_yaml) { return fnv1a(config_yaml); }

RunStatus read_run_status(const std::string& sweep_dir, int index) {
  RunStatus st;
  st.state = "missing";
  std::ifstream f(fs::path(run_folder(sweep_dir, index)) / "status.json");
  if (!f) return st;
  try {
    const nlohmann::json j = nlohmann::json::parse(f);
    st.state = j.value("status", "missing");
    st.error = j.value("error", "");
    st.config_hash = j.value("config_hash", "");
    st.version = j.value("version", "");
    st.wall_time_s = j.value("wall_time_s", 0.0);
  } catch (const nlohmann::json::exception&) {
    st.state = "missing";  // torn or foreign: the run did not finish
  }
  return st;
}

std::pair<double, double> wilson_interval(long long k, long long n, double z) {
  if (n <= 0) return {0.0, 1.0};
  const double p = static_cast<double>(k) / n, z2 = z * z, nn = static_cast<double>(n);
  const double centre = (p + z2 / (2 * nn)) / (1 + z2 / nn);
  const double half = z / (1 + z2 / nn) * std::sqrt(p * (1 - p) / nn + z2 / (4 * nn * nn));
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const double pos = q * (v.size() - 1);
  const std::size_t i = static_cast<std::size_t>(std::floor(pos));
  const double f = pos - i;
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

namespace {

nlohmann::json null_if_nan(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

}  // namespace

RunFigures run_figures(const nlohmann::json& s) {
  RunFigures f;
  f.safety_kept = !s.value("violated_safety", true);
  f.precision_kept = !s.value("violated_precision", true);
  // value() returns its default's type: a float NAN would round every figure to float.
  constexpr double none = std::numeric_limits<double>::quiet_NaN();
  f.tail_radial = s.value("max_abs_e_beta_tail", s.value("max_abs_e_rho_tail", none));
  f.tail_alpha = s.value("max_abs_e_alpha_tail", none);
  f.tail_closing = s.value("max_abs_e_alpha_closing_tail", none);
  auto num = [](const nlohmann::json& j, const char* k) {
    return j.contains(k) && j[k].is_number() ? j[k].get<double>() : NAN;
  };
  double ms = INFINITY, mp = INFINITY;
  for (const char* group : {"robots", "pairs"})
    if (s.contains(group))
      for (const nlohmann::json& e : s[group]) {
        const double a = num(e, "min_safety_margin"), b = num(e, "min_precision_margin");
        // null: never measured (violated_safety tells a robot inside the disk apart).
        if (!std::isnan(a)) ms = std::min(ms, a);
        if (!std::isnan(b)) mp = std::min(mp, b);
      }
  f.min_safety_margin = std::isfinite(ms) ? ms : NAN;
  f.min_precision_margin = std::isfinite(mp) ? mp : NAN;
  f.guard_events = num(s, "barrier_guard_events");
  f.wall = num(s, "wall_time_s");
  f.min_robot_target = num(s, "min_robot_target_distance_m");
  f.min_robot_robot = num(s, "min_robot_robot_distance_m");
  return f;
}

namespace {

// Rates and distributions over a set of finished runs.
nlohmann::json aggregate(const std::vector<RunFigures>& v) {
  const long long n = static_cast<long long>(v.size());
  long long safe = 0, prec = 0;
  std::vector<double> tr, ta, tc, ms, mp, ge, wall;
  for (const RunFigures& f : v) {
    safe += f.safety_kept;
    prec += f.precision_kept;
    for (auto [vec, x] : {std::pair<std::vector<double>*, double>{&tr, f.tail_radial},
                          {&ta, f.tail_alpha},
                          {&tc, f.tail_closing},
                          {&ms, f.min_safety_margin},
                          {&mp, f.min_precision_margin},
                          {&ge, f.guard_events},
                          {&wall, f.wall}})
      if (!std::isnan(x)) vec->push_back(x);
  }
  auto rate = [&](long long k) {
    const auto [lo, hi] = wilson_interval(k, n);
    return nlohmann::json{{"kept", k},
                          {"runs", n},
                          {"rate", n ? nlohmann::json(static_cast<double>(k) / n) : nlohmann::json()},
                          {"wilson95", {lo, hi}}};
  };
  auto quantiles = [](const std::vector<double>& x) {
    return nlohmann::json{{"min", null_if_nan(quantile(x, 0))},
                          {"q05", null_if_nan(quantile(x, 0.05))},
                          {"median", null_if_nan(quantile(x, 0.5))},
                          {"q95", null_if_nan(quantile(x, 0.95))},
                          {"max", null_if_nan(quantile(x, 1))}};
  };
  double ge_sum = 0, wall_sum = 0;
  for (double x : ge) ge_sum += x;
  for (double x : wall) wall_sum += x;
  return {{"safety", rate(safe)},
          {"precision", rate(prec)},
          {"tail_radial", quantiles(tr)},
          {"tail_alpha", quantiles(ta)},
          {"tail_alpha_closing", quantiles(tc)},
          {"min_safety_margin", quantiles(ms)},
          {"min_precision_margin", quantiles(mp)},
          {"barrier_guard_events_total", ge_sum},
          {"wall_time_s_total", wall_sum}};
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c == '\n' ? ' ' : c);
  return q + "\"";
}

// An empty cell where a run has no value (a failed run's metrics).
std::string csv_num(double v) { return std::isnan(v) ? "" : csv_number(v); }

}  // namespace

nlohmann::json collect_sweep(const SweepSpec& spec, const std::vector<SweepRun>& runs, const std::string& sweep_dir) {
  std::ostringstream csv;
  csv << "index,seed";
  std::vector<std::string> axes;
  for (const auto& g : spec.grid) axes.push_back(g.first);
  for (const RandomAxis& a : spec.random) axes.push_back(a.key);
  for (const std::string& a : axes) csv << "," << csv_field(a);
  csv << ",state,safety_kept,precision_kept,max_abs_e_radial_tail,max_abs_e_alpha_tail,max_abs_e_alpha_closing_tail,"
         "min_safety_margin,min_precision_margin,barrier_guard_events,min_robot_target_distance_m,"
         "min_robot_robot_distance_m,wall_time_s,error\n";
  std::vector<RunFigures> done;
  // Per grid axis and value: the finished runs' figures.
  std::vector<std::map<std::string, std::vector<RunFigures>>> by_value(spec.grid.size());
  std::map<std::pair<std::string, std::string>, std::vector<RunFigures>> by_pair;  // two-axis grids
  nlohmann::json failed = nlohmann::json::array(), missing = nlohmann::json::array();
  for (const SweepRun& run : runs) {
    const RunStatus st = read_run_status(sweep_dir, run.index);
    csv << run.index << "," << run.seed;
    for (const auto& p : run.params) csv << "," << csv_field(p.second);
    csv << "," << st.state;
    RunFigures f;
    if (st.state == "ok") {
      std::ifstream in(fs::path(run_folder(sweep_dir, run.index)) / "summary.json");
      try {
        f = run_figures(nlohmann::json::parse(in));
      } catch (const nlohmann::json::exception&) {
        failed.push_back({{"index", run.index}, {"error", "summary.json unreadable"}});
        csv << ",,,,,,,,,,,,summary.json unreadable\n";
        continue;
      }
      done.push_back(f);
      for (std::size_t a = 0; a < spec.grid.size(); ++a) by_value[a][run.params[a].second].push_back(f);
      if (spec.grid.size() == 2) by_pair[{run.params[0].second, run.params[1].second}].push_back(f);
      csv << "," << f.safety_kept << "," << f.precision_kept << "," << csv_num(f.tail_radial) << ","
          << csv_num(f.tail_alpha) << "," << csv_num(f.tail_closing) << "," << csv_num(f.min_safety_margin) << ","
          << csv_num(f.min_precision_margin) << "," << csv_num(f.guard_events) << "," << csv_num(f.min_robot_target)
          << "," << csv_num(f.min_robot_robot) << "," << csv_num(f.wall) << ",\n";
    } else {
      (st.state == "failed" ? failed : missing)
          .push_back(st.state == "failed" ? nlohmann::json{{"index", run.index}, {"error", st.error}}
                                          : nlohmann::json(run.index));
      csv << ",,,,,,,,,,," << csv_num(st.wall_time_s) << "," << csv_field(st.error) << "\n";
    }
  }
  write_atomically(fs::path(sweep_dir) / "sweep.csv", csv.str());
  write_columns_json(sweep_dir, {"sweep.csv"});
  nlohmann::json summary = {
      {"sweep", spec.name},
      {"base", spec.base},
      {"runs", runs.size()},
      {"finished", done.size()},
      // false after an interrupted sweep (its missing runs: --resume)
      {"complete", done.size() == runs.size()},
      {"failed_runs", failed},
      {"missing_runs", missing},
      {"note", "rates and quantiles are over the finished runs; failed and missing runs are excluded"},
      {"all", aggregate(done)}};
  nlohmann::json per_axis = nlohmann::json::object();
  for (std::size_t a = 0; a < spec.grid.size(); ++a) {
    nlohmann::json values = nlohmann::json::array();
    for (const std::string& v : spec.grid[a].second) {
      nlohmann::json entry = aggregate(by_value[a][v]);
      entry["value"] = v;
      values.push_back(entry);
    }
    per_axis[spec.grid[a].first] = values;
  }
  summary["per_axis_value"] = per_axis;
  if (spec.grid.size() == 2) {
    nlohmann::json cells = nlohmann::json::array();
    for (const std::string& v0 : spec.grid[0].second)
      for (const std::string& v1 : spec.grid[1].second) {
        nlohmann::json entry = aggregate(by_pair[{v0, v1}]);
        entry["values"] = {v0, v1};
        cells.push_back(entry);
      }
    summary["grid_cells"] = {{"axes", {spec.grid[0].first, spec.grid[1].first}}, {"cells", cells}};
  }
  write_atomically(fs::path(sweep_dir) / "sweep_summary.json", json_text(summary));
  return summary;
}

}  // namespace enclose::sim
