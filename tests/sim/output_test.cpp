// Outputs of `enclose run` that are never lost or silently wrong: a write error fails the
// run at once naming the file (and leaves whole rows); SIGTERM and SIGKILL leave every row
// file ending on a whole row with its header; a folder is owned by one run; nothing of an
// earlier run survives beside a later one. Each case drives the real CLI in a child process.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <sys/file.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "cli_runner.hpp"
#include "enclose/sim/report.hpp"
#include "source_paths.hpp"

namespace {

namespace fs = std::filesystem;

using enclose::testing::scenario_path;

// Every line complete, the header first.
void expect_whole_rows(const fs::path& p, const std::string& header_start) {
  const std::string text = enclose::testing::read_text(p);
  ASSERT_FALSE(text.empty()) << p;
  EXPECT_EQ(text.rfind(header_start, 0), 0u) << p;
  EXPECT_EQ(text.back(), '\n') << p << " ends mid-row";
  std::istringstream in(text);
  std::string header, line;
  std::getline(in, header);
  const auto columns = std::count(header.begin(), header.end(), ',');
  while (std::getline(in, line)) ASSERT_EQ(std::count(line.begin(), line.end(), ','), columns) << p << ": " << line;
}

// Starts a vision run (long enough to be interrupted) and sends `sig` once rows exist.
int run_and_signal(const fs::path& out, int sig) {
  const pid_t pid = fork();
  if (pid == 0) {
    const std::string o = out.string(), s = scenario_path("paper_gazebo_vision");
    execl(ENCLOSE_CLI, ENCLOSE_CLI, "run", s.c_str(), "--out", o.c_str(), "--no-video", "--no-plots", "-q",
          static_cast<char*>(nullptr));
    _exit(127);
  }
  // Waits for rows on disk (seconds under the sanitizers), at most 60 s.
  for (int k = 0; k < 3000; ++k) {
    std::error_code ec;
    if (fs::file_size(out / "trajectory.csv", ec) > 20000 && !ec) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ::kill(pid, sig);
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

TEST(RunOutputs, SigtermStopsAtTheNextStepWith143AndAnInterruptedSummary) {
  const fs::path out = enclose::testing::fresh_temp_dir("term");
  EXPECT_EQ(run_and_signal(out, SIGTERM), 143);
  const nlohmann::json s = nlohmann::json::parse(enclose::testing::read_text(out / "summary.json"));
  EXPECT_TRUE(s["interrupted"].get<bool>());
  EXPECT_LT(s["simulated_until_s"].get<double>(), 200.0);
  // A tail never reached is null, not 0.
  EXPECT_TRUE(s["max_abs_e_beta_tail"].is_null());
  EXPECT_TRUE(s["max_abs_e_alpha_tail"].is_null());
  EXPECT_TRUE(s["robots"][0]["max_abs_e_tail"].is_null());
  expect_whole_rows(out / "trajectory.csv", "t,x0,y0,");
  expect_whole_rows(out / "events.csv", "t,robot,event,");
  expect_whole_rows(out / "vision.csv", "t,robot,valid,");
  EXPECT_FALSE(fs::exists(out / ".lock"));
}

TEST(RunOutputs, SigkillLeavesWholeRowsAndAStaleLockThatTheNextRunTakesOver) {
  const fs::path out = enclose::testing::fresh_temp_dir("kill");
  EXPECT_EQ(run_and_signal(out, SIGKILL), 128 + SIGKILL);
  expect_whole_rows(out / "trajectory.csv", "t,x0,y0,");
  expect_whole_rows(out / "events.csv", "t,robot,event,");
  expect_whole_rows(out / "vision.csv", "t,robot,valid,");
  EXPECT_TRUE(fs::exists(out / ".lock"));  // its owner died holding it
  // The next run into the folder takes the stale lock, and clears the killed run's files:
  // an ideal run leaves no vision.csv behind.
  const enclose::testing::CliResult r = enclose::testing::run_cli(
      "run " + scenario_path("paper_matlab") + " --duration 1 --no-plots -q --out '" + out.string() + "'");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_FALSE(fs::exists(out / "vision.csv"));
  EXPECT_FALSE(fs::exists(out / ".lock"));
  EXPECT_FALSE(nlohmann::json::parse(enclose::testing::read_text(out / "summary.json"))["interrupted"].get<bool>());
}

TEST(FootageOutputs, SigtermClosesAPlayableClipAndWholeRows) {
  const fs::path out = enclose::testing::fresh_temp_dir("footage");
  const pid_t pid = fork();
  if (pid == 0) {
    const std::string o = out.string(), s = scenario_path("paper_gazebo_vision");
    execl(ENCLOSE_CLI, ENCLOSE_CLI, "footage", "make", s.c_str(), "--out", o.c_str(), "--duration", "600",
          static_cast<char*>(nullptr));
    _exit(127);
  }
  for (int k = 0; k < 3000; ++k) {
    const std::string t = enclose::testing::read_text(out / "telemetry.csv");
    if (std::count(t.begin(), t.end(), '\n') > 40) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ::kill(pid, SIGTERM);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status)) << "killed by the signal instead of stopping";
  EXPECT_EQ(WEXITSTATUS(status), 143);
  expect_whole_rows(out / "telemetry.csv", "time,pan,tilt,heading,x,y");
  expect_whole_rows(out / "truth.csv", "time,phi,beta,");
  // The clip's container was closed: the project's own reader (OpenCV) replays it whole.
  const enclose::testing::CliResult r = enclose::testing::run_cli(
      "replay '" + (out / "clip.mp4").string() + "' --calib '" + (out / "camera.yaml").string() + "' --telemetry '" +
      (out / "telemetry.csv").string() + "' --no-video --out '" + (out / "replay").string() + "'");
  EXPECT_EQ(r.code, 0) << r.err;
  const nlohmann::json s = nlohmann::json::parse(enclose::testing::read_text(out / "replay" / "summary.json"));
  const std::string t = enclose::testing::read_text(out / "telemetry.csv");
  EXPECT_EQ(s["frames"].get<long>(), std::count(t.begin(), t.end(), '\n') - 1);
}

TEST(RunOutputs, AFolderInUseIsRefusedNamingItsOwner) {
  const fs::path out = enclose::testing::fresh_temp_dir("lock");
  const int held = enclose::testing::hold_folder_lock(out);
  ASSERT_GE(held, 0);
  const enclose::testing::CliResult r = enclose::testing::run_cli(
      "run " + scenario_path("paper_matlab") + " --duration 1 --no-plots -q --out '" + out.string() + "'");
  ::close(held);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("in use by another enclose run (pid " + std::to_string(::getpid())), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1);
  EXPECT_FALSE(fs::exists(out / "trajectory.csv"));  // refused before any write
  // The lock let go, the file still names this live process: still refused (a writer
  // that keeps only its pid in the file). A pid dead on this host: taken over.
  EXPECT_EQ(enclose::testing::run_cli("run " + scenario_path("paper_matlab") + " --duration 1 --no-plots -q --out '" +
                                      out.string() + "'")
                .code,
            2);
  char host[256] = {};
  gethostname(host, sizeof host - 1);
  std::ofstream(out / ".lock") << 999999999 << " " << host << "\n";
  const enclose::testing::CliResult next = enclose::testing::run_cli(
      "run " + scenario_path("paper_matlab") + " --duration 1 --no-plots -q --out '" + out.string() + "'");
  EXPECT_EQ(next.code, 0) << next.err;
  EXPECT_FALSE(fs::exists(out / ".lock"));
}

// The moment the old lock could be stolen in: its owner has the file but has not written
// its pid yet. A second run must see a lock, not a stale file (it read pid 0, called the
// lock stale and removed it).
TEST(RunOutputs, ALockBeingTakenIsNotStale) {
  const fs::path out = enclose::testing::fresh_temp_dir("lock_empty");
  const int held = ::open((out / ".lock").c_str(), O_CREAT | O_RDWR, 0644);
  ASSERT_GE(held, 0);
  ASSERT_EQ(::flock(held, LOCK_EX | LOCK_NB), 0);  // as a lock's owner holds it, the file still empty
  const enclose::testing::CliResult r = enclose::testing::run_cli(
      "run " + scenario_path("paper_matlab") + " --duration 1 --no-plots -q --out '" + out.string() + "'");
  ::close(held);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("in use by another enclose run (lock " + (out / ".lock").string() + ")"), std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(out / "trajectory.csv"));
}

