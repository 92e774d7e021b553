#include "enclose/sim/replay_config.hpp"

#include <filesystem>

#include "enclose/sim/archive.hpp"
#include "enclose/sim/yaml_reader.hpp"

namespace fs = std::filesystem;

namespace enclose::sim {

namespace {

/// Every path the config names, each given to `f` (the times' file, not the word
/// 'stamps'): for resolving and for making absolute.
template <class F>
void for_each_path(ReplayConfig& c, F&& f) {
  for (std::string* p : {&c.input.footage, &c.input.calib, &c.input.telemetry, &c.controller, &c.neighbour})
    if (!p->empty()) f(*p);
  if (!c.input.times.empty() && c.input.times != "stamps") f(c.input.times);
}

}  // namespace

ReplayConfig load_replay_config(const std::string& path) {
  const std::string text = detail::read_config_file(path, "replay config");
  return detail::parse_document(text, path, [&](const YAML::Node& root, const detail::Reader& r) {
    ReplayConfig c;
    detail::ReadArchive::read(r, root, "", [&](auto& a) { describe(a, c); });
    if (c.input.footage.empty()) r.fail("footage.path", "", "missing (required): the footage to replay");
    const fs::path folder = fs::path(path).parent_path();
    for_each_path(c, [&](std::string& p) {
      if (fs::path(p).is_relative()) p = (folder / p).lexically_normal().string();
    });
    return c;
  });
}

std::string replay_config_yaml(const ReplayConfig& config) {
  ReplayConfig c = config;  // archives take mutable references (one field list reads and writes)
  for_each_path(c, [](std::string& p) { p = fs::absolute(p).lexically_normal().string(); });
  detail::ShortestEmitter e;
  e << YAML::Comment("enclose replay --config this file: the replay that wrote it, again") << YAML::Newline;
  e << YAML::BeginMap;
  detail::WriteArchive<detail::ShortestEmitter> fields(e);
  describe(fields, c);
  e << YAML::EndMap;
  return std::string(e.c_str()) + "\n";
}

}  // namespace enclose::sim
