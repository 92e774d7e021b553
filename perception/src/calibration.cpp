#include "enclose/perception/calibration.hpp"

#include "enclose/perception/input_checks.hpp"

#include <yaml-cpp/yaml.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <opencv2/core.hpp>
#include <sstream>
#include <vector>

namespace enclose::perception {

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
  if (!model_name.empty() && model_name != "plumb_bob")
    fail(file, "distortion_model", "'" + model_name + "'",
         "only plumb_bob is supported (not rational_polynomial, equidistant or fisheye)");
  if (!D.empty() && D.size() != 5 && D.size() != 4)
    fail(file, d_field, list_str(D), "plumb_bob takes 5 coefficients k1, k2, p1, p2, k3 (or 4 without k3)");
  for (double v : D)
    if (!std::isfinite(v)) fail(file, d_field, list_str(D), "must be finite");
  CameraModel cam;
  cam.intrinsics = Intrinsics{width, height, K[0], K[4], K[2], K[5]};
  if (D.size() >= 4) cam.distortion = Distortion{D[0], D[1], D[2], D[3], D.size() == 5 ? D[4] : 0.0};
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

CameraModel parse_ros(const std::string& text, const std::string& file) {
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
    if (!root["image_width"].IsDefined()) fail(file, "image_width", "", "missing (required)");
    if (!root["image_height"].IsDefined()) fail(file, "image_height", "", "missing (required)");
    auto side = [&](const char* key) {
      const YAML::Node d = root[key];
      const std::optional<double> v = d.IsScalar() ? parse_finite_number(d.Scalar()) : std::nullopt;
      if (!v || *v != std::floor(*v) || *v < 1 || *v > kMaxImageSide)
        fail(file, key, yaml_excerpt(d), "must be an integer 1.." + std::to_string(kMaxImageSide));
      return static_cast<int>(*v);
    };
    const int w = side("image_width"), h = side("image_height");
    const std::vector<double> K = ros_matrix(file, root, "camera_matrix", 3, 3, true);
    const std::vector<double> D = ros_matrix(file, root, "distortion_coefficients", 0, 0, false);
    const std::string model = root["distortion_model"].IsDefined() ? root["distortion_model"].as<std::string>() : "";
    return assemble(file, w, h, K, D, model, "camera_matrix.data", "distortion_coefficients.data");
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

CameraModel parse_opencv_storage(const std::string& text, const std::string& file, int format) {
  cv::FileStorage fs;
  try {
    fs.open(text, cv::FileStorage::READ | cv::FileStorage::MEMORY | format);
  } catch (const cv::Exception& e) {
    fail(file, "(file)", "", "not a readable OpenCV FileStorage file: " + printable(e.err));
  }
  if (!fs.isOpened()) fail(file, "(file)", "", "not a readable OpenCV FileStorage YAML");
  auto read_int = [&](const char* key) {
    const cv::FileNode n = fs[key];
    if (n.empty()) fail(file, key, "", "missing (required)");
    if (!n.isInt()) fail(file, key, "", "must be an integer");
    return static_cast<int>(n);
  };
  auto read_mat = [&](const char* key, bool required) {
    cv::Mat m;
    const cv::FileNode n = fs[key];
    if (n.empty()) {
      if (required) fail(file, key, "", "missing (required)");
      return std::vector<double>{};
    }
    // OpenCV allocates rows x cols before it reads the data: bound them first.
    const cv::FileNode rows = n["rows"], cols = n["cols"];
    if (!n.isMap() || !rows.isInt() || !cols.isInt())
      fail(file, key, "", "must be an opencv-matrix with integer rows and cols");
    if (static_cast<int>(rows) < 1 || static_cast<int>(rows) > 16 || static_cast<int>(cols) < 1 ||
        static_cast<int>(cols) > 16)
      fail(file, key, std::to_string(static_cast<int>(rows)) + "x" + std::to_string(static_cast<int>(cols)),
           "rows and cols must be 1..16");
    try {
      n >> m;
    } catch (const cv::Exception& e) { fail(file, key, "", "must be an opencv-matrix: " + printable(e.err)); }
    if (m.empty()) fail(file, key, "", "must be an opencv-matrix");
    m.convertTo(m, CV_64F);
    return std::vector<double>(m.begin<double>(), m.end<double>());
  };
  const int w = read_int("image_width"), h = read_int("image_height");
  const std::vector<double> K = read_mat("camera_matrix", true);
  const std::vector<double> D = read_mat("distortion_coefficients", false);
  std::string model;
  const cv::FileNode model_node = fs["distortion_model"];
  if (!model_node.empty()) {
    if (!model_node.isString()) fail(file, "distortion_model", "", "must be a string");
    model = static_cast<std::string>(model_node);
  }
  return assemble(file, w, h, K, D, model, "camera_matrix", "distortion_coefficients");
}

}  // namespace

CameraModel parse_calibration(const std::string& text, const std::string& name) {
  if (text.find_first_not_of(" \t\r\n") == std::string::npos) fail(name, "(file)", "", "is empty");
  if (const auto bad = invalid_utf8_offset(text))
    fail(name, "line " + std::to_string(line_at(text, *bad)), "", "not UTF-8 text (byte " + std::to_string(*bad) + ")");
  // OpenCV's writer starts YAML with the %YAML:1.0 directive and tags matrices
  // opencv-matrix.
  const std::size_t start = text.find_first_not_of(" \t\r\n");
  // OpenCV 4.6's XML parser crashes on malformed input (a 15-byte "<?xml versioN=" is
  // enough; fuzz_calibration found several), so XML is refused rather than handed to it.
  if (text.compare(start, 1, "<") == 0)
    fail(name, "(file)", "",
         "an XML calibration: OpenCV's XML reader is not safe on untrusted input; "
         "write it as YAML (cv::FileStorage with a .yaml name) or ROS camera_info");
  const bool opencv = text.rfind("%YAML:1.0", 0) == 0 || text.find("!!opencv-matrix") != std::string::npos;
  return opencv ? parse_opencv(text, name, cv::FileStorage::FORMAT_YAML) : parse_ros(text, name);
}

CameraModel load_calibration(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CalibrationError(path + ": cannot open the calibration file (" + std::strerror(errno) + ")");
  std::ostringstream text;
  text << in.rdbuf();
  return parse_calibration(text.str(), path);
}

std::string ros_camera_info_yaml(const CameraModel& cam, const std::string& camera_name) {
  const Intrinsics& k = cam.intrinsics;
  const Distortion& d = cam.distortion;
  std::ostringstream o;
  o.precision(17);
  o << "image_width: " << k.width << "\nimage_height: " << k.height << "\ncamera_name: " << camera_name
    << "\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: [" << k.fx << ", 0, " << k.cx << ", 0, " << k.fy << ", " << k.cy
    << ", 0, 0, 1]\ndistortion_model: plumb_bob\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [" << d.k1
    << ", " << d.k2 << ", " << d.p1 << ", " << d.p2 << ", " << d.k3
    << "]\nrectification_matrix:\n  rows: 3\n  cols: 3\n  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n"
    << "projection_matrix:\n  rows: 3\n  cols: 4\n  data: [" << k.fx << ", 0, " << k.cx << ", 0, 0, " << k.fy << ", "
    << k.cy << ", 0, 0, 0, 1, 0]\n";
  return o.str();
}

}  // namespace enclose::perception
