// enclose sweep SWEEP.yaml --out DIR: a parameter study, run by a local pool of worker
// processes or submitted to Slurm as one job array; `sweep task DIR I` runs one of its
// runs (what each array task calls), `sweep collect DIR` aggregates what has finished.
// The scheduling and the folders are the job's (enclose/jobs/sweep.hpp); this file holds
// the flags.
#include <filesystem>
#include <string>

#include "commands.hpp"
#include "output_files.hpp"
#include "enclose/jobs/sweep.hpp"

namespace fs = std::filesystem;

namespace enclose::tools {

void add_sweep_backend_options(CLI::App& cmd, SweepBackend& b, bool always_waits) {
  cmd.add_option("--jobs,-j", b.jobs, "local backend: worker processes (default: the core count)")
      ->check(integer_in(1, 1024));
  cmd.add_option("--backend", b.backend, "local (a process pool) or slurm (one job array)")
      ->check(CLI::IsMember({"local", "slurm"}));
  cmd.add_flag("--resume", b.resume,
               "skip runs whose resolved scenario and binary version match a finished run in the folder");
  cmd.add_option("--slurm-option", b.slurm_options,
                 "slurm backend: an sbatch option for every task, e.g. --slurm-option=--partition=debug (repeatable)");
  cmd.add_option("--max-parallel", b.max_parallel, "slurm backend: at most this many tasks at once (%M of --array)")
      ->check(integer_in(0));
  if (!always_waits) cmd.add_flag("--wait", b.wait, "slurm backend: wait for the array, then collect");
  cmd.add_option("--wait-timeout", b.wait_timeout, "slurm backend: give up waiting after this many s")
      ->check(finite_in(0, 1e7, true, "seconds"));
}

void refuse_other_backends_options(const CLI::App& cmd, const std::string& backend) {
  if (backend == "local")
    for (const char* o : {"--slurm-option", "--max-parallel", "--wait", "--wait-timeout"})
      if (const CLI::Option* given = cmd.get_option_no_throw(o); given && given->count() > 0)
        throw std::runtime_error(std::string(o) +
                                 ": an option of the slurm backend; this sweep runs on --backend local (give "
                                 "--backend slurm, or leave it out)");
  if (backend == "slurm" && cmd.count("--jobs") > 0)
    throw std::runtime_error(
        "--jobs: an option of the local backend (its worker processes); on --backend slurm the cluster runs the "
        "tasks (--max-parallel limits them)");
}

Command add_sweep_command(CLI::App& app) {
  struct Options {
    std::string file, out, dir;
    int index = -1;
    bool no_plots = false;
    SweepBackend backend;
  };
  auto opt = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand("sweep", "run a parameter study (datasets/sweeps/README.md)");
  cmd->add_option("sweep", opt->file, "sweep YAML: a base scenario, cases, grid and random axes, seeds or samples");
  cmd->add_option("--out", opt->out, "sweep folder (default: runs/<sweep name>); one run folder per run under runs/");
  add_sweep_backend_options(*cmd, opt->backend, false);
  cmd->add_flag("--no-plots", opt->no_plots, "skip the PNG plots");
  CLI::App* task = cmd->add_subcommand("task", "run one run of a sweep folder (what each Slurm array task calls)");
  task->add_option("dir", opt->dir, "sweep folder")->required();
  task->add_option("index", opt->index, "run index, from 0")->required()->check(integer_in(0));
  CLI::App* collect =
      cmd->add_subcommand("collect", "aggregate a sweep folder's finished runs; lists failed and missing ones");
  collect->add_option("dir", opt->dir, "sweep folder")->required();
  collect->add_flag("--no-plots", opt->no_plots, "skip the PNG plots");
  cmd->require_subcommand(0, 1);

  return [opt, cmd, task, collect]() -> int {
    refuse_other_backends_options(*cmd, opt->backend.backend);
    const StopSignals stop;
    if (cmd->got_subcommand(task)) return jobs::run_sweep_task(opt->dir, opt->index, stop_flag());
    if (cmd->got_subcommand(collect)) return jobs::collect_sweep_folder(opt->dir, !opt->no_plots);
    if (opt->file.empty()) throw std::runtime_error("sweep: give a sweep file (enclose sweep SWEEP.yaml --out DIR)");
    return jobs::start_sweep(opt->file, opt->out, opt->backend, !opt->no_plots, stop);
  };
}

}  // namespace enclose::tools
