#include "enclose/io/calibration.hpp"

#include "enclose/config/input_checks.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <opencv2/core.hpp>
#include <cctype>
#include <map>
#include <optional>
#include <sstream>
#include <vector>

namespace enclose::io {

// The names this file takes from perception and config.
using config::find_duplicate_key;
using config::invalid_utf8_offset;
using config::line_at;
using config::parse_finite_number;
using config::printable;
using config::yaml_excerpt;
using perception::Distortion;
using perception::Intrinsics;
using perception::kMaxImageSide;
using perception::make_distortion;
using perception::to_string;

namespace {

[[noreturn]] void fail(const std::string& file, const std::string& field, const std::string& value,
                       const std::string& rule) {
  throw CalibrationError(file + ": " + printable(field) + (value.empty() ? "" : " = " + printable(value)) + ": " +
                         printable(rule));
}

std::string list_str(const std::vector<double>& v) {
  std::ostringstream o;
  o << "[";
  for (std::size_t i = 0; i < v.size(); ++i) o << (i ? ", " : "") << v[i];
  o << "]";
  return o.str();
}

std::string number_str(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

// The checks both formats share, on the values as read.
CameraModel assemble(const std::string& file, int width, int height, const std::vector<double>& K,
                     const std::vector<double>& D, const std::string& model_name, const char* k_field,
                     const char* d_field) {
  const std::string side = "must be 1.." + std::to_string(kMaxImageSide);
  if (width <= 0 || width > kMaxImageSide) fail(file, "image_width", std::to_string(width), side);
  if (height <= 0 || height > kMaxImageSide) fail(file, "image_height", std::to_string(height), side);
  if (K.size() != 9) fail(file, k_field, list_str(K), "must hold 9 numbers (3x3)");
  for (double v : K)
    if (!std::isfinite(v)) fail(file, k_field, list_str(K), "must be finite");
  if (!(K[0] > 0 && K[4] > 0)) fail(file, k_field, list_str(K), "fx and fy must be > 0");
  if (K[1] != 0 || K[3] != 0 || K[6] != 0 || K[7] != 0 || K[8] != 1)
    fail(file, k_field, list_str(K), "must be [fx, 0, cx, 0, fy, cy, 0, 0, 1] (no skew)");
  for (double v : D)
    if (!std::isfinite(v)) fail(file, d_field, list_str(D), "must be finite");
  CameraModel cam;
  cam.intrinsics = Intrinsics{width, height, K[0], K[4], K[2], K[5]};
  try {
    cam.distortion = make_distortion(model_name, D);
  } catch (const std::invalid_argument& e) {
    const bool known = model_name.empty() || model_name == "plumb_bob" || model_name == "rational_polynomial" ||
                       model_name == "equidistant" || model_name == "fisheye";
    if (known)  // the count is wrong for the model
      fail(file, d_field, list_str(D),
           (model_name.empty() ? std::string() : "distortion_model '" + model_name + "': ") + e.what());
    fail(file, "distortion_model", "'" + model_name + "'", e.what());
  }
  const std::string problem = camera_model_problem(cam);
  if (!problem.empty()) throw CalibrationError(file + ": " + problem);
  return cam;
}

std::vector<double> ros_matrix(const std::string& file, const YAML::Node& root, const char* key, int rows, int cols,
                               bool required) {
  const YAML::Node n = root[key];
  if (!n.IsDefined()) {
    if (required) fail(file, key, "", "missing (required)");
    return {};
  }
  if (!n.IsMap() || !n["data"].IsSequence()) fail(file, key, "", "must be a mapping with rows, cols and data");
  std::vector<double> data;
  try {
    data = n["data"].as<std::vector<double>>();
  } catch (const YAML::Exception&) { fail(file, std::string(key) + ".data", "", "must be a list of numbers"); }
  // Calibration matrices are at most 3x4: larger sizes are refused before any arithmetic.
  auto dimension = [&](const char* which, int fallback) {
    const YAML::Node d = n[which];
    if (!d.IsDefined()) return fallback;
    const std::optional<double> v = d.IsScalar() ? parse_finite_number(d.Scalar()) : std::nullopt;
    if (!v || *v != std::floor(*v) || *v < 1 || *v > 16)
      fail(file, std::string(key) + "." + which, yaml_excerpt(d), "must be an integer 1..16");
    return static_cast<int>(*v);
  };
  const int r = dimension("rows", rows), c = dimension("cols", cols);
  if (data.size() != static_cast<std::size_t>(r) * static_cast<std::size_t>(c))
    fail(file, std::string(key) + ".data", list_str(data),
         "holds " + std::to_string(data.size()) + " numbers but rows x cols = " + std::to_string(r * c));
  if (rows > 0 && (r != rows || c != cols))
    fail(file, std::string(key), std::to_string(r) + "x" + std::to_string(c),
         "must be " + std::to_string(rows) + "x" + std::to_string(cols));
  return data;
}

/// A finite number at `key` of a YAML mapping (the field's formats below).
double number_at(const std::string& file, const YAML::Node& map, const std::string& path, const char* key) {
  const YAML::Node n = map[key];
  if (!n.IsDefined()) fail(file, path + key, "", "missing (required)");
  const std::optional<double> v = n.IsScalar() ? parse_finite_number(n.Scalar()) : std::nullopt;
  if (!v) fail(file, path + key, n.IsScalar() ? n.Scalar() : "", "must be a number");
  return *v;
}

std::vector<double> numbers_at(const std::string& file, const YAML::Node& map, const std::string& path, const char* key,
                               std::size_t size) {
  const YAML::Node n = map[key];
  if (!n.IsDefined()) fail(file, path + key, "", "missing (required)");
  if (!n.IsSequence() || (size && n.size() != size))
    fail(file, path + key, yaml_excerpt(n),
         size ? "must be a list of " + std::to_string(size) + " numbers" : "must be a list of numbers");
  std::vector<double> out;
  for (std::size_t i = 0; i < n.size() && i < 64; ++i) {
    const std::optional<double> v = n[i].IsScalar() ? parse_finite_number(n[i].Scalar()) : std::nullopt;
    if (!v) fail(file, path + key, yaml_excerpt(n), "must be a list of numbers");
    out.push_back(*v);
  }
  return out;
}

/// K, row-major, from the four numbers the field's formats give.
std::vector<double> camera_matrix(double fx, double fy, double cx, double cy) {
  return {fx, 0, cx, 0, fy, cy, 0, 0, 1};
}

int side_of(const std::string& file, const std::string& field, double v) {
  if (v != std::floor(v) || v < 1 || v > kMaxImageSide)
    fail(file, field, number_str(v), "must be an integer 1.." + std::to_string(kMaxImageSide));
  return static_cast<int>(v);
}

/// What the camera model cannot represent, refused by name.
[[noreturn]] void unrepresentable(const std::string& file, const std::string& field, const std::string& model,
                                  const std::string& what) {
  fail(file, field, "'" + model + "'",
       what +
           ": not a model enclose's camera represents (pinhole with plumb_bob, rational_polynomial or "
           "equidistant distortion)");
}

/// A Kalibr camchain (cam0, cam1, ...: camera_model, intrinsics [fu, fv, pu, pv],
/// distortion_model radtan / equidistant / none, distortion_coeffs, resolution [w, h]).
CameraModel parse_kalibr(const YAML::Node& root, const std::string& file, const std::string& camera) {
  std::vector<std::string> names;
  for (const auto& kv : root)
    if (kv.first.IsScalar() && kv.second.IsMap() && kv.second["camera_model"].IsDefined())
      names.push_back(kv.first.Scalar());
  const std::string name = camera.empty() ? (root["cam0"].IsDefined() ? "cam0" : names.front()) : camera;
  if (std::find(names.begin(), names.end(), name) == names.end()) {
    std::string held;
    for (const std::string& n : names) held += (held.empty() ? "" : ", ") + n;
    fail(file, "camera", "'" + name + "'", "the camchain holds " + held);
  }
  const YAML::Node cam = root[name];
  const std::string path = name + ".";
  const std::string model = cam["camera_model"].IsScalar() ? cam["camera_model"].Scalar() : "";
  if (model != "pinhole") {
    const std::string what = model == "omni"   ? "the unified omnidirectional (Mei) model"
                             : model == "ds"   ? "the double sphere model"
                             : model == "eucm" ? "the extended unified model"
                                               : "Kalibr's camera model '" + model + "'";
    unrepresentable(file, path + "camera_model", model, what);
  }
  const std::vector<double> in = numbers_at(file, cam, path, "intrinsics", 4);
  const std::vector<double> res = numbers_at(file, cam, path, "resolution", 2);
  const std::string dm = cam["distortion_model"].IsScalar() ? cam["distortion_model"].Scalar() : "none";
  std::vector<double> D = cam["distortion_coeffs"].IsDefined() ? numbers_at(file, cam, path, "distortion_coeffs", 0)
                                                               : std::vector<double>{};
  std::string ours;
  if (dm == "radtan") {
    if (D.size() != 4) fail(file, path + "distortion_coeffs", list_str(D), "radtan holds 4: k1, k2, p1, p2");
    D.push_back(0.0);  // plumb_bob's k3
    ours = "plumb_bob";
  } else if (dm == "equidistant") {
    ours = "equidistant";
  } else if (dm == "none") {
    D.assign(5, 0.0);
    ours = "plumb_bob";
  } else {
    unrepresentable(file, path + "distortion_model", dm, "Kalibr's distortion model '" + dm + "'");
  }
  const std::vector<double> K = camera_matrix(in[0], in[1], in[2], in[3]);
  const int w = side_of(file, path + "resolution", res[0]), h = side_of(file, path + "resolution", res[1]);
  return assemble(file, w, h, K, D, ours, (path + "intrinsics").c_str(), (path + "distortion_coeffs").c_str());
}

/// camodocal's (and VINS-Fusion's) camera YAML: model_type PINHOLE (projection_parameters
/// fx fy cx cy, distortion_parameters k1 k2 p1 p2) or KANNALA_BRANDT (k2..k5, mu mv u0
/// v0: OpenCV's fisheye, the equidistant model); MEI and SCARAMUZZA are refused by name.
CameraModel parse_camodocal(const YAML::Node& root, const std::string& file) {
  const std::string type = root["model_type"].IsScalar() ? root["model_type"].Scalar() : "";
  const int w = side_of(file, "image_width", number_at(file, root, "", "image_width"));
  const int h = side_of(file, "image_height", number_at(file, root, "", "image_height"));
  const YAML::Node p = root["projection_parameters"];
  if ((type == "PINHOLE" || type == "KANNALA_BRANDT") && !p.IsMap())
    fail(file, "projection_parameters", "", "missing or not a mapping (required)");
  if (type == "PINHOLE") {
    const YAML::Node d = root["distortion_parameters"];
    if (!d.IsMap()) fail(file, "distortion_parameters", "", "missing or not a mapping (required)");
    const std::string pp = "projection_parameters.", dp = "distortion_parameters.";
    const std::vector<double> K = camera_matrix(number_at(file, p, pp, "fx"), number_at(file, p, pp, "fy"),
                                                number_at(file, p, pp, "cx"), number_at(file, p, pp, "cy"));
    const std::vector<double> D{number_at(file, d, dp, "k1"), number_at(file, d, dp, "k2"),
                                number_at(file, d, dp, "p1"), number_at(file, d, dp, "p2"), 0.0};
    return assemble(file, w, h, K, D, "plumb_bob", "projection_parameters", "distortion_parameters");
  }
  if (type == "KANNALA_BRANDT") {
    const std::string pp = "projection_parameters.";
    const std::vector<double> K = camera_matrix(number_at(file, p, pp, "mu"), number_at(file, p, pp, "mv"),
                                                number_at(file, p, pp, "u0"), number_at(file, p, pp, "v0"));
    const std::vector<double> D{number_at(file, p, pp, "k2"), number_at(file, p, pp, "k3"),
                                number_at(file, p, pp, "k4"), number_at(file, p, pp, "k5")};
    return assemble(file, w, h, K, D, "equidistant", "projection_parameters", "projection_parameters");
  }
  unrepresentable(file, "model_type", type,
                  type == "MEI"          ? "the unified omnidirectional (Mei) model"
                  : type == "SCARAMUZZA" ? "Scaramuzza's omnidirectional model"
                                         : "camodocal's model '" + type + "'");
}

/// ROS camera_calibration's .ini ([image] width, height; [name] camera matrix,
/// distortion, rectification, projection), as camera_calibration_parsers writes it: 5
/// distortion coefficients are plumb_bob, 8 rational_polynomial.
CameraModel parse_ros_ini(const std::string& text, const std::string& file) {
  std::map<std::string, std::vector<double>> values;
  std::string key;
  std::istringstream lines(text);
  std::string line;
  for (int number = 1; std::getline(lines, line); ++number) {
    const std::size_t hash = line.find('#');
    if (hash != std::string::npos) line.erase(hash);
    const std::size_t a = line.find_first_not_of(" \t\r"), b = line.find_last_not_of(" \t\r");
    if (a == std::string::npos) continue;
    line = line.substr(a, b - a + 1);
    if (line.front() == '[') continue;  // a section: [image], then the camera's name
    if (std::isalpha(static_cast<unsigned char>(line.front()))) {
      key = line;
      continue;
    }
    std::istringstream numbers(line);
    std::string word;
    while (numbers >> word) {
      const std::optional<double> v = parse_finite_number(word);
      if (!v || key.empty())
        fail(file, "line " + std::to_string(number), word, key.empty() ? "a value before any key" : "must be a number");
      values[key].push_back(*v);
    }
  }
  auto one = [&](const char* k) {
    if (values[k].size() != 1) fail(file, k, list_str(values[k]), "must be one number");
    return values[k][0];
  };
  const int w = side_of(file, "width", one("width")), h = side_of(file, "height", one("height"));
  const std::vector<double>& D = values["distortion"];
  if (D.size() != 5 && D.size() != 8 && !D.empty())
    fail(file, "distortion", list_str(D), "must hold 5 (plumb_bob) or 8 (rational_polynomial) numbers");
  return assemble(file, w, h, values["camera matrix"], D, D.size() == 8 ? "rational_polynomial" : "plumb_bob",
                  "camera matrix", "distortion");
}

CameraModel parse_ros(const std::string& text, const std::string& file, const std::string& camera) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    fail(file, "line " + std::to_string(e.mark.line + 1), "", "not valid YAML: " + printable(e.msg));
  }
  if (!root.IsMap()) fail(file, "(top level)", "", "must be a ROS camera_info mapping");
  if (const auto dup = find_duplicate_key(root))
    fail(file, dup->path, "", "line " + std::to_string(dup->line) + ": key given twice (YAML keys must be unique)");
  try {
    for (const auto& kv : root)
      if (kv.first.IsScalar() && kv.second.IsMap() && kv.second["camera_model"].IsDefined())
        return parse_kalibr(root, file, camera);
    if (!camera.empty()) fail(file, "camera", "'" + camera + "'", "only a Kalibr camchain names its cameras");
    // ROS 1's camera_calibration (and ROS 2's camera_info_manager) write image_width,
    // camera_matrix: {rows, cols, data}; a CameraInfo message as YAML (ros2 topic echo)
    // spells it width, height, k, d.
    const bool message = !root["image_width"].IsDefined() && root["width"].IsDefined() && root["k"].IsDefined();
    const char* width_key = message ? "width" : "image_width";
    const char* height_key = message ? "height" : "image_height";
    if (!root[width_key].IsDefined()) fail(file, width_key, "", "missing (required)");
    if (!root[height_key].IsDefined()) fail(file, height_key, "", "missing (required)");
    auto side = [&](const char* key) {
      const YAML::Node d = root[key];
      const std::optional<double> v = d.IsScalar() ? parse_finite_number(d.Scalar()) : std::nullopt;
      if (!v || *v != std::floor(*v) || *v < 1 || *v > kMaxImageSide)
        fail(file, key, yaml_excerpt(d), "must be an integer 1.." + std::to_string(kMaxImageSide));
      return static_cast<int>(*v);
    };
    const int w = side(width_key), h = side(height_key);
    auto flat = [&](const char* key, std::size_t size, bool required) {
      const YAML::Node n = root[key];
      if (!n.IsDefined()) {
        if (required) fail(file, key, "", "missing (required)");
        return std::vector<double>{};
      }
      if (!n.IsSequence()) fail(file, key, yaml_excerpt(n), "must be a list of numbers");
      std::vector<double> v;
      try {
        v = n.as<std::vector<double>>();
      } catch (const YAML::Exception&) { fail(file, key, yaml_excerpt(n), "must be a list of numbers"); }
      if (size && v.size() != size) fail(file, key, list_str(v), "must hold " + std::to_string(size) + " numbers");
      return v;
    };
    const std::vector<double> K = message ? flat("k", 9, true) : ros_matrix(file, root, "camera_matrix", 3, 3, true);
    const std::vector<double> D =
        message ? flat("d", 0, false) : ros_matrix(file, root, "distortion_coefficients", 0, 0, false);
    // ROS 1's early camera_calibration_parsers wrote the lens model as camera_model.
    const char* model_key =
        !root["distortion_model"].IsDefined() && root["camera_model"].IsScalar() ? "camera_model" : "distortion_model";
    const std::string model = root[model_key].IsDefined() ? root[model_key].as<std::string>() : "";
    return assemble(file, w, h, K, D, model, message ? "k" : "camera_matrix.data",
                    message ? "d" : "distortion_coefficients.data");
  } catch (const YAML::Exception& e) { fail(file, "line " + std::to_string(e.mark.line + 1), "", printable(e.msg)); }
}

CameraModel parse_opencv_storage(const std::string& text, const std::string& file, int format);

/// OpenCV's FileStorage asserts (cv::Exception) on shapes it does not expect, a top level
/// that is not a mapping say: every such failure becomes the one-line CalibrationError.
CameraModel parse_opencv(const std::string& text, const std::string& file, int format) {
  // OpenCV 4.6's FileStorage parsers read C strings: a NUL or another control byte in
  // the text can crash its XML parser (found by fuzz_calibration). Text calibrations
  // never hold them, so they are refused before OpenCV sees the text.
  for (std::size_t i = 0; i < text.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if ((c < 0x20 && c != '\t' && c != '\n' && c != '\r') || c == 0x7f)
      fail(file, "line " + std::to_string(line_at(text, i)), "",
           "holds a control byte (" + printable(std::string(1, static_cast<char>(c))) + "): not a text calibration");
  }
  // OpenCV 4.6's YAML parser also loops forever on some malformed text (fuzz_calibration:
  // "  b: 2\n--\n-", "%YAML:1.0\n---L:0\n--\n-"). What OpenCV writes is a top-level
  // mapping: after the %YAML line, each line at column 0 is a key or a lone "---", the
  // first key at column 0. Anything else is refused before OpenCV's parser sees it.
  if (format == cv::FileStorage::FORMAT_YAML) {
    std::istringstream lines(text);
    std::string line;
    bool key_seen = false;
    for (int number = 1; std::getline(lines, line); ++number) {
      const std::size_t first = line.find_first_not_of(" \t\r");
      if (first == std::string::npos || line[first] == '#' || (number == 1 && line.rfind("%YAML", 0) == 0)) continue;
      const std::string at = "line " + std::to_string(number);
      if (line.rfind("---", 0) == 0) {
        if (line.find_first_not_of(" \t\r", 3) != std::string::npos)
          fail(file, at, "", "a '---' document marker must stand alone on its line (an OpenCV FileStorage YAML)");
        continue;
      }
      if (!key_seen && first > 0)
        fail(file, at, "", "the first key is indented: an OpenCV FileStorage YAML starts its keys at column 0");
      if (first == 0 && (line[0] == '-' || line[0] == '%'))
        fail(file, at, "",
             "a top-level line starts with '" + std::string(1, line[0]) +
                 "': an OpenCV FileStorage YAML is a mapping of keys");
      key_seen = true;
    }
  }
  try {
    return parse_opencv_storage(text, file, format);
  } catch (const CalibrationError&) { throw; } catch (const cv::Exception& e) {
    fail(file, "(file)", "", "not a readable OpenCV FileStorage calibration: " + e.err);
  } catch (const std::exception&) {
    // Its parser also lets standard exceptions through (a length it read as a string size).
    fail(file, "(file)", "", "not a readable OpenCV FileStorage calibration");
  }
}

// OpenCV FileStorage's XML as its writer lays it out: <opencv_storage> holding one element
// per key, whose text is a number or a string, or, with type_id="opencv-matrix", child
// elements rows, cols, dt and data. A strict reader of that subset (OpenCV 4.6's own XML
// parser crashes on malformed input: tests/fuzz/regressions/calibration), giving the same
// tree as a YAML or JSON file.
class StorageXml {
 public:
  StorageXml(const std::string& text, const std::string& file) : t_(text), file_(file) {}
  YAML::Node parse() {
    skip_prolog();
    std::string name = open_tag();
    if (name != "opencv_storage") error("the root element is <" + name + ">, not <opencv_storage>");
    YAML::Node root = children("opencv_storage", 0);
    skip_space();
    if (at_ != t_.size()) error("text after </opencv_storage>");
    return root;
  }