// Two runs started at the same instant on one new folder, 25 times: exactly one writes
// each time, the other is refused naming the folder's owner. (The lock's pid used to be
// written after the file was created: in 2 of 3 tries the second run read pid 0, called
// the lock stale, removed it and wrote into the same folder.) Each run lasts about 1.4 s
// (900 s simulated), so the two overlap even on a loaded machine. With 0.4 s runs (300 s)
// a fresh-clone CI run once saw both write; the lock (FolderLock) admits that only where
// the second takes it after the first has let go, both then writing in turn as they
// should, which this test cannot tell from the race it guards.
TEST(RunOutputs, TwoRunsStartedAtOnceOnANewFolderNeverBothWrite) {
  const fs::path root = enclose::testing::fresh_temp_dir("lock_race");
  const std::string s = scenario_path("paper_matlab");
  for (int attempt = 0; attempt < 25; ++attempt) {
    const std::string out = (root / std::to_string(attempt)).string();
    int go[2];
    ASSERT_EQ(::pipe(go), 0);
    pid_t pids[2];
    for (pid_t& pid : pids) {
      pid = fork();
      ASSERT_GE(pid, 0);
      if (pid == 0) {
        ::close(go[1]);
        char c;
        (void)::read(go[0], &c, 1);  // both wait here until the pipe closes
        const int devnull = ::open("/dev/null", O_WRONLY);
        ::dup2(devnull, 1);
        ::dup2(devnull, 2);
        execl(ENCLOSE_CLI, ENCLOSE_CLI, "run", s.c_str(), "--duration", "900", "--no-plots", "-q", "--out", out.c_str(),
              static_cast<char*>(nullptr));
        _exit(127);
      }
    }
    ::close(go[0]);
    ::close(go[1]);
    int ok = 0, refused = 0;
    for (pid_t pid : pids) {
      int status = 0;
      ::waitpid(pid, &status, 0);
      ASSERT_TRUE(WIFEXITED(status));
      ok += WEXITSTATUS(status) == 0;
      refused += WEXITSTATUS(status) == 2;
    }
    ASSERT_EQ(ok, 1) << "attempt " << attempt << ": " << ok << " runs wrote into " << out;
    ASSERT_EQ(refused, 1) << "attempt " << attempt;
  }
}

