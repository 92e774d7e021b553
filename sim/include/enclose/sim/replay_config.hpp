#pragma once
/// @file
/// `enclose replay`'s configuration as a file (replay.yaml): the footage and its camera,
/// the target, how its edges are read, and the open-loop controller, which is everything
/// that decides measurements.csv and commands.csv. A replay writes the configuration it
/// ran into its folder; `enclose replay --config replay.yaml` runs it again. How the run
/// is carried out (threads, the video, the plots, --strict) is the command line's: it
/// changes no measurement.
#include <string>
#include <vector>

#include "enclose/config/field_rules.hpp"
#include "enclose/perception/edge_method.hpp"
#include "enclose/perception/edge_search.hpp"
#include "enclose/perception/target.hpp"
#include "enclose/sim/replay_input.hpp"

namespace enclose::sim {

struct ReplayConfig {
  ReplayInput input;
  perception::TargetSpec target;
  perception::EdgeMethod edge_method = perception::EdgeMethod::area;
  perception::Transfer transfer = perception::Transfer::linear;
  /// How the footage's pixels were coded: from the container (a video or a DCT-coded JPEG
  /// is lossy), or said.
  enum class Coding { automatic, lossy, lossless } coding = Coding::automatic;
  /// Acquiring, a complete tag search every this many frames (PerceptionOptions).
  int first_look_every = perception::PerceptionOptions{}.acquisition_first_look_every;
  std::string controller;  ///< a scenario whose law runs open loop on the measurements ("": none)
  int robot = 0;           ///< with a controller: which robot's law (1-based)
  std::string neighbour;   ///< with a controller: measurements.csv of robot robot+1 ("": the scenario's)
};

/// The field list (enclose/sim/archive.hpp walks it). Paths are as the file says; a loaded
/// config has them resolved against the file's folder.
template <class A>
void describe(A& a, ReplayConfig& c) {
  a.group(
      "footage",
      [&](auto& f) {
        f.text("path", c.input.footage);
        f.optional_text("calibration", c.input.calib);
        f.optional_text("calibration_camera", c.input.calib_camera);
        f.optional_text("telemetry", c.input.telemetry);
        f.optional_text("times", c.input.times);
        f.number("fps", c.input.fps, config::at_least(0, "Hz").because(" (0: the container's)"));
        f.optional_text("image_topic", c.input.bag.image_topic);
        f.optional_text("camera_info_topic", c.input.bag.camera_info_topic);
        f.optional_text("odom_topic", c.input.bag.odom_topic);
        f.optional_text("tf_world", c.input.bag.tf_world);
        f.optional_text("tf_camera", c.input.bag.tf_camera);
      },
      config::Style::block);
  a.group(
      "target",
      [&](auto& t) {
        perception::TargetSpec& s = c.target;
        std::vector<int> ids(s.tag_ids.begin(), s.tag_ids.end());
        t.ids("tags", ids, 0, 586, "tag36h11 ids are integers 0..586", "must be a list of tag36h11 ids");
        s.tag_ids = {ids.begin(), ids.end()};
        t.number("radius", s.radius, config::greater_than(0, "m"));
        t.number("height", s.height, config::greater_than(0, "m"));
        t.number("tag_size", s.tag_size, config::greater_than(0, "m"));
        t.number("tag_height", s.tag_center_height, config::at_least(0, "m"));
        t.number("rim_reflectance", s.rim_reflectance, config::in_closed(0, 1));
        t.number("coat_f0", s.coat_f0, config::in_closed(0, 0.99));
      },
      config::Style::block);
  a.group(
      "perception",
      [&](auto& p) {
        p.choice("edge_method", c.edge_method,
                 config::Names<perception::EdgeMethod>{{"canny", perception::EdgeMethod::canny},
                                                       {"gradient", perception::EdgeMethod::gradient},
                                                       {"area", perception::EdgeMethod::area},
                                                       {"model", perception::EdgeMethod::model}});
        p.choice("transfer", c.transfer,
                 config::Names<perception::Transfer>{{"linear", perception::Transfer::linear},
                                                     {"srgb", perception::Transfer::srgb}});
        p.choice("coding", c.coding,
                 config::Names<ReplayConfig::Coding>{{"auto", ReplayConfig::Coding::automatic},
                                                     {"lossy", ReplayConfig::Coding::lossy},
                                                     {"lossless", ReplayConfig::Coding::lossless}});
        p.whole("first_look_every", c.first_look_every, 1, 1000);
      },
      config::Style::block);
  a.group(
      "controller",
      [&](auto& k) {
        k.optional_text("scenario", c.controller);
        k.whole("robot", c.robot, 0, 1000, "must be a robot number (1-based; 0: no controller)");
        k.optional_text("neighbour", c.neighbour);
      },
      config::Style::block);
}

/// Reads a replay.yaml; relative paths are resolved against its folder. Throws
/// config::ConfigError naming the file, the key, the value and the rule.
ReplayConfig load_replay_config(const std::string& path);

/// The config as replay.yaml writes it, every path made absolute so the file reruns from
/// any folder.
std::string replay_config_yaml(const ReplayConfig& config);

}  // namespace enclose::sim