 private:
  [[noreturn]] void error(const std::string& what) const {
    fail(file_, "line " + std::to_string(line_at(t_, std::min(at_, t_.size() ? t_.size() - 1 : 0))), "",
         "OpenCV FileStorage XML: " + what);
  }
  void skip_space() {
    while (at_ < t_.size()) {
      if (std::isspace(static_cast<unsigned char>(t_[at_]))) {
        ++at_;
      } else if (t_.compare(at_, 4, "<!--") == 0) {
        const std::size_t end = t_.find("-->", at_ + 4);
        if (end == std::string::npos) error("a comment that does not end");
        at_ = end + 3;
      } else {
        return;
      }
    }
  }
  void skip_prolog() {
    skip_space();
    if (t_.compare(at_, 5, "<?xml") == 0) {
      const std::size_t end = t_.find("?>", at_);
      if (end == std::string::npos) error("an <?xml declaration that does not end");
      at_ = end + 2;
    }
    skip_space();
  }
  std::string name() {
    const std::size_t start = at_;
    while (at_ < t_.size() &&
           (std::isalnum(static_cast<unsigned char>(t_[at_])) || t_[at_] == '_' || t_[at_] == '-' || t_[at_] == '.'))
      ++at_;
    if (at_ == start) error("an element name expected");
    return t_.substr(start, at_ - start);
  }
  /// "<name attr="v" ...>"; attributes kept in attrs_.
  std::string open_tag() {
    skip_space();
    if (at_ >= t_.size() || t_[at_] != '<') error("an element expected");
    ++at_;
    const std::string n = name();
    attrs_.clear();
    for (;;) {
      skip_space();
      if (at_ >= t_.size()) error("<" + n + " does not end");
      if (t_[at_] == '>') {
        ++at_;
        return n;
      }
      const std::string key = name();
      skip_space();
      if (at_ + 1 >= t_.size() || t_[at_] != '=' || (t_[at_ + 1] != '"' && t_[at_ + 1] != '\''))
        error("attribute " + key + " of <" + n + "> without a quoted value");
      const char quote = t_[at_ + 1];
      const std::size_t end = t_.find(quote, at_ + 2);
      if (end == std::string::npos) error("attribute " + key + " of <" + n + "> does not end");
      attrs_[key] = t_.substr(at_ + 2, end - at_ - 2);
      at_ = end + 1;
    }
  }
  /// The elements inside <parent> up to </parent>, as a map; text elements as scalars.
  YAML::Node children(const std::string& parent, int depth) {
    if (depth > 4) error("elements nested too deep for a calibration");
    YAML::Node map(YAML::NodeType::Map);
    for (;;) {
      skip_space();
      if (t_.compare(at_, 2, "</") == 0) {
        at_ += 2;
        if (name() != parent) error("</" + parent + "> expected");
        skip_space();
        if (at_ >= t_.size() || t_[at_] != '>') error("</" + parent + " does not end");
        ++at_;
        return map;
      }
      const std::string key = open_tag();
      const bool matrix = attrs_.count("type_id") && attrs_["type_id"] == "opencv-matrix";
      if (map[key].IsDefined()) error("<" + key + "> given twice");
      if (matrix) {
        map[key] = children(key, depth + 1);
      } else {
        const std::size_t end = t_.find('<', at_);
        if (end == std::string::npos) error("<" + key + "> does not end");
        std::string text = t_.substr(at_, end - at_);
        at_ = end;
        if (t_.compare(at_, 2, "</") != 0) error("<" + key + "> holds elements; only opencv-matrix ones may");
        at_ += 2;
        if (name() != key) error("</" + key + "> expected");
        skip_space();
        if (at_ >= t_.size() || t_[at_] != '>') error("</" + key + " does not end");
        ++at_;
        const std::size_t first = text.find_first_not_of(" \t\r\n"), last = text.find_last_not_of(" \t\r\n");
        text = first == std::string::npos ? "" : text.substr(first, last - first + 1);
        const bool quoted = text.size() >= 2 && text.front() == '"' && text.back() == '"';
        if (quoted) text = text.substr(1, text.size() - 2);
        // Numbers separated by spaces: a sequence (a matrix's data, a std::vector).
        if (!quoted && (key == "data" || text.find_first_of(" \t\r\n") != std::string::npos)) {
          YAML::Node seq(YAML::NodeType::Sequence);
          std::istringstream words(text);
          for (std::string w; words >> w;) seq.push_back(w);
          map[key] = seq;
        } else {
          map[key] = text;
        }
      }
    }
  }

