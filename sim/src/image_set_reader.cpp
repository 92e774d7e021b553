#include "enclose/sim/image_set_reader.hpp"

#include <filesystem>
#include <fstream>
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
    if (!v.is_number()) fail(path + key, "must be a number, got " + v.dump());
    return v.get<double>();
  }
  Eigen::VectorXd vector(const json& j, const std::string& key, const std::string& path, int size) const {
    const json& v = at(j, key, path);
    if (!v.is_array() || static_cast<int>(v.size()) != size)
      fail(path + key, "must be an array of " + std::to_string(size) + " numbers");
    Eigen::VectorXd out(size);
    for (int i = 0; i < size; ++i) {
      if (!v[i].is_number()) fail(path + key, "must hold numbers, got " + v[i].dump());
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

LabeledImage read_record(const LineContext& c, const json& j, const fs::path& dir) {
  LabeledImage im;
  im.line = c.line;
  const json& file = c.at(j, "file", "");
  if (!file.is_string() || file.get<std::string>().empty()) c.fail("file", "must be a non-empty string");
  im.file = (dir / file.get<std::string>()).string();
  if (j.contains("group") && j["group"].is_string()) im.group = j["group"].get<std::string>();
  if (j.contains("params")) im.params = j["params"];

  const json& cam = c.at(j, "camera", "");
  perception::Intrinsics& K = im.camera.intrinsics;
  K.width = static_cast<int>(c.number(cam, "width", "camera."));
  K.height = static_cast<int>(c.number(cam, "height", "camera."));
  K.fx = c.number(cam, "fx", "camera.");
  K.fy = c.number(cam, "fy", "camera.");
  K.cx = c.number(cam, "cx", "camera.");
  K.cy = c.number(cam, "cy", "camera.");
  if (K.width < 1 || K.height < 1) c.fail("camera.width/height", "must be >= 1");
  if (!(K.fx > 0 && K.fy > 0)) c.fail("camera.fx/fy", "must be > 0");
  if (cam.contains("distortion")) {
    const Eigen::VectorXd d = c.vector(cam, "distortion", "camera.", 5);
    im.camera.distortion = {d[0], d[1], d[2], d[3], d[4]};
  }
  im.pose.yaw = c.number(cam, "yaw", "camera.");
  im.pose.tilt = c.number(cam, "tilt", "camera.");
  im.pose.known = true;
  im.position_W = c.vector(cam, "position_W", "camera.", 3);

  if (j.contains("objects")) {
    const json& objects = j["objects"];
    if (!objects.is_array()) c.fail("objects", "must be an array");
    for (const json& o : objects) {
      if (!o.contains("kind") || o["kind"] != "target") continue;
      perception::TargetSpec t;
      t.radius = c.number(o, "radius", "objects[target].");
      t.height = c.number(o, "height", "objects[target].");
      t.tag_size = c.number(o, "tag_size", "objects[target].");
      t.tag_center_height = c.number(o, "tag_center_height", "objects[target].");
      t.tag_ids.clear();
      for (const json& id : c.at(o, "tag_ids", "objects[target].")) {
        if (!id.is_number_integer()) c.fail("objects[target].tag_ids", "must hold integers");
        t.tag_ids.insert(id.get<int>());
      }
      const Eigen::VectorXd centre = c.vector(o, "center_W", "objects[target].", 2);
      im.target_center_W = centre;
      im.target = t;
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
    if (truth.contains("occluding_robots"))
      for (const json& r : truth["occluding_robots"]) im.occluding_robots.push_back(r.get<int>());
    if (truth.contains("tags"))
      for (const json& t : truth["tags"])
        if (t.contains("object_id") && t["object_id"] == -1) im.target_tags_visible.push_back(t["id"].get<int>());
  }
  return im;
}

}  // namespace

ImageSet read_image_set(const std::string& dir) {
  const fs::path labels = fs::path(dir) / "labels.jsonl";
  std::ifstream in(labels);
  if (!fs::is_directory(dir)) throw std::runtime_error(dir + ": not a folder (an image set is a folder with labels.jsonl)");
  if (!in) throw std::runtime_error(labels.string() + ": cannot open (an image set needs labels.jsonl)");
  ImageSet set;
  set.dir = dir;
  std::string text;
  LineContext c{labels.string(), 0};
  while (std::getline(in, text)) {
    ++c.line;
    if (text.find_first_not_of(" \t\r") == std::string::npos) continue;
    json j;
    try {
      j = json::parse(text);
    } catch (const json::parse_error&) {
      // An interrupted writer leaves at most a partial last line; anything else is corrupt.
      if (in.peek() == std::char_traits<char>::eof()) break;
      c.fail("line", "not valid JSON");
    }
    if (c.line == 1) {
      if (!j.is_object() || j.value("format", "") != "enclose-image-set")
        c.fail("format", "the first line must be the header with format \"enclose-image-set\"");
      if (j.value("version", 0) != 1) c.fail("version", "must be 1, got " + j.value("version", json()).dump());
      set.header = j;
      set.name = j.value("name", "");
      continue;
    }
    set.images.push_back(read_record(c, j, dir));
  }
  if (c.line == 0) c.fail("header", "labels.jsonl is empty");
  return set;
}

}  // namespace enclose::sim