TEST(RunOutputs, AWriteErrorFailsTheRunNamingTheFileAndKeepsWholeRows) {
  const fs::path out = enclose::testing::fresh_temp_dir("full");
  // A file-size limit makes the disk "full" at 200 KiB; SIGXFSZ ignored, so writes fail
  // with EFBIG as they would with ENOSPC.
  const std::string err = (out / "stderr.txt").string();
  const std::string cmd = "bash -c \"ulimit -f 200; trap '' XFSZ; '" + std::string(ENCLOSE_CLI) + "' run " +
                          scenario_path("paper_matlab") + " --no-plots -q --out '" + out.string() + "' 2>'" + err +
                          "'\"";
  const int status = std::system(cmd.c_str());
  EXPECT_EQ(WEXITSTATUS(status), 1);
  const std::string message = enclose::testing::read_text(err);
  EXPECT_NE(message.find("trajectory.csv: cannot write (File too large)"), std::string::npos) << message;
  EXPECT_EQ(std::count(message.begin(), message.end(), '\n'), 1) << message;
  expect_whole_rows(out / "trajectory.csv", "t,x0,y0,");
  EXPECT_FALSE(fs::exists(out / "summary.json"));  // no summary of a run that did not finish
  EXPECT_FALSE(fs::exists(out / ".lock"));
}

}  // namespace

TEST(WholeFiles, AFileIsWrittenWholeReplacedWholeAndNothingElseIsLeft) {
  const fs::path dir = enclose::testing::fresh_temp_dir("whole_files");
  const fs::path p = dir / "summary.json";
  enclose::sim::write_file_atomically(p.string(), "first\n");
  EXPECT_EQ(enclose::testing::read_text(p), "first\n");
  enclose::sim::write_file_atomically(p.string(), "second, longer\n");  // over an existing file
  EXPECT_EQ(enclose::testing::read_text(p), "second, longer\n");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator{}), 1);
  try {
    enclose::sim::write_file_atomically((dir / "no_such_folder" / "x.json").string(), "x");
    FAIL() << "wrote into a folder that does not exist";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no_such_folder/x.json: cannot write"), std::string::npos) << e.what();
  }
}

TEST(WholeFiles, AWriterKilledOutrightLeavesOnlyWholeFiles) {
  // A child writes 4 MB files, new and over old ones, until it is killed (SIGKILL: no
  // handler runs). Every name left in the folder must be a whole file; none a temporary.
  // A named temporary written and then renamed held its name for the whole write, and a
  // kill then left it (the fault corpus found one after `dataset make`).
  const fs::path dir = enclose::testing::fresh_temp_dir("whole_files_kill");
  const int probe = ::open(dir.c_str(), O_TMPFILE | O_WRONLY | O_CLOEXEC, 0666);
  if (probe < 0) GTEST_SKIP() << dir << ": the file system has no O_TMPFILE (a named temporary is used there)";
  ::close(probe);
  const std::string block(4 << 20, 'x');
  const pid_t pid = fork();
  if (pid == 0) {
    for (int k = 0;; ++k) enclose::sim::write_file_atomically((dir / ("f" + std::to_string(k % 8))).string(), block);
    _exit(0);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status));
  int files = 0;
  for (const fs::directory_entry& e : fs::directory_iterator(dir)) {
    ++files;
    EXPECT_EQ(e.path().filename().string().rfind('.', 0), std::string::npos) << e.path() << ": a temporary";
    EXPECT_EQ(fs::file_size(e.path()), block.size()) << e.path();
  }
  EXPECT_GE(files, 1);  // it wrote something in 300 ms
}