  const std::string& t_;
  const std::string& file_;
  std::size_t at_ = 0;
  std::map<std::string, std::string> attrs_;
};

CameraModel parse_opencv_storage(const std::string& text, const std::string& file, int format) {
  YAML::Node root;
  if (format == cv::FileStorage::FORMAT_XML) {
    root = StorageXml(text, file).parse();
  } else {
    // OpenCV's YAML opens with "%YAML:1.0", which YAML 1.2 spells "%YAML 1.2": the
    // directive goes; its !!opencv-matrix tags are kept as tags. JSON is YAML already.
    std::string yaml = text;
    if (yaml.rfind("%YAML:", 0) == 0) yaml.erase(0, yaml.find('\n'));
    try {
      root = YAML::Load(yaml);
    } catch (const YAML::Exception& e) {
      fail(file, "line " + std::to_string(e.mark.line + 1), "", "not valid YAML or JSON: " + printable(e.msg));
    }
    if (const auto dup = find_duplicate_key(root))
      fail(file, dup->path, "", "line " + std::to_string(dup->line) + ": key given twice (keys must be unique)");
  }
  if (!root.IsMap()) fail(file, "(top level)", "", "must be a mapping of keys (an OpenCV FileStorage calibration)");
  if (root["model_type"].IsDefined()) return parse_camodocal(root, file);
  // The spellings OpenCV's own tools write: samples/cpp/calibration.cpp (image_width,
  // camera_matrix, distortion_coefficients), the interactive calibration app
  // (cameraResolution, cameraMatrix, dist_coeffs), and distCoeffs.
  auto first_key = [&](std::initializer_list<const char*> keys) -> std::string {
    for (const char* k : keys)
      if (root[k].IsDefined()) return k;
    return "";
  };
  auto number = [&](const YAML::Node& n, const std::string& key) {
    const std::optional<double> v = n.IsScalar() ? parse_finite_number(n.Scalar()) : std::nullopt;
    if (!v) fail(file, key, n.IsScalar() ? n.Scalar() : "", "must be a number");
    return *v;
  };
  auto side = [&](const YAML::Node& n, const std::string& key) {
    const double v = number(n, key);
    if (v != std::floor(v) || v < 1 || v > kMaxImageSide)
      fail(file, key, n.Scalar(), "must be an integer 1.." + std::to_string(kMaxImageSide));
    return static_cast<int>(v);
  };
  auto matrix = [&](const std::string& key) {
    const YAML::Node n = root[key];
    std::vector<double> out;
    if (n.IsSequence()) {  // a plain list, as some writers give distortion
      for (std::size_t i = 0; i < n.size() && i < 256; ++i) out.push_back(number(n[i], key));
      return out;
    }
    if (!n.IsMap() || !n["rows"].IsDefined() || !n["cols"].IsDefined() || !n["data"].IsSequence())
      fail(file, key, "", "must be an opencv-matrix with rows, cols and data");
    const double rows = number(n["rows"], key + ".rows"), cols = number(n["cols"], key + ".cols");
    if (rows != std::floor(rows) || cols != std::floor(cols) || rows < 1 || rows > 16 || cols < 1 || cols > 16)
      fail(file, key, n["rows"].Scalar() + "x" + n["cols"].Scalar(), "rows and cols must be 1..16");
    const YAML::Node data = n["data"];
    if (data.size() != static_cast<std::size_t>(rows * cols))
      fail(file, key + ".data", std::to_string(data.size()) + " numbers",
           "rows x cols = " + std::to_string(static_cast<int>(rows * cols)));
    for (const YAML::Node& v : data) out.push_back(number(v, key + ".data"));
    return out;
  };
  int w = 0, h = 0;
  if (const std::string res = first_key({"cameraResolution"}); !res.empty() && !root["image_width"].IsDefined()) {
    const std::vector<double> wh = matrix(res);
    if (wh.size() != 2) fail(file, res, list_str(wh), "must be [width, height]");
    w = side(YAML::Node(wh[0]), res);
    h = side(YAML::Node(wh[1]), res);
  } else {
    for (const char* k : {"image_width", "image_height"})
      if (!root[k].IsDefined()) fail(file, k, "", "missing (required)");
    w = side(root["image_width"], "image_width");
    h = side(root["image_height"], "image_height");
  }
  const std::string k_key = first_key({"camera_matrix", "cameraMatrix"});
  if (k_key.empty()) fail(file, "camera_matrix", "", "missing (required; or cameraMatrix)");
  const std::vector<double> K = matrix(k_key);
  const std::string d_key = first_key({"distortion_coefficients", "dist_coeffs", "distCoeffs"});
  const std::vector<double> D = d_key.empty() ? std::vector<double>{} : matrix(d_key);
  std::string model;
  if (root["distortion_model"].IsDefined()) {
    if (!root["distortion_model"].IsScalar()) fail(file, "distortion_model", "", "must be a string");
    model = root["distortion_model"].Scalar();
  }
  return assemble(file, w, h, K, D, model, k_key.c_str(), d_key.empty() ? "distortion_coefficients" : d_key.c_str());
}

}  // namespace

