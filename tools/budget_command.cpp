// enclose budget SCENARIO --out DIR: the vision loop's error budget. The scenario is run
// with the loop's imperfections added one at a time (sim/budget.hpp says which); the
// steps run as the cases of a sweep in DIR, on the local pool or on Slurm, and
// budget.json, budget.csv, budget.png, columns.json and report.html say what each adds.
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "commands.hpp"
#include "output_files.hpp"
#include "enclose/sim/budget.hpp"
#include "enclose/sim/columns.hpp"
#include "enclose/sim/scenario.hpp"
#include "enclose/sim/sweep.hpp"
#include "enclose/sim/vision_readers.hpp"

namespace fs = std::filesystem;

namespace enclose::tools {

namespace {

std::string cell(const nlohmann::json& v, const std::string& unit) {
  return v.is_number() ? figure_text(v.get<double>(), unit) : "n/a";
}

void print_budget(const nlohmann::json& budget, const fs::path& dir) {
  std::cout << "budget     " << budget["sweep"].get<std::string>() << " (seeds " << budget["seeds"].dump() << ", "
            << budget["figures_are"].get<std::string>() << ")\n";
  std::cout << "  step                 |e_beta| tail   |e_alpha| tail  closing pair    safety/precision\n";
  for (const nlohmann::json& r : budget["steps"]) {
    std::ostringstream line;
    line << "  " << r["step"].get<int>() << " " << std::left << std::setw(18) << r["name"].get<std::string>();
    if (r["state"] != "ok") {
      line << " " << r["state"].get<std::string>();
    } else {
      for (const char* k : {"max_abs_e_beta_tail", "max_abs_e_alpha_tail", "max_abs_e_alpha_closing_tail"})
        line << " " << std::setw(15) << cell(r[k], "rad");
      const int n = r["runs"].get<int>();
      auto kept = [n](const nlohmann::json& k) {
        return k.get<int>() == n ? std::string("kept")
                                 : "kept in " + std::to_string(k.get<int>()) + "/" + std::to_string(n);
      };
      line << " " << kept(r["runs_keeping_safety"]) << " / " << kept(r["runs_keeping_precision"]);
    }
    std::cout << line.str() << "\n";
  }
  for (const auto& [figure, d] : budget["largest_change"].items())
    if (!d.is_null())
      std::cout << "  largest rise of " << figure << ": step " << d["step"].get<int>() << " ("
                << d["name"].get<std::string>() << "), " << figure_text(d["change"].get<double>(), "rad") << "\n";
  std::cout << "results    " << dir.string() << "/ (budget.json, budget.csv, report.html, runs/)\n";
}

void write_budget_report(const nlohmann::json& budget, const std::string& scenario_name, const fs::path& dir) {
  ReportPage page;
  page.title = "enclose budget: " + scenario_name;
  page.subtitle =
      "The vision loop's imperfections added one at a time: each step's change from the one before is what it costs.";
  for (const nlohmann::json& r : budget["steps"]) {
    ReportRow row;
    row.what = std::to_string(r["step"].get<int>()) + ". " + r["name"].get<std::string>() + ": " +
               r["adds"].get<std::string>();
    if (r["state"] != "ok") {
      row.value = r["state"].get<std::string>();
      row.pass = false;
    } else {
      row.value = "|e_beta| " + cell(r["max_abs_e_beta_tail"], "rad") + ", |e_alpha| " +
                  cell(r["max_abs_e_alpha_tail"], "rad") + ", closing " +
                  cell(r["max_abs_e_alpha_closing_tail"], "rad");
      row.band = "safety and precision kept";
      row.pass = r["safety_kept"].get<bool>() && r["precision_kept"].get<bool>();
    }
    page.rows.push_back(row);
  }
  page.figures = {"budget.png"};
  page.table_csv = "budget.csv";
  page.table_title = "The budget, step by step (budget.csv; columns.json says what each column is)";
  page.texts = {{"The steps as a sweep (sweep.yaml)", "sweep.yaml"}};
  write_report_page(dir, page);
}

}  // namespace

Command add_budget_command(CLI::App& app) {
  struct Options {
    std::string scenario, out;
    double duration = -1;
    std::vector<std::string> set;
    int seeds = 1;
    bool no_plots = false;
    SweepBackend backend;
  };
  auto opt = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "budget", "the vision loop's error budget: a vision scenario with its imperfections added one at a time");
  cmd->add_option("scenario", opt->scenario, "vision scenario YAML (measurement.source: vision)")->required();
  cmd->add_option("--out", opt->out, "budget folder (default: runs/<scenario name>_budget)");
  cmd->add_option("--duration", opt->duration, "simulated seconds of every step (default: the scenario's)")
      ->check(finite_in(0, 1e7, true, "seconds"));
  cmd->add_option("--set", opt->set, "KEY.PATH=VALUE: override a scenario key in every step (repeatable)");
  cmd->add_option("--seeds", opt->seeds,
                  "runs per step: the scenario's seed and the next ones; the figures are their medians")
      ->check(integer_in(1, 1000));
  add_sweep_backend_options(*cmd, opt->backend, true);
  cmd->add_flag("--no-plots", opt->no_plots, "skip budget.png");

  return [opt, cmd]() -> int {
    refuse_other_backends_options(*cmd, opt->backend.backend);
    const StopSignals stop;
    std::vector<std::string> fixed = opt->set;
    if (opt->duration > 0) {
      std::ostringstream d;
      d << std::setprecision(17) << opt->duration;
      fixed.push_back("duration=" + d.str());
    }
    sim::ScenarioOverrides ov;
    ov.set = fixed;
    const sim::Model model = sim::load_scenario(opt->scenario, ov, sim::vision_file_readers());
    const std::vector<sim::BudgetStep> steps = sim::budget_steps(model, opt->scenario);
    const std::string name = model.name + "_budget";
    const std::string out_dir = opt->out.empty() ? default_out(name) : opt->out;
    make_output_dir(out_dir, "--out");
    const fs::path dir = fs::absolute(out_dir);
    const FolderLock lock(dir, "budget");
    if (holds_sweep(dir) && !opt->backend.resume)
      throw std::runtime_error("--out = '" + out_dir +
                               "': holds a budget or sweep already; --resume continues it, or choose another folder");
    std::vector<long long> seeds;
    for (int k = 0; k < opt->seeds; ++k) seeds.push_back(static_cast<long long>(model.seed) + k);
    write_sweep_folder_spec(dir, sim::budget_sweep_yaml(opt->scenario, name, fixed, steps, seeds));
    SweepBackend backend = opt->backend;
    backend.wait = true;  // the budget is made of the steps' results
    std::string again = "enclose budget " + opt->scenario + " --out " + out_dir;
    for (const std::string& s : opt->set) again += " --set " + s;
    const int rc = run_sweep_folder(dir, backend, false, again + " --resume", stop);
    if (stop.requested()) return rc;
    const sim::SweepSpec spec = sim::load_sweep_spec((dir / "sweep.yaml").string());
    const nlohmann::json budget = sim::collect_budget(spec, sim::expand_sweep(spec), dir.string(), steps);
    sim::write_columns_json(dir.string(), {"budget.csv", "sweep.csv"});
    if (!opt->no_plots)
      run_plot_script("plot_budget.py", "ENCLOSE_PLOT_BUDGET_SCRIPT", dir, "budget.csv and budget.json");
    write_budget_report(budget, model.name, dir);
    if (!quiet()) print_budget(budget, dir);
    return rc;
  };
}

}  // namespace enclose::tools
