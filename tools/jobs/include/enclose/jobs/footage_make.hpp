#pragma once
/// @file
/// `enclose footage make SCENARIO` as a library call: one robot's camera rendered over a
/// scenario as footage for replay: clip.mp4 (MPEG-4 Part 2) or clip.mcap (a ROS 2 bag),
/// camera.yaml (its calibration as ROS writes it), telemetry.csv and truth.csv with
/// columns.json, and summary.json.
#include <atomic>
#include <cstddef>
#include <string>

#include "enclose/config/field_rules.hpp"

namespace enclose::jobs {

struct FootageConfig {
  std::string scenario;        ///< camera, scene and degradations from it
  std::string out;             ///< "": runs/<scenario name>_robot<I>_footage; its parent must exist
  int robot = 1;               ///< which robot's camera (1-based)
  double duration = 10;        ///< seconds of footage
  double fps = 30;             ///< frame rate
  std::string format = "mp4";  ///< mp4: clip.mp4; mcap: clip.mcap
};

/// The field list (enclose/sim/archive.hpp walks it): the footage as a file.
template <class A>
void describe(A& a, FootageConfig& c) {
  a.text("scenario", c.scenario);
  a.optional_text("out", c.out);
  a.whole("robot", c.robot, 1, 1000, "must be a robot number (1-based)");
  a.number("duration", c.duration, config::greater_than(0, "s"));
  a.number("fps", c.fps, config::greater_than(0, "Hz"));
  a.choice("format", c.format, config::Names<std::string>{{"mp4", "mp4"}, {"mcap", "mcap"}});
}

struct FootageReport {
  std::string out;  ///< the folder written (absolute)
  std::size_t frames = 0;
  bool interrupted = false;
};

/// Renders the footage into its folder (an earlier clip's files there removed first; a
/// folder another command holds is refused). A clip of more than a million frames, a bad
/// scenario or robot throws naming it; a failed write throws OutputError naming the file.
/// `stop`, where set, ends the clip at the next frame, the container closed (the clip
/// plays) and both tables on whole rows (report.interrupted).
FootageReport make_footage(const FootageConfig& config, const std::atomic<bool>* stop = nullptr);

}  // namespace enclose::jobs