CameraModel parse_calibration(const std::string& text, const std::string& name, const std::string& camera) {
  if (text.find_first_not_of(" \t\r\n") == std::string::npos) fail(name, "(file)", "", "is empty");
  if (const auto bad = invalid_utf8_offset(text))
    fail(name, "line " + std::to_string(line_at(text, *bad)), "", "not UTF-8 text (byte " + std::to_string(*bad) + ")");
  // OpenCV's writer starts YAML with the %YAML:1.0 directive and tags matrices
  // opencv-matrix.
  const std::size_t start = text.find_first_not_of(" \t\r\n");
  // What OpenCV's FileStorage writes: XML (<?xml / <opencv_storage>), JSON ({), or YAML
  // opening with the %YAML:1.0 directive and tagging matrices opencv-matrix; anything
  // else is a ROS camera_info YAML.
  // ROS camera_calibration's .ini: a line "[image]".
  if (text.find("[image]") != std::string::npos && text.find("camera matrix") != std::string::npos) {
    if (!camera.empty()) fail(name, "camera", "'" + camera + "'", "only a Kalibr camchain names its cameras");
    return parse_ros_ini(text, name);
  }
  if (!camera.empty() && (text.compare(start, 1, "<") == 0 || text.compare(start, 1, "{") == 0))
    fail(name, "camera", "'" + camera + "'", "only a Kalibr camchain names its cameras");
  if (text.compare(start, 1, "<") == 0) return parse_opencv(text, name, cv::FileStorage::FORMAT_XML);
  if (text.compare(start, 1, "{") == 0) return parse_opencv(text, name, cv::FileStorage::FORMAT_JSON);
  const bool opencv = text.rfind("%YAML:1.0", 0) == 0 || text.find("!!opencv-matrix") != std::string::npos;
  if (opencv && !camera.empty()) fail(name, "camera", "'" + camera + "'", "only a Kalibr camchain names its cameras");
  return opencv ? parse_opencv(text, name, cv::FileStorage::FORMAT_YAML) : parse_ros(text, name, camera);
}

