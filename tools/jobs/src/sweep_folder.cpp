// A sweep folder's runs scheduled on a local pool of worker processes or submitted to Slurm
// as one job array, each run written through the run folder writer, and collected.
#include "enclose/jobs/sweep.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <thread>

#include <yaml-cpp/yaml.h>

#include "enclose/config/field_rules.hpp"
#include "enclose/jobs/figures.hpp"
#include "enclose/jobs/output_files.hpp"
#include "enclose/jobs/output_level.hpp"
#include "enclose/jobs/run.hpp"
#include "enclose/jobs/run_folder.hpp"
#include "enclose/sim/metrics.hpp"
#include "enclose/sim/report.hpp"
#include "enclose/sim/scenario.hpp"
#include "enclose/sim/simulator.hpp"
#include "enclose/sim/vision_readers.hpp"
#include "enclose/sim/sweep.hpp"
#include "enclose/sim/vision_source.hpp"

namespace fs = std::filesystem;

namespace enclose::jobs {

std::string build_version() { return ENCLOSE_VERSION; }

namespace {

std::string version() { return build_version(); }

/// Executes one run of the sweep into its folder as `enclose run` does (execute_run: the
/// run folder writer's config.yaml, summary.json, and with all_outputs trajectory.csv and
/// events.csv), status.json last. A failure of the run is recorded in status.json, not
/// thrown. `stop` (optional) interrupts the simulation.
sim::RunStatus execute_sweep_run(const sim::SweepSpec& spec, const sim::SweepRun& run, const std::string& sweep_dir,
                                 const std::string& build_version, const std::atomic<bool>* stop) {
  const fs::path dir = sim::run_folder(sweep_dir, run.index);
  fs::create_directories(dir);
  fs::remove(dir / "status.json");
  sim::RunStatus st;
  st.version = build_version;
  const auto t0 = std::chrono::steady_clock::now();
  nlohmann::json status = {{"index", run.index}, {"seed", run.seed}, {"version", build_version}};
  nlohmann::json params = nlohmann::json::object();
  for (const auto& [k, v] : run.params) params[k] = v;
  status["params"] = params;
  try {
    sim::ScenarioOverrides ov;
    ov.set = run.set(spec);
    ov.seed = run.seed;
    const sim::Model model = sim::load_scenario(spec.base, ov, sim::vision_file_readers());
    RunTables tables;
    tables.trajectory = spec.all_outputs;
    RunFolder folder(dir, model, tables);
    st.config_hash = sim::config_hash(folder.config_yaml());
    const RunReport report = execute_run(model, folder, spec.base, stop);
    st.state = report.info.interrupted ? "interrupted" : "ok";
    if (report.info.interrupted) st.error = "interrupted at t = " + config::number_text(report.simulated_until) + " s";
    st.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  } catch (const std::exception& e) {
    st.state = "failed";
    st.error = e.what();
    st.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  status["status"] = st.state;
  status["config_hash"] = st.config_hash;
  status["wall_time_s"] = st.wall_time_s;
  if (!st.error.empty()) status["error"] = st.error;
  write_text(dir / "status.json", sim::json_text(status));
  return st;
}

// The sweep file as the folder keeps it: its base scenario made absolute, so every task
// (on any node) reads the same study whatever its working directory.
const char* kSpecName = "sweep.yaml";

sim::SweepSpec load_folder_spec(const fs::path& dir) {
  const fs::path p = dir / kSpecName;
  if (!fs::is_regular_file(p))
    throw std::runtime_error(dir.string() + ": not a sweep folder (no " + kSpecName +
                             "; start it with enclose sweep SWEEP.yaml --out DIR)");
  return sim::load_sweep_spec(p.string());
}

void copy_spec_into(const std::string& sweep_file, const sim::SweepSpec& spec, const fs::path& dir) {
  YAML::Node root = YAML::LoadFile(sweep_file);
  root["base"] = spec.base;
  YAML::Emitter e;
  e << root;
  write_text(dir / kSpecName, std::string("# copied by enclose sweep from ") + fs::absolute(sweep_file).string() +
                                  "\n" + e.c_str() + "\n");
}

void progress(int done, int failed, int total, double elapsed) {
  const double eta = done > 0 ? elapsed / done * (total - done) : 0.0;
  std::fprintf(stderr, "\r  runs %d/%d done, %d failed, elapsed %.0f s, ETA %.0f s   ", done, total, failed, elapsed,
               eta);
  std::fflush(stderr);
}

/// A worker process of the local pool: it runs the indices the parent writes to its
/// command pipe, one after another, and answers each with (index, ok) on its result pipe.
/// Long-lived workers keep the per-run cost of the pool to a pipe message; a worker that
/// dies (a crash in a run) fails only that run and is replaced.
struct Worker {
  pid_t pid = -1;
  int command = -1;  ///< parent -> worker: run indices (int32)
  int result = -1;   ///< worker -> parent: (index, ok) pairs (int32, int32)
  int current = -1;  ///< the run it holds, -1 when idle
};

[[noreturn]] void worker_main(const sim::SweepSpec& spec, const std::vector<sim::SweepRun>& runs, const fs::path& dir,
                              int command, int result) {
  StopSignals::install();
  std::int32_t index;
  while (::read(command, &index, sizeof index) == static_cast<ssize_t>(sizeof index)) {
    const sim::RunStatus st = execute_sweep_run(spec, runs[index], dir.string(), version(), stop_flag());
    const std::int32_t reply[2] = {index, st.state == "ok"};
    if (::write(result, reply, sizeof reply) != static_cast<ssize_t>(sizeof reply)) break;
  }
  std::_Exit(0);  // no parent state is flushed twice
}

Worker spawn_worker(const sim::SweepSpec& spec, const std::vector<sim::SweepRun>& runs, const fs::path& dir,
                    const std::vector<Worker>& others) {
  int cmd[2], res[2];
  if (::pipe(cmd) != 0 || ::pipe(res) != 0)
    throw std::runtime_error(std::string("cannot create a worker's pipes (") + std::strerror(errno) + ")");
  std::cout.flush();
  std::cerr.flush();
  const pid_t parent = ::getpid();
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error(std::string("cannot start a worker process (") + std::strerror(errno) + ")");
  if (pid == 0) {
    // A parent killed outright (SIGKILL, a lost node) cannot stop its workers: the kernel
    // sends them SIGTERM instead, so none runs on orphaned. (Checked after the call in
    // case the parent died before it.)
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) std::_Exit(0);
    for (const Worker& o : others) {
      if (o.command >= 0) ::close(o.command);
      if (o.result >= 0) ::close(o.result);
    }
    ::close(cmd[1]);
    ::close(res[0]);
    worker_main(spec, runs, dir, cmd[0], res[1]);
  }
  ::close(cmd[0]);
  ::close(res[1]);
  return Worker{pid, cmd[1], res[0], -1};
}

// What a worker that died mid-run could not write itself.
void record_dead_worker(const fs::path& dir, int index, int status) {
  if (sim::read_run_status(dir.string(), index).state != "missing") return;
  const std::string why = WIFSIGNALED(status) ? "worker killed by signal " + std::to_string(WTERMSIG(status))
                                              : "worker exited with " + std::to_string(WEXITSTATUS(status));
  fs::create_directories(sim::run_folder(dir.string(), index));
  write_text(fs::path(sim::run_folder(dir.string(), index)) / "status.json",
             sim::json_text({{"index", index}, {"status", "failed"}, {"version", version()}, {"error", why}}));
}

/// Runs `todo` on a pool of `jobs` worker processes. Returns the number of runs that did
/// not finish ok.
int run_local(const sim::SweepSpec& spec, const std::vector<sim::SweepRun>& runs, const std::vector<int>& todo,
              const fs::path& dir, int jobs, bool show_progress) {
  std::vector<Worker> pool;
  std::size_t next = 0;
  int done = 0, failed = 0;
  bool stopping = false;
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  auto dispatch = [&](Worker& w) {
    if (next < todo.size() && !stop_flag()->load()) {
      const std::int32_t index = todo[next++];
      w.current = index;
      if (::write(w.command, &index, sizeof index) == static_cast<ssize_t>(sizeof index)) return;
    }
    ::close(w.command);  // nothing more: the worker exits
    w.command = -1;
  };
  const int n = std::min<int>(jobs, static_cast<int>(todo.size()));
  for (int k = 0; k < n; ++k) {
    pool.push_back(spawn_worker(spec, runs, dir, pool));
    dispatch(pool.back());
  }
  while (!pool.empty()) {
    if (stop_flag()->load() && !stopping) {
      // Ctrl-C or SIGTERM: every running simulation stops at its next step.
      stopping = true;
      for (const Worker& w : pool) ::kill(w.pid, SIGTERM);
    }
    std::vector<pollfd> fds;
    fds.reserve(pool.size());
    for (const Worker& w : pool) fds.push_back({w.result, POLLIN, 0});
    if (::poll(fds.data(), fds.size(), 200) < 0 && errno != EINTR) break;
    for (std::size_t k = pool.size(); k-- > 0;) {
      if (!(fds[k].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      Worker& w = pool[k];
      std::int32_t reply[2];
      if (::read(w.result, reply, sizeof reply) == static_cast<ssize_t>(sizeof reply)) {
        ++done;
        failed += reply[1] == 0;
        w.current = -1;
        if (show_progress) progress(done, failed, static_cast<int>(todo.size()), elapsed());
        dispatch(w);
        continue;
      }
      // End of file: the worker is gone, idle (exited) or mid-run (crashed).
      int status = 0;
      ::waitpid(w.pid, &status, 0);
      ::close(w.result);
      if (w.command >= 0) ::close(w.command);
      const int lost = w.current;
      pool.erase(pool.begin() + static_cast<long>(k));
      if (lost >= 0) {
        record_dead_worker(dir, lost, status);
        ++done;
        ++failed;
        if (next < todo.size() && !stop_flag()->load()) {
          pool.push_back(spawn_worker(spec, runs, dir, pool));
          dispatch(pool.back());
        }
      }
    }
  }
  if (show_progress) std::fprintf(stderr, "\n");
  return static_cast<int>(todo.size()) - (done - failed);
}

std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string self_path() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  return ec ? "enclose" : p.string();
}

/// A command's exit status and its output (stdout and stderr together). Throws where no
/// process can be started for it (no fork, no pipe).
std::pair<int, std::string> run_captured(const std::string& command) {
  FILE* p = ::popen((command + " 2>&1").c_str(), "r");
  if (!p)
    throw std::runtime_error("cannot run " + command.substr(0, command.find(' ')) + " (" + std::strerror(errno) + ")");
  std::string out;
  char buf[256];
  while (std::fgets(buf, sizeof buf, p)) out += buf;
  const int status = ::pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

/// Writes DIR/slurm/array.sbatch for the runs `todo` and submits it; returns the job id.
std::string submit_slurm(const fs::path& dir, const std::vector<int>& todo, int count, int max_parallel,
                         const std::vector<std::string>& options) {
  std::string array;
  if (static_cast<int>(todo.size()) == count) {
    array = "0-" + std::to_string(count - 1);
  } else {
    for (int i : todo) array += (array.empty() ? "" : ",") + std::to_string(i);
  }
  const fs::path sdir = dir / "slurm";
  fs::create_directories(sdir);
  std::ostringstream script;
  script << "#!/bin/bash\n"
         << "#SBATCH --job-name=enclose-sweep\n"
         << "#SBATCH --array=" << array << (max_parallel > 0 ? "%" + std::to_string(max_parallel) : "") << "\n"
         << "#SBATCH --output=" << (sdir / "task_%a.out").string() << "\n";
  for (const std::string& o : options) script << "#SBATCH " << o << "\n";
  script << "exec " << shell_quote(self_path()) << " sweep task " << shell_quote(dir.string())
         << " \"$SLURM_ARRAY_TASK_ID\"\n";
  write_text(sdir / "array.sbatch", script.str());
  auto [rc, out] = run_captured("sbatch --parsable " + shell_quote((sdir / "array.sbatch").string()));
  while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
  if (rc != 0) throw std::runtime_error("sbatch failed: " + out);
  std::string job = out.substr(0, out.find(';'));
  write_text(sdir / "job_id", job + "\n");
  return job;
}

enum class JobState { queued, gone, unknown };

/// Where the job array stands. squeue answers for the jobs the controller holds; a
/// controller busy or restarting makes squeue itself fail ("Socket timed out", exit 1),
/// which says nothing about the job, so it is asked again with backoff (0.25 s to 4 s),
/// and then sacct, from the accounting records, where the cluster keeps them. Unknown
/// when neither answers: the caller keeps waiting. `why`: the last failure.
JobState job_state(const std::string& job, std::string* why) {
  auto sacct_state = [&]() -> JobState {
    const auto [rc, out] = run_captured("sacct -n -X -P -j " + job + " -o State");
    if (rc != 0 || out.find_first_not_of(" \n") == std::string::npos) {
      *why = "sacct: " + (rc != 0 ? out.substr(0, out.find('\n')) : std::string("no record of the job"));
      return JobState::unknown;
    }
    for (const char* active : {"PENDING", "RUNNING", "REQUEUED", "RESIZING", "SUSPENDED", "CONFIGURING", "COMPLETING"})
      if (out.find(active) != std::string::npos) return JobState::queued;
    return JobState::gone;  // every task in a final state
  };
  double backoff_s = 0.25;
  for (int attempt = 0; attempt < 5; ++attempt) {
    const auto [rc, out] = run_captured("squeue -h -j " + job + " -o %i");
    if (rc == 0) {
      if (out.find_first_not_of(" \n") != std::string::npos) return JobState::queued;
      // Left the queue. sacct, where kept, says whether it finished; without it squeue's
      // empty answer stands.
      return sacct_state() == JobState::queued ? JobState::queued : JobState::gone;
    }
    // A job the controller has already forgotten is an error to squeue too.
    if (out.find("Invalid job id") != std::string::npos) return JobState::gone;
    *why = "squeue: " + out.substr(0, out.find('\n'));
    std::this_thread::sleep_for(std::chrono::duration<double>(backoff_s));
    backoff_s *= 2;
  }
  return sacct_state();
}

/// Waits until every run has a status.json (finished or failed), or the job has left
/// Slurm's queue; `timeout` in s.
void wait_for_runs(const fs::path& dir, const std::string& job, const std::vector<int>& todo, double timeout) {
  const auto t0 = std::chrono::steady_clock::now();
  std::string why;
  while (!stop_flag()->load()) {
    std::size_t present = 0;
    for (int i : todo) present += sim::read_run_status(dir.string(), i).state != "missing";
    if (present == todo.size()) return;
    if (job_state(job, &why) == JobState::gone) return;  // collect reports what is missing
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > timeout)
      throw std::runtime_error("--wait: job " + job + " not finished after " +
                               std::to_string(static_cast<int>(timeout)) + " s" +
                               (why.empty() ? "" : " (last failure: " + why + ")"));
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
  }
}

void print_summary(const nlohmann::json& s, const fs::path& dir) {
  const nlohmann::json& a = s["all"];
  auto rate = [](const nlohmann::json& r) {
    std::ostringstream o;
    o << r["kept"].get<long long>() << "/" << r["runs"].get<long long>();
    if (!r["rate"].is_null())
      o << " (" << std::fixed << std::setprecision(1) << 100 * r["rate"].get<double>() << "%, 95% CI "
        << 100 * r["wilson95"][0].get<double>() << "-" << 100 * r["wilson95"][1].get<double>() << "%)";
    return o.str();
  };
  std::cout << "sweep      " << s["sweep"].get<std::string>() << ": " << s["finished"].get<std::size_t>() << " of "
            << s["runs"].get<std::size_t>() << " runs finished, " << s["failed_runs"].size() << " failed, "
            << s["missing_runs"].size() << " missing\n"
            << "safety     kept in " << rate(a["safety"]) << "\n"
            << "precision  kept in " << rate(a["precision"]) << "\n";
  if (!a["tail_alpha"]["median"].is_null())
    std::cout << "tail |e|   alpha median " << a["tail_alpha"]["median"].get<double>() << " rad, max "
              << a["tail_alpha"]["max"].get<double>() << " rad\n";
  std::cout << "results    " << dir.string() << "/ (sweep.csv, sweep_summary.json, runs/)\n";
}

int collect_and_report(const sim::SweepSpec& spec, const std::vector<sim::SweepRun>& runs, const fs::path& dir,
                       bool quiet, bool plots) {
  const nlohmann::json s = sim::collect_sweep(spec, runs, dir.string());
  if (plots) run_plot_script("plot_sweep.py", "ENCLOSE_PLOT_SWEEP_SCRIPT", dir, "sweep.csv and sweep_summary.json");
  if (!quiet) print_summary(s, dir);
  return s["failed_runs"].empty() && s["missing_runs"].empty() ? 0 : 1;
}

/// The runs of the folder's sweep still to run: all, or with --resume those without a
/// finished run of the same resolved scenario and binary version.
std::vector<int> runs_to_do(const sim::SweepSpec& spec, const std::vector<sim::SweepRun>& runs, const fs::path& dir,
                            bool resume) {
  std::vector<int> todo;
  int skipped = 0;
  for (const sim::SweepRun& r : runs) {
    if (resume) {
      const sim::RunStatus st = sim::read_run_status(dir.string(), r.index);
      if (st.state == "ok" && st.version == version()) {
        std::string hash;
        try {
          hash = sim::run_config_hash(spec, r);
        } catch (const std::exception&) {}
        if (hash == st.config_hash) {
          ++skipped;
          continue;
        }
      }
    }
    todo.push_back(r.index);
  }
  if (!quiet() && resume)
    std::cout << "resume     " << skipped << " finished runs kept, " << todo.size() << " to run\n";
  return todo;
}

/// The local pool over `todo`, and timing.json: the pool's own cost beside the runs'.
void run_on_local_pool(const sim::SweepSpec& spec, const std::vector<sim::SweepRun>& runs, const std::vector<int>& todo,
                       const fs::path& dir, int jobs_option) {
  const int jobs = jobs_option > 0 ? jobs_option : std::max(1u, std::thread::hardware_concurrency());
  const auto t0 = std::chrono::steady_clock::now();
  run_local(spec, runs, todo, dir, jobs, !quiet() && isatty(STDERR_FILENO));
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // The sweep's own cost: worker-seconds spent beyond what the runs report for themselves.
  double run_seconds = 0.0;
  for (int i : todo) run_seconds += sim::read_run_status(dir.string(), i).wall_time_s;
  const double overhead =
      todo.empty() ? 0.0 : std::max(0.0, (wall * std::min<double>(jobs, todo.size()) - run_seconds) / todo.size());
  write_text(dir / "timing.json", sim::json_text({{"runs_executed", todo.size()},
                                                  {"workers", jobs},
                                                  {"wall_time_s", wall},
                                                  {"run_wall_time_s_total", run_seconds},
                                                  {"overhead_per_run_s", overhead}}));
  if (!quiet())
    std::cout << "timing     " << todo.size() << " runs in " << std::setprecision(3) << wall << " s wall on " << jobs
              << " workers; " << 1000 * overhead
              << " ms of worker time per run beyond the runs themselves (timing.json)\n";
}

}  // namespace

int run_sweep_folder(const fs::path& dir, const SweepBackend& b, bool plots, const std::string& resume_hint,
                     const StopSignals& stop) {
  const sim::SweepSpec spec = load_folder_spec(dir);
  const std::vector<sim::SweepRun> runs = sim::expand_sweep(spec);
  const std::vector<int> todo = runs_to_do(spec, runs, dir, b.resume);
  if (b.backend == "slurm") {
    if (todo.empty()) return collect_and_report(spec, runs, dir, quiet(), plots);
    // Runs that will be submitted again must not look finished meanwhile.
    for (int i : todo) fs::remove(fs::path(sim::run_folder(dir.string(), i)) / "status.json");
    const std::string job = submit_slurm(dir, todo, static_cast<int>(runs.size()), b.max_parallel, b.slurm_options);
    if (!quiet())
      std::cout << "submitted  job array " << job << " (" << todo.size()
                << " tasks); collect with: enclose sweep collect " << dir.string() << "\n";
    if (!b.wait) return 0;
    wait_for_runs(dir, job, todo, b.wait_timeout);
    if (stop_flag()->load()) return stop.exit_code();
    return collect_and_report(spec, runs, dir, quiet(), plots);
  }
  run_on_local_pool(spec, runs, todo, dir, b.jobs);
  const int rc = collect_and_report(spec, runs, dir, quiet(), plots && !stop_flag()->load());
  if (stop_flag()->load()) {
    std::cerr << "enclose: interrupted; the finished runs are kept (" << resume_hint << " continues)\n";
    return stop.exit_code();
  }
  return rc;
}

void write_sweep_folder_spec(const fs::path& dir, const std::string& text) { write_text(dir / kSpecName, text); }

bool holds_sweep(const fs::path& dir) { return fs::exists(dir / kSpecName); }

int run_sweep_task(const fs::path& folder, int index, const std::atomic<bool>* stop) {
  const fs::path dir = fs::absolute(folder);
  const sim::SweepSpec spec = load_folder_spec(dir);
  const std::vector<sim::SweepRun> runs = sim::expand_sweep(spec);
  if (index >= static_cast<int>(runs.size()))
    throw std::runtime_error("index = " + std::to_string(index) + ": the sweep has runs 0 to " +
                             std::to_string(runs.size() - 1));
  const sim::RunStatus st = execute_sweep_run(spec, runs[index], dir.string(), version(), stop);
  if (st.state != "ok") std::cerr << "enclose: run " << index << " failed: " << st.error << "\n";
  return st.state == "ok" ? 0 : 1;
}

int collect_sweep_folder(const fs::path& folder, bool plots) {
  const fs::path dir = fs::absolute(folder);
  const FolderLock lock(dir, "sweep");  // its summaries would be written under a running sweep
  const sim::SweepSpec spec = load_folder_spec(dir);
  return collect_and_report(spec, sim::expand_sweep(spec), dir, quiet(), plots);
}

int start_sweep(const std::string& sweep_file, const std::string& out, const SweepBackend& backend, bool plots,
                const StopSignals& stop) {
  const sim::SweepSpec given = sim::load_sweep_spec(sweep_file);
  const std::string out_dir = out.empty() ? "runs/" + given.name : out;
  if (out.empty()) fs::create_directories("runs");
  make_output_dir(out_dir, "--out");
  const fs::path dir = fs::absolute(out_dir);
  const FolderLock lock(dir, "sweep");
  if (holds_sweep(dir) && !backend.resume)
    throw std::runtime_error("--out = '" + out_dir +
                             "': holds a sweep already; --resume continues it, or choose another folder");
  copy_spec_into(sweep_file, given, dir);
  return run_sweep_folder(dir, backend, plots, "enclose sweep " + sweep_file + " --out " + out_dir + " --resume", stop);
}

}  // namespace enclose::jobs
