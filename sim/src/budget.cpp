#include "enclose/sim/budget.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "enclose/sim/columns.hpp"
#include "enclose/sim/report.hpp"
#include "enclose/sim/scenario.hpp"

namespace fs = std::filesystem;

namespace enclose::sim {

std::vector<BudgetStep> budget_steps(const Model& model, const std::string& scenario_file) {
  if (model.measurement != MeasurementKind::vision)
    throw ConfigError(scenario_file +
                      ": measurement.source = ideal: a budget splits a vision loop's error; it needs "
                      "measurement.source: vision");
  // The ideal rows take the scenario's simulation block as it is (control rate, prediction
  // substeps) and only its measurement replaced; the camera rows turn the loop's parts off
  // from the end: each row is the one after it less one imperfection.
  const std::string ideal = "measurement={source: ideal}";
  const std::string geometry = "measurement.perception=geometry";
  const std::vector<std::string> no_link = {"measurement.link.latency=0", "measurement.link.loss=0"};
  const std::string no_encoders = "measurement.encoder_noise={pan: 0, heading: 0}";
  std::vector<BudgetStep> s;
  // Continuous time closes a heading loop at every stage: its substeps are sampled time's.
  std::vector<std::string> continuous = {"simulation.mode=continuous", ideal};
  if (model.integrator.heading_substeps > 1) continuous.push_back("simulation.heading_substeps=1");
  s.push_back(
      {"ideal_continuous", "exact measurements at every integrator stage (the paper's continuous loop)", continuous});
  s.push_back({"sampled",
               "measurements and commands at the control rate, held between frames",
               {ideal, "simulation.prediction_substeps=1"}});
  s.push_back(
      {"prediction", "the law re-evaluated on odometry between frames (the scenario's prediction_substeps)", {ideal}});
  s.push_back({"pan_servo",
               "the camera loop: the pan servo's gain and limits (the target can leave the field of view), hold and "
               "outlier gate; measurements still exact",
               {geometry, no_encoders, no_link[0], no_link[1]}});
  s.push_back({"encoder_noise",
               "pan-encoder and compass noise on the camera's reported yaw",
               {geometry, no_link[0], no_link[1]}});
  s.push_back({"link", "the neighbour link's latency and losses", {geometry}});
  s.push_back({"perception", "rendered images and perception: the full vision loop, the scenario as written", {}});
  return s;
}

namespace {

/// "KEY=VALUE" as the key and the value's YAML.
std::pair<std::string, YAML::Node> split_override(const std::string& kv) {
  const std::size_t eq = kv.find('=');
  return {kv.substr(0, eq), YAML::Load(kv.substr(eq + 1))};
}

void emit_overrides(YAML::Emitter& e, const std::vector<std::string>& set) {
  e << YAML::Flow << YAML::BeginMap;
  for (const std::string& kv : set) {
    const auto [key, value] = split_override(kv);
    e << YAML::Key << key << YAML::Value << value;
  }
  e << YAML::EndMap;
}

}  // namespace

std::string budget_sweep_yaml(const std::string& scenario_path, const std::string& name,
                              const std::vector<std::string>& fixed, const std::vector<BudgetStep>& steps,
                              const std::vector<long long>& seeds) {
  YAML::Emitter e;
  e << YAML::Comment("The error budget's steps as a sweep (written by enclose budget; datasets/sweeps/README.md)");
  e << YAML::BeginMap;
  e << YAML::Key << "name" << YAML::Value << name;
  e << YAML::Key << "base" << YAML::Value << fs::absolute(scenario_path).lexically_normal().string();
  if (!fixed.empty()) {
    e << YAML::Key << "set" << YAML::Value;
    emit_overrides(e, fixed);
  }
  e << YAML::Key << "cases" << YAML::Value << YAML::BeginSeq;
  for (const BudgetStep& s : steps) {
    e << YAML::Flow << YAML::BeginMap << YAML::Key << "name" << YAML::Value << s.name;
    if (!s.set.empty()) {
      e << YAML::Key << "set" << YAML::Value;
      emit_overrides(e, s.set);
    }
    e << YAML::EndMap;
  }
  e << YAML::EndSeq;
  e << YAML::Key << "seeds" << YAML::Value << YAML::Flow << seeds;
  e << YAML::EndMap;
  return std::string(e.c_str()) + "\n";
}

namespace {

nlohmann::json number_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }
std::string csv_cell(double v) { return std::isfinite(v) ? csv_number(v) : ""; }

/// Root mean square over the robots of the vision block's per-robot RMS errors.
double pooled_rms(const nlohmann::json& summary, const char* which) {
  if (!summary.contains("vision")) return NAN;
  double sum = 0;
  int n = 0;
  for (const nlohmann::json& r : summary["vision"]["robots"]) {
    const double rms = r[which]["rms"].get<double>();
    sum += rms * rms;
    ++n;
  }
  return n ? std::sqrt(sum / n) : NAN;
}

/// The figures a budget row shows and compares, by name.
struct Figure {
  const char* name;
  double RunFigures::*field;
};
constexpr Figure kFigures[] = {{"max_abs_e_beta_tail", &RunFigures::tail_radial},
                               {"max_abs_e_alpha_tail", &RunFigures::tail_alpha},
                               {"max_abs_e_alpha_closing_tail", &RunFigures::tail_closing},
                               {"min_safety_margin", &RunFigures::min_safety_margin},
                               {"min_precision_margin", &RunFigures::min_precision_margin}};
constexpr int kTailFigures = 3;  ///< the first three: errors (bigger is worse)

struct StepFigures {
  std::string state = "missing";
  RunFigures f;  ///< medians over the step's runs (its seeds); kept: by every run
  int runs = 0, safety_kept = 0, precision_kept = 0;
  double phi_rms = NAN, beta_rms = NAN, invalid = NAN;
};

/// The median of the values that are numbers (NaN if none is).
double median(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return std::isnan(x); }), v.end());
  return quantile(std::move(v), 0.5);
}

