// enclose footage make: rendered footage (video, calibration, telemetry, truth) of one
// robot's camera, for enclose replay (the job: enclose/jobs/footage_make.hpp); enclose bag info.
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "commands.hpp"
#include "output_files.hpp"
#include "enclose/io/bag.hpp"
#include "enclose/jobs/footage_make.hpp"

namespace fs = std::filesystem;

namespace enclose::tools {
namespace {

/// The job's config with the CLI's default scenario (the flags bind straight into it).
jobs::FootageConfig default_footage_config() {
  jobs::FootageConfig config;
  config.scenario = data_path("datasets/footage/sample_clip.yaml");
  return config;
}

int run_footage_make(const jobs::FootageConfig& opt) {
  const StopSignals stop;
  const jobs::FootageReport made = jobs::make_footage(opt, stop.flag());
  std::cout << "wrote " << made.frames << " frames of robot " << opt.robot << " to " << made.out << "/{"
            << (opt.format == "mcap" ? "clip.mcap" : "clip.mp4")
            << ", camera.yaml, telemetry.csv, truth.csv, columns.json, summary.json}"
            << (made.interrupted ? ", interrupted" : "") << "\n";
  return made.interrupted ? stop.exit_code() : 0;
}

}  // namespace

Command add_footage_command(CLI::App& app) {
  auto opt = std::make_shared<jobs::FootageConfig>(default_footage_config());
  CLI::App* footage = app.add_subcommand("footage", "Rendered footage for enclose replay");
  footage->require_subcommand(1);
  CLI::App* make =
      footage->add_subcommand("make", "Render one robot's camera over a scenario as a video with telemetry");
  make->add_option("scenario", opt->scenario, "Scenario YAML (camera, scene and degradations from it)");
  make->add_option("--out", opt->out,
                   "Output folder (default: runs/<scenario name>_robot<I>_footage; its parent must exist; an earlier "
                   "clip's files there are removed)");
  make->add_option("--robot", opt->robot, "Robot number (1-based)")->check(integer_in(1, 1000, "1-based"));
  make->add_option("--duration", opt->duration, "Seconds of footage")->check(finite_in(0, 86400, true, "seconds"));
  make->add_option("--fps", opt->fps, "Frame rate")->check(finite_in(0, 1000, true, "Hz"));
  make->add_option("--format", opt->format,
                   "mp4: clip.mp4 (MPEG-4 Part 2); mcap: clip.mcap, a ROS 2 bag (PNG CompressedImage, CameraInfo, "
                   "/tf, Odometry and the true bearing per frame)")
      ->check(CLI::IsMember({"mp4", "mcap"}));
  return [opt] { return run_footage_make(*opt); };
}

namespace {

/// `rosbag info`'s sizes: 1024-based, one decimal.
std::string ros1_size(double bytes) {
  const char* units[] = {"B", "KB", "MB", "GB", "TB"};
  int u = 0;
  while (bytes >= 1024 && u < 4) bytes /= 1024, ++u;
  char t[32];
  std::snprintf(t, sizeof t, "%.1f %s", bytes, units[u]);
  return t;
}

/// `rosbag info`'s times: local calendar time to the hundredth, then the seconds.
std::string ros1_time(double seconds) {
  const long long hundredths = std::llround(seconds * 100);
  const std::time_t whole = static_cast<std::time_t>(hundredths / 100);
  std::tm local{};
  localtime_r(&whole, &local);
  char day[64], t[96];
  std::strftime(day, sizeof day, "%b %d %Y %H:%M:%S", &local);
  std::snprintf(t, sizeof t, "%s.%02d (%.2f)", day, static_cast<int>(hundredths % 100), seconds);
  return t;
}

/// What `rosbag info` prints for a ROS 1 bag, in its layout.
void print_ros1_info(const io::BagInfo& b) {
  const double start = double(b.start_ns) * 1e-9, end = double(b.end_ns) * 1e-9, duration = end - start;
  const int minutes = static_cast<int>(duration / 60), hours = minutes / 60;
  char d[64];
  if (hours > 0)
    std::snprintf(d, sizeof d, "%dhr %d:%02ds (%ds)", hours, minutes % 60, static_cast<int>(std::fmod(duration, 60)),
                  static_cast<int>(duration));
  else if (minutes > 0)
    std::snprintf(d, sizeof d, "%d:%02ds (%ds)", minutes, static_cast<int>(std::fmod(duration, 60)),
                  static_cast<int>(duration));
  else
    std::snprintf(d, sizeof d, "%.1fs", duration);
  std::cout << "path:         " << b.path << "\nversion:      2.0\nduration:     " << d
            << "\nstart:        " << ros1_time(start) << "\nend:          " << ros1_time(end)
            << "\nsize:         " << ros1_size(double(fs::file_size(b.path))) << "\nmessages:     " << b.messages
            << "\ncompression:  ";
  if (b.chunk_compressions.empty()) {
    std::cout << (b.from_summary ? "none" : "(no index: not counted)") << "\n";
  } else {
    std::string c;
    for (const auto& [name, n] : b.chunk_compressions) {
      char t[96];
      if (name == "none")
        std::snprintf(t, sizeof t, "none [%u/%u chunks]", n, b.chunks);
      else
        std::snprintf(t, sizeof t, "%s [%u/%u chunks; %.2f%%]", name.c_str(), n, b.chunks,
                      100.0 * double(b.compressed_bytes) / double(std::max<std::uint64_t>(1, b.uncompressed_bytes)));
      c += (c.empty() ? "" : ", ") + std::string(t);
    }
    std::cout << c << "\n";
    if (b.compressed_bytes != b.uncompressed_bytes)
      std::cout << "uncompressed: " << ros1_size(double(b.uncompressed_bytes))
                << "\ncompressed:   " << ros1_size(double(b.compressed_bytes)) << "\n";
  }
  std::size_t type_width = 0, topic_width = 0, count_width = 0;
  for (const auto& [type, md5] : b.md5sums) type_width = std::max(type_width, type.size());
  for (const io::BagTopic& t : b.topics) {
    topic_width = std::max(topic_width, t.name.size());
    count_width = std::max(count_width, std::to_string(t.count).size());
  }
  bool first = true;
  for (const auto& [type, md5] : b.md5sums) {
    std::cout << (first ? "types:        " : "              ") << type << std::string(type_width - type.size(), ' ')
              << " [" << md5 << "]\n";
    first = false;
  }
  first = true;
  for (const io::BagTopic& t : b.topics) {
    const std::string n = std::to_string(t.count);
    std::cout << (first ? "topics:       " : "              ") << t.name
              << std::string(topic_width - t.name.size(), ' ') << "   " << std::string(count_width - n.size(), ' ') << n
              << (t.count == 1 ? " msg " : " msgs") << "    : " << t.type << "\n";
    first = false;
  }
  std::cout << "read from:    " << (b.from_summary ? "the index section" : "a pass over every chunk (no index)")
            << "\n";
}

}  // namespace

Command add_bag_command(CLI::App& app) {
  auto path = std::make_shared<std::string>();
  CLI::App* bag = app.add_subcommand("bag", "ROS 2 bags (MCAP or sqlite3 storage) and ROS 1 bags");
  bag->require_subcommand(1);
  CLI::App* info = bag->add_subcommand(
      "info", "Topics, types, message counts and time span of a bag (as ros2 bag info; a ROS 1 bag as rosbag info)");
  info->add_option("bag", *path, "A rosbag2 folder (metadata.yaml), a .mcap, .db3 or ROS 1 .bag file")->required();
  return [path]() {
    const io::BagInfo b = io::bag_info(*path);
    if (b.storage == "ros1") {
      print_ros1_info(b);
      for (const std::string& w : b.warnings) std::cerr << "enclose: warning: " << w << "\n";
      return 0;
    }
    std::uintmax_t bytes = 0;
    for (const std::string& f : b.files) bytes += fs::file_size(f);
    auto seconds = [](std::int64_t ns) {
      char t[64];
      std::snprintf(t, sizeof t, "%.9f", double(ns) * 1e-9);
      return std::string(t);
    };
    std::cout << "Files:             ";
    for (std::size_t i = 0; i < b.files.size(); ++i) std::cout << (i ? "\n                   " : "") << b.files[i];
    std::cout << "\nBag size:          " << figure_text(double(bytes) / (1 << 20), "MiB") << "\n"
              << "Storage id:        " << b.storage << "\n";
    if (!b.compressions.empty()) {
      std::string c;
      for (const std::string& x : b.compressions) c += (c.empty() ? "" : ", ") + (x.empty() ? "none" : x);
      std::cout << "Chunk compression: " << c << "\n";
    }
    std::cout << "Duration:          " << seconds(b.end_ns - b.start_ns) << " s\n"
              << "Start:             " << seconds(b.start_ns) << " s (log time)\n"
              << "End:               " << seconds(b.end_ns) << " s\n"
              << "Messages:          " << b.messages << "\n"
              << "Attachments:       " << b.attachments << "\n"
              << "Metadata:          " << b.metadata << "\n"
              << "Read from:         " << (b.from_summary ? "the summary sections" : "a pass over every message")
              << "\nTopic information: ";
    std::size_t width = 0;
    for (const io::BagTopic& t : b.topics) width = std::max(width, t.name.size());
    for (std::size_t i = 0; i < b.topics.size(); ++i) {
      const io::BagTopic& t = b.topics[i];
      std::cout << (i ? "                   " : "") << "Topic: " << t.name << std::string(width - t.name.size(), ' ')
                << " | Type: " << t.type << " | Count: " << t.count
                << " | Serialization Format: " << t.serialization_format << "\n";
    }
    if (b.topics.empty()) std::cout << "(none)\n";
    for (const std::string& w : b.warnings) std::cerr << "enclose: warning: " << w << "\n";
    return 0;
  };
}

}  // namespace enclose::tools