CameraModel load_calibration(const std::string& path, const std::string& camera) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CalibrationError(path + ": cannot open the calibration file (" + std::strerror(errno) + ")");
  std::ostringstream text;
  text << in.rdbuf();
  return parse_calibration(text.str(), path, camera);
}

std::string ros_camera_info_yaml(const CameraModel& cam, const std::string& camera_name) {
  const Intrinsics& k = cam.intrinsics;
  const Distortion& d = cam.distortion;
  std::ostringstream o;
  o.precision(17);
  const std::vector<double> c = d.coefficients();
  o << "image_width: " << k.width << "\nimage_height: " << k.height << "\ncamera_name: " << camera_name
    << "\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: [" << k.fx << ", 0, " << k.cx << ", 0, " << k.fy << ", " << k.cy
    << ", 0, 0, 1]\ndistortion_model: " << to_string(d.model)
    << "\ndistortion_coefficients:\n  rows: 1\n  cols: " << c.size() << "\n  data: [";
  for (std::size_t i = 0; i < c.size(); ++i) o << (i ? ", " : "") << c[i];
  o << "]\nrectification_matrix:\n  rows: 3\n  cols: 3\n  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n"
    << "projection_matrix:\n  rows: 3\n  cols: 4\n  data: [" << k.fx << ", 0, " << k.cx << ", 0, 0, " << k.fy << ", "
    << k.cy << ", 0, 0, 0, 1, 0]\n";
  return o.str();
}

}  // namespace enclose::io