/// A step's runs, one per seed: every one must have finished for the step to count.
StepFigures read_step(const std::string& dir, const std::vector<int>& indices) {
  StepFigures s;
  std::vector<RunFigures> each;
  std::vector<double> phi, beta, invalid;
  for (int index : indices) {
    const RunStatus st = read_run_status(dir, index);
    if (st.state != "ok") {
      s.state = st.state;
      return s;
    }
    std::ifstream in(fs::path(run_folder(dir, index)) / "summary.json");
    try {
      const nlohmann::json summary = nlohmann::json::parse(in);
      each.push_back(run_figures(summary));
      phi.push_back(pooled_rms(summary, "phi_error"));
      beta.push_back(pooled_rms(summary, "beta_error"));
      invalid.push_back(summary.value("invalid_measurements", std::numeric_limits<double>::quiet_NaN()));
    } catch (const nlohmann::json::exception&) {
      s.state = "failed";
      return s;
    }
  }
  s.state = each.empty() ? "missing" : "ok";
  s.runs = static_cast<int>(each.size());
  for (const Figure& figure : kFigures) {
    std::vector<double> v;
    for (const RunFigures& f : each) v.push_back(f.*figure.field);
    s.f.*figure.field = median(v);
  }
  for (const RunFigures& f : each) {
    s.safety_kept += f.safety_kept;
    s.precision_kept += f.precision_kept;
  }
  s.f.safety_kept = s.safety_kept == s.runs;
  s.f.precision_kept = s.precision_kept == s.runs;
  s.phi_rms = median(phi);
  s.beta_rms = median(beta);
  s.invalid = median(invalid);
  return s;
}

/// Per tail figure: the step adding the most, and its share of the steps' rises.
nlohmann::json largest_changes(const std::vector<StepFigures>& rows, const std::vector<BudgetStep>& steps) {
  nlohmann::json dominant = nlohmann::json::object();
  for (int k = 0; k < kTailFigures; ++k) {
    const Figure& f = kFigures[k];
    int best = -1;
    double best_change = -INFINITY;
    for (std::size_t i = 1; i < rows.size(); ++i) {
      if (rows[i].state != "ok" || rows[i - 1].state != "ok") continue;
      const double d = rows[i].f.*f.field - rows[i - 1].f.*f.field;
      if (std::isfinite(d) && d > best_change) {
        best_change = d;
        best = static_cast<int>(i);
      }
    }
    if (best < 0 || rows.front().state != "ok" || rows.back().state != "ok") {
      dominant[f.name] = nullptr;
      continue;
    }
    // Steps can take error away too (a held command that happens to damp a pair): the
    // share is of the steps' rises, not of the first-to-last difference.
    double rises = 0;
    for (std::size_t i = 1; i < rows.size(); ++i)
      if (rows[i].state == "ok" && rows[i - 1].state == "ok")
        rises += std::max(0.0, rows[i].f.*f.field - rows[i - 1].f.*f.field);
    dominant[f.name] = {{"step", best + 1},
                        {"name", steps[static_cast<std::size_t>(best)].name},
                        {"change", best_change},
                        {"share_of_rises", rises > 0 ? nlohmann::json(best_change / rises) : nlohmann::json()},
                        {"first_to_last", rows.back().f.*f.field - rows.front().f.*f.field}};
  }
  return dominant;
}

}  // namespace

