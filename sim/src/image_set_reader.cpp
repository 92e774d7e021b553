#include "enclose/sim/image_set_reader.hpp"

#include <filesystem>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace enclose::sim {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct LineContext {
  std::string file;
  int line = 0;
  [[noreturn]] void fail(const std::string& field, const std::string& rule) const {
    throw std::runtime_error(file + ":" + std::to_string(line) + ": " + field + ": " + rule);
  }
  const json& at(const json& j, const std::string& key, const std::string& path) const {
    if (!j.is_object() || !j.contains(key)) fail(path + key, "missing");
    return j.at(key);
  }
  double number(const json& j, const std::string& key, const std::string& path) const {
    const json& v = at(j, key, path);
    if (!v.is_number()) fail(path + key, "must be a number, got " + excerpt(v));
    return v.get<double>();
  }
  /// An integer in [lo, hi], range-checked before it is converted.
  int integer(const json& j, const std::string& key, const std::string& path, double lo, double hi) const {
    const json& v = at(j, key, path);
    return integer_value(v, path + key, lo, hi);
  }
  int integer_value(const json& v, const std::string& field, double lo, double hi) const {
    if (!v.is_number() || v.get<double>() != std::floor(v.get<double>()) || v.get<double>() < lo ||
        v.get<double>() > hi) {
      std::ostringstream rule;
      rule << "must be an integer " << lo << ".." << hi << ", got " << excerpt(v);
      fail(field, rule.str());
    }
    return static_cast<int>(v.get<double>());
  }
  std::string string(const json& j, const std::string& key, const std::string& path) const {
    const json& v = at(j, key, path);
    if (!v.is_string()) fail(path + key, "must be a string, got " + excerpt(v));
    return v.get<std::string>();
  }
  /// A value as messages show it: one short line.
  static std::string excerpt(const json& v) {
    std::string s = v.dump();
    if (s.size() > 60) s = s.substr(0, 60) + "...";
    return s;
  }
  Eigen::VectorXd vector(const json& j, const std::string& key, const std::string& path, int size) const {
    const json& v = at(j, key, path);
    if (!v.is_array() || static_cast<int>(v.size()) != size)
      fail(path + key, "must be an array of " + std::to_string(size) + " numbers");
    Eigen::VectorXd out(size);
    for (int i = 0; i < size; ++i) {
      if (!v[i].is_number()) fail(path + key, "must hold numbers, got " + excerpt(v[i]));
      out[i] = v[i].get<double>();
    }
    return out;
  }
};

EdgeLabel read_edge(const LineContext& c, const json& j, const std::string& path) {
  EdgeLabel e;
  e.line_px = c.vector(j, "line_px", path, 3);
  if (std::abs(e.line_px.head<2>().norm() - 1.0) > 1e-6) c.fail(path + "line_px", "a^2 + b^2 must be 1");
  e.azimuth_W = c.number(j, "azimuth_W", path);
  e.visible_fraction = c.number(j, "visible_fraction", path);
  return e;
}

/// The target's object of a record (`objects[]`, kind target), as perception is told it.
perception::TargetSpec read_target(const LineContext& c, const json& o) {
  perception::TargetSpec t;
  t.radius = c.number(o, "radius", "objects[target].");
  t.height = c.number(o, "height", "objects[target].");
  t.tag_size = c.number(o, "tag_size", "objects[target].");
  t.tag_center_height = c.number(o, "tag_center_height", "objects[target].");
  if (o.contains("rim_reflectance")) t.rim_reflectance = c.number(o, "rim_reflectance", "objects[target].");
  if (o.contains("coat_f0")) t.coat_f0 = c.number(o, "coat_f0", "objects[target].");
  t.tag_ids.clear();
  const json& ids = c.at(o, "tag_ids", "objects[target].");
  if (!ids.is_array()) c.fail("objects[target].tag_ids", "must be an array of tag ids");
  for (const json& id : ids) t.tag_ids.insert(c.integer_value(id, "objects[target].tag_ids", 0, 1 << 20));
  try {
    perception::validate(t);
  } catch (const std::invalid_argument& e) { c.fail("objects[target]", e.what()); }
  return t;
}

