#pragma once
/// @file
/// `enclose replay` as a library call: perception on recorded footage (sim::replay_footage)
/// and, with a controller, the commands one robot's law would issue from it (open loop),
/// written as the replay's folder: measurements.csv (and commands.csv) with columns.json,
/// replay.yaml (what was measured, as a file a replay runs again), summary.json,
/// annotated.mp4, measurements.png and report.html.
#include <atomic>
#include <string>

#include "enclose/sim/replay.hpp"
#include "enclose/sim/replay_config.hpp"

namespace enclose::jobs {

/// How a replay is carried out: none of it changes a measurement (replay_config.hpp).
struct ReplayRun {
  std::string out;    ///< the replay's folder ("": runs/<footage name>_replay; its parent must exist)
  int threads = 0;    ///< perception threads for the frames no track chains (0: the cores)
  bool video = true;  ///< annotated.mp4
  bool plots = true;  ///< measurements.png (python3 with matplotlib)
};

struct ReplayReport {
  std::string out;  ///< the folder written (absolute)
  sim::ReplaySummary summary;
  bool controller = false;  ///< commands.csv was written
};

/// Opens the footage, replays it and writes the folder (an earlier replay's files there
/// removed first; a folder another command holds is refused). Bad footage, calibration or
/// target throws naming the file or field; a failed write throws OutputError naming the
/// file. `stop`, where set, ends the replay after the frame in hand, every file kept
/// readable (summary.interrupted).
ReplayReport replay(const sim::ReplayConfig& config, const ReplayRun& run, const std::atomic<bool>* stop = nullptr);

}  // namespace enclose::jobs