nlohmann::json collect_budget(const SweepSpec& spec, const std::vector<SweepRun>& runs, const std::string& dir,
                              const std::vector<BudgetStep>& steps) {
  // The sweep's runs are step-major: step i's seeds are runs [i R, (i + 1) R).
  const std::size_t per_step = steps.empty() ? 0 : runs.size() / steps.size();
  if (per_step == 0 || per_step * steps.size() != runs.size())
    throw std::logic_error("collect_budget: " + std::to_string(runs.size()) + " runs for " +
                           std::to_string(steps.size()) + " steps");
  std::vector<StepFigures> rows;
  for (std::size_t i = 0; i < steps.size(); ++i) {
    std::vector<int> indices;
    for (std::size_t k = 0; k < per_step; ++k) indices.push_back(runs[i * per_step + k].index);
    rows.push_back(read_step(dir, indices));
  }
  std::ostringstream csv;
  csv << "step,name,state,runs,safety_kept,precision_kept";
  for (const Figure& f : kFigures) csv << "," << f.name;
  for (const Figure& f : kFigures) csv << ",change_" << f.name;
  csv << ",phi_rms,beta_rms,invalid_measurements,run\n";
  nlohmann::json out_rows = nlohmann::json::array();
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const StepFigures& r = rows[i];
    const bool ok = r.state == "ok", prev_ok = i > 0 && rows[i - 1].state == "ok";
    nlohmann::json row = {
        {"step", i + 1},         {"name", steps[i].name},
        {"adds", steps[i].adds}, {"overrides", steps[i].set},
        {"state", r.state},      {"run", fs::relative(run_folder(dir, runs[i * per_step].index), dir).string()}};
    csv << i + 1 << "," << steps[i].name << "," << r.state << "," << r.runs << ","
        << (ok ? csv_number(static_cast<double>(r.safety_kept) / r.runs) : "") << ","
        << (ok ? csv_number(static_cast<double>(r.precision_kept) / r.runs) : "");
    nlohmann::json change = nlohmann::json::object();
    for (const Figure& f : kFigures) {
      row[f.name] = ok ? number_or_null(r.f.*f.field) : nlohmann::json();
      csv << "," << (ok ? csv_cell(r.f.*f.field) : "");
    }
    for (const Figure& f : kFigures) {
      const double d = ok && prev_ok ? r.f.*f.field - rows[i - 1].f.*f.field : NAN;
      change[f.name] = number_or_null(d);
      csv << "," << csv_cell(d);
    }
    row["runs"] = r.runs;
    if (ok) {
      row["safety_kept"] = r.f.safety_kept;  // by every seed's run
      row["precision_kept"] = r.f.precision_kept;
      row["runs_keeping_safety"] = r.safety_kept;
      row["runs_keeping_precision"] = r.precision_kept;
    }
    row["change_from_step_before"] = i > 0 ? change : nlohmann::json();
    row["measurement_error_rms"] = {{"phi", number_or_null(r.phi_rms)}, {"beta", number_or_null(r.beta_rms)}};
    row["invalid_measurements"] = number_or_null(r.invalid);
    csv << "," << csv_cell(r.phi_rms) << "," << csv_cell(r.beta_rms) << "," << csv_cell(r.invalid) << ","
        << row["run"].get<std::string>() << "\n";
    out_rows.push_back(row);
  }
  const nlohmann::json dominant = largest_changes(rows, steps);
  const nlohmann::json budget = {
      {"sweep", spec.name},
      {"scenario", spec.base},
      {"seeds", spec.seed_list},
      {"figures_are", per_step > 1 ? "medians over the seeds' runs; kept: by every run" : "the step's one run"},
      {"note",
       "each step adds one imperfection to the one before; change_from_step_before is what it costs. Step 1 is "
       "`enclose run SCENARIO` with step 1's overrides, the last step `enclose run SCENARIO` itself"},
      {"steps", out_rows},
      {"largest_change", dominant}};
  write_file_atomically((fs::path(dir) / "budget.csv").string(), csv.str());
  write_file_atomically((fs::path(dir) / "budget.json").string(), json_text(budget));
  return budget;
}

}  // namespace enclose::sim