LabeledImage read_record(const LineContext& c, const json& j, const fs::path& dir) {
  LabeledImage im;
  im.line = c.line;
  const json& file = c.at(j, "file", "");
  if (!file.is_string() || file.get<std::string>().empty()) c.fail("file", "must be a non-empty string");
  im.file = (dir / file.get<std::string>()).string();
  if (j.contains("group")) im.group = c.string(j, "group", "");
  if (j.contains("params")) {
    im.params = j["params"];
    if (!im.params.is_object()) c.fail("params", "must be an object, got " + LineContext::excerpt(im.params));
  }

  const json& cam = c.at(j, "camera", "");
  perception::Intrinsics& K = im.camera.intrinsics;
  K.width = c.integer(cam, "width", "camera.", 1, perception::kMaxImageSide);
  K.height = c.integer(cam, "height", "camera.", 1, perception::kMaxImageSide);
  K.fx = c.number(cam, "fx", "camera.");
  K.fy = c.number(cam, "fy", "camera.");
  K.cx = c.number(cam, "cx", "camera.");
  K.cy = c.number(cam, "cy", "camera.");
  if (cam.contains("distortion")) {
    std::string model = "plumb_bob";
    if (cam.contains("distortion_model")) {
      if (!cam["distortion_model"].is_string()) c.fail("camera.distortion_model", "must be a string");
      model = cam["distortion_model"].get<std::string>();
    }
    const int count = model == "rational_polynomial" ? 8 : model == "equidistant" ? 4 : 5;
    const Eigen::VectorXd d = c.vector(cam, "distortion", "camera.", count);
    try {
      im.camera.distortion = perception::make_distortion(model, std::vector<double>(d.data(), d.data() + d.size()));
    } catch (const std::invalid_argument& e) { c.fail("camera.distortion_model", e.what()); }
  }
  if (cam.contains("transfer")) {
    if (!cam["transfer"].is_string()) c.fail("camera.transfer", "must be \"linear\" or \"srgb\"");
    try {
      im.transfer = perception::parse_transfer(cam["transfer"].get<std::string>());
    } catch (const std::invalid_argument& e) { c.fail("camera.transfer", e.what()); }
  }
  const std::string problem = perception::camera_model_problem(im.camera);
  if (!problem.empty()) c.fail("camera", problem);
  im.pose.yaw = c.number(cam, "yaw", "camera.");
  im.pose.tilt = c.number(cam, "tilt", "camera.");
  im.pose.known = true;
  im.position_W = c.vector(cam, "position_W", "camera.", 3);
  im.pose.height = im.position_W.z();  // the ground is z = 0 in the labels' world

  if (j.contains("objects")) {
    const json& objects = j["objects"];
    if (!objects.is_array()) c.fail("objects", "must be an array");
    for (const json& o : objects) {
      if (!o.is_object() || c.string(o, "kind", "objects[].") != "target") continue;
      im.target = read_target(c, o);
      im.target_center_W = c.vector(o, "center_W", "objects[target].", 2);
    }
  }
  const json& truth = c.at(j, "truth", "");
  const json& present = c.at(truth, "target_present", "truth.");
  if (!present.is_boolean()) c.fail("truth.target_present", "must be true or false");
  im.target_present = present.get<bool>();
  if (im.target_present) {
    if (!im.target) c.fail("objects", "target_present is true but no object has kind \"target\"");
    im.phi_W = c.number(truth, "phi_W", "truth.");
    im.beta = c.number(truth, "beta", "truth.");
    im.rho = c.number(truth, "rho", "truth.");
    im.left = read_edge(c, c.at(truth, "left", "truth."), "truth.left.");
    im.right = read_edge(c, c.at(truth, "right", "truth."), "truth.right.");
    im.visible_fraction = c.number(truth, "visible_fraction", "truth.");
    if (truth.contains("occluding_robots")) {
      const json& robots = truth["occluding_robots"];
      if (!robots.is_array()) c.fail("truth.occluding_robots", "must be an array of robot indices");
      for (const json& r : robots)
        im.occluding_robots.push_back(c.integer_value(r, "truth.occluding_robots", 0, 1 << 20));
    }
    if (truth.contains("tags")) {
      const json& tags = truth["tags"];
      if (!tags.is_array()) c.fail("truth.tags", "must be an array of tag records");
      for (const json& t : tags) {
        if (!t.is_object()) c.fail("truth.tags[]", "must be an object with id and object_id");
        const int object = c.integer(t, "object_id", "truth.tags[].", -1, 1 << 20);
        const int id = c.integer(t, "id", "truth.tags[].", 0, 1 << 20);
        if (object == -1) im.target_tags_visible.push_back(id);
      }
    }
  }
  return im;
}

}  // namespace

ImageSet parse_image_set_labels(const std::string& text, const std::string& name, const std::string& dir) {
  ImageSet set;
  set.dir = dir;
  LineContext c{name, 0};
  std::size_t begin = 0;
  while (begin < text.size()) {
    std::size_t end = text.find('\n', begin);
    const bool complete = end != std::string::npos;
    if (!complete) end = text.size();
    const std::string line = text.substr(begin, end - begin);
    begin = end + 1;
    ++c.line;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    json j;
    try {
      j = json::parse(line);
    } catch (const json::exception&) {  // parse_error, or out_of_range for a number past double
      // A writer stopped mid-line leaves a last line without its newline: that one line
      // is left out with a warning. A complete line that is not JSON is corruption.
      if (!complete && c.line > 1) {
        set.warnings.push_back(name + ":" + std::to_string(c.line) +
                               ": partial last line (no newline, not valid JSON) left out: an interrupted writer?");
        break;
      }
      c.fail("line", "not valid JSON");
    }
    try {
      if (c.line == 1) {
        if (!j.is_object() || !j.contains("format") || j["format"] != "enclose-image-set")
          c.fail("format", "the first line must be the header with format \"enclose-image-set\"");
        if (!j.contains("version") || j["version"] != 1)
          c.fail("version",
                 "must be 1, got " + (j.contains("version") ? LineContext::excerpt(j["version"]) : "nothing"));
        set.header = j;
        if (j.contains("name")) set.name = c.string(j, "name", "");
        continue;
      }
      if (!j.is_object()) c.fail("line", "must be a JSON object (one image record)");
      set.images.push_back(read_record(c, j, dir));
    } catch (const json::exception& e) {
      // A type the checks above did not foresee: still one line that says where.
      std::string what = e.what();
      const std::size_t cut = what.find("] ");
      c.fail("record", cut == std::string::npos ? what : what.substr(cut + 2));
    }
  }
  if (c.line == 0) c.fail("header", "the labels file is empty");
  return set;
}

ImageSet read_image_set(const std::string& dir) {
  const fs::path labels = fs::path(dir) / "labels.jsonl";
  if (!fs::is_directory(dir))
    throw std::runtime_error(dir + ": not a folder (an image set is a folder with labels.jsonl)");
  std::ifstream in(labels, std::ios::binary);
  if (!in) throw std::runtime_error(labels.string() + ": cannot open (an image set needs labels.jsonl)");
  std::ostringstream text;
  text << in.rdbuf();
  return parse_image_set_labels(text.str(), labels.string(), dir);
}

}  // namespace enclose::sim
