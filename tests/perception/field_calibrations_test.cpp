// Calibration files as the field's tools write them: ROS camera_calibration's .ini (read
// here and by ROS's own reader, camera_calibration_parsers, and compared), ROS 1's early
// camera_model key, Kalibr camchains, camodocal / VINS-Fusion YAML; and the models enclose's
// camera cannot represent, refused by name.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "enclose/io/calibration.hpp"

namespace fs = std::filesystem;
using namespace enclose;
using perception::DistortionModel;

namespace {

// camera_calibration_parsers' writeCalibrationIni layout (parse_ini.cpp).
const char* kIni5 = R"(# Camera intrinsics

[image]

width
752

height
480

[narrow_stereo]

camera matrix
461.629 0.00000 362.680
0.00000 460.152 246.049
0.00000 0.00000 1.00000

distortion
-0.27695 0.06712 0.00087 0.00011 0.00000

rectification
1.00000 0.00000 0.00000
0.00000 1.00000 0.00000
0.00000 0.00000 1.00000

projection
461.629 0.00000 362.680 0.00000
0.00000 460.152 246.049 0.00000
0.00000 0.00000 1.00000 0.00000
)";

std::string ini8() {
  std::string s = kIni5;
  s.replace(s.find("-0.27695 0.06712 0.00087 0.00011 0.00000"), 40,
            "-0.27695 0.06712 0.00087 0.00011 0.00021 0.00310 -0.00020 0.00004");
  return s;
}

// ROS 1's early spelling: the lens model under camera_model (the ROS writer's file, the
// key renamed).
std::string ros_old_key() {
  perception::CameraModel c;
  c.intrinsics = {640, 480, 410.5, 411.25, 320.25, 238.5};
  c.distortion = perception::make_distortion("plumb_bob", {-0.3, 0.1, 0.0012, -0.0004, -0.02});
  std::string yaml = io::ros_camera_info_yaml(c, "old_camera");
  yaml.replace(yaml.find("distortion_model:"), 17, "camera_model:");
  return yaml;
}

std::string write_temp(const std::string& text, const std::string& ext) {
  const fs::path p = fs::temp_directory_path() / ("enclose_field_" + std::to_string(::getpid()) + "_" +
                                                  std::to_string(std::hash<std::string>{}(text)) + ext);
  std::ofstream(p) << text;
  return p.string();
}

/// What ROS's reader (camera_calibration_parsers, Debian's python3 binding of the C++
/// library) reads from `path`: K (9), D, then width and height, as one line of numbers.
std::vector<double> read_by_ros(const std::string& path) {
  const std::string cmd = "/usr/bin/python3 -c \"import camera_calibration_parsers as c; n, i = c.readCalibration('" +
                          path + "'); print('values', ' '.join(repr(float(v)) for v in list(i.K) + list(i.D) + " +
                          "[i.width, i.height]))\" 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf{};
  while (p && std::fgets(buf.data(), buf.size(), p)) out += buf.data();
  const int status = p ? ::pclose(p) : -1;
  EXPECT_EQ(status, 0) << "camera_calibration_parsers (tools/setup.sh installs python3-camera-calibration-parsers): "
                       << out;
  // The library logs its warnings on the same stream: the numbers are on the line it prints.
  const std::size_t at = out.find("values ");
  std::vector<double> v;
  if (at == std::string::npos) return v;
  std::istringstream in(out.substr(at + 7));
  for (double x; in >> x;) v.push_back(x);
  return v;
}

void expect_as_ros_reads(const std::string& text, const std::string& ext) {
  const std::string path = write_temp(text, ext);
  const perception::CameraModel ours = io::load_calibration(path);
  const std::vector<double> ros = read_by_ros(path);
  const std::vector<double> d = ours.distortion.coefficients();
  ASSERT_EQ(ros.size(), 9 + d.size() + 2) << "the ROS reader's distortion has another length";
  const perception::Intrinsics& k = ours.intrinsics;
  const double K[9] = {k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1};
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(ros[i], K[i], 1e-9) << "K[" << i << "]";
  for (std::size_t i = 0; i < d.size(); ++i) EXPECT_NEAR(ros[9 + i], d[i], 1e-9) << "D[" << i << "]";
  EXPECT_EQ(ros[9 + d.size()], k.width);
  EXPECT_EQ(ros[10 + d.size()], k.height);
  fs::remove(path);
}

const char* kKalibr = R"(cam0:
  cam_overlaps: [1]
  camera_model: pinhole
  distortion_coeffs: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]
  distortion_model: radtan
  intrinsics: [458.654, 457.296, 367.215, 248.375]
  resolution: [752, 480]
  rostopic: /cam0/image_raw
cam1:
  T_cn_cnm1:
  - [0.9999972, -0.0023062, -0.0001903, -0.1100741]
  - [0.0023018, 0.9998378, -0.0179593, 0.0003994]
  - [0.0002317, 0.0179588, 0.9998387, -0.0008539]
  - [0.0, 0.0, 0.0, 1.0]
  camera_model: pinhole
  distortion_coeffs: [-0.0048, 0.0179, -0.0197, 0.0099]
  distortion_model: equidistant
  intrinsics: [457.587, 456.134, 379.999, 255.238]
  resolution: [752, 480]
  rostopic: /cam1/image_raw
cam2:
  camera_model: omni
  distortion_coeffs: [-0.02, 0.01, 0.0, 0.0]
  distortion_model: radtan
  intrinsics: [1.5, 700.0, 699.0, 376.0, 240.0]
  resolution: [752, 480]
)";

const char* kCamodocalPinhole = R"(%YAML:1.0
---
model_type: PINHOLE
camera_name: camera
image_width: 752
image_height: 480
distortion_parameters:
   k1: -2.917e-01
   k2: 8.228e-02
   p1: 5.333e-05
   p2: -1.578e-04
projection_parameters:
   fx: 4.616e+02
   fy: 4.603e+02
   cx: 3.630e+02
   cy: 2.481e+02
)";

std::string refusal(const std::string& text, const std::string& camera = "") {
  try {
    io::parse_calibration(text, "calib.yaml", camera);
  } catch (const io::CalibrationError& e) { return e.what(); }
  return "(accepted)";
}

}  // namespace

TEST(FieldCalibrations, RosIniIsReadAsRossOwnReaderReadsIt) {
  expect_as_ros_reads(kIni5, ".ini");
  expect_as_ros_reads(ini8(), ".ini");
  const perception::CameraModel five = io::parse_calibration(kIni5, "a.ini");
  EXPECT_EQ(five.distortion.model, DistortionModel::plumb_bob);
  const perception::CameraModel eight = io::parse_calibration(ini8(), "b.ini");
  EXPECT_EQ(eight.distortion.model, DistortionModel::rational_polynomial);
  EXPECT_EQ(eight.intrinsics.width, 752);
}

TEST(FieldCalibrations, RosOnesEarlyCameraModelKeyIsTheLensModel) {
  expect_as_ros_reads(ros_old_key(), ".yaml");
  EXPECT_EQ(io::parse_calibration(ros_old_key(), "old.yaml").distortion.model, DistortionModel::plumb_bob);
}

TEST(FieldCalibrations, KalibrCamchainCam0ByDefaultOthersByName) {
  const perception::CameraModel cam0 = io::parse_calibration(kKalibr, "camchain.yaml");
  EXPECT_EQ(cam0.intrinsics.width, 752);
  EXPECT_DOUBLE_EQ(cam0.intrinsics.fx, 458.654);
  EXPECT_DOUBLE_EQ(cam0.intrinsics.fy, 457.296);
  EXPECT_DOUBLE_EQ(cam0.intrinsics.cx, 367.215);
  EXPECT_DOUBLE_EQ(cam0.intrinsics.cy, 248.375);
  EXPECT_EQ(cam0.distortion.model, DistortionModel::plumb_bob);
  const std::vector<double> d0 = cam0.distortion.coefficients();
  ASSERT_EQ(d0.size(), 5u);
  EXPECT_DOUBLE_EQ(d0[0], -0.28340811);
  EXPECT_DOUBLE_EQ(d0[3], 1.76187114e-05);
  EXPECT_EQ(d0[4], 0.0);
  const perception::CameraModel cam1 = io::parse_calibration(kKalibr, "camchain.yaml", "cam1");
  EXPECT_EQ(cam1.distortion.model, DistortionModel::equidistant);
  EXPECT_DOUBLE_EQ(cam1.intrinsics.cx, 379.999);
  EXPECT_EQ(refusal(kKalibr, "cam2"),
            "calib.yaml: cam2.camera_model = 'omni': the unified omnidirectional (Mei) model: not a model enclose's "
            "camera represents (pinhole with plumb_bob, rational_polynomial or equidistant distortion)");
  EXPECT_EQ(refusal(kKalibr, "cam7"), "calib.yaml: camera = 'cam7': the camchain holds cam0, cam1, cam2");
  EXPECT_EQ(refusal(kIni5, "cam1"), "calib.yaml: camera = 'cam1': only a Kalibr camchain names its cameras");
}

TEST(FieldCalibrations, CamodocalPinholeIsReadAndMeiRefusedByName) {
  const perception::CameraModel c = io::parse_calibration(kCamodocalPinhole, "vins.yaml");
  EXPECT_EQ(c.intrinsics.width, 752);
  EXPECT_DOUBLE_EQ(c.intrinsics.fx, 461.6);
  EXPECT_DOUBLE_EQ(c.intrinsics.cy, 248.1);
  EXPECT_EQ(c.distortion.model, DistortionModel::plumb_bob);
  EXPECT_DOUBLE_EQ(c.distortion.coefficients()[1], 8.228e-02);
  std::string mei = kCamodocalPinhole;
  mei.replace(mei.find("PINHOLE"), 7, "MEI");
  EXPECT_EQ(refusal(mei),
            "calib.yaml: model_type = 'MEI': the unified omnidirectional (Mei) model: not a model enclose's camera "
            "represents (pinhole with plumb_bob, rational_polynomial or equidistant distortion)");
}

namespace {

/// ROS's own undistortion (Debian's python3-image-geometry: PinholeCameraModel.rectifyPoint,
/// cv2.undistortPoints with K, D, R and P of the CameraInfo) of a grid of raw pixels:
/// (u, v, rectified u, rectified v) per point.
std::vector<std::array<double, 4>> rectified_by_ros(const perception::CameraModel& c) {
  const perception::Intrinsics& k = c.intrinsics;
  std::ostringstream d, K;
  d.precision(17), K.precision(17);
  for (double v : c.distortion.coefficients()) d << (d.tellp() > 0 ? "," : "") << v;
  K << "[" << k.fx << ",0," << k.cx << ",0," << k.fy << "," << k.cy << ",0,0,1]";
  const std::string script =
      "import image_geometry\nfrom sensor_msgs.msg import CameraInfo\nm = image_geometry.PinholeCameraModel()\n"
      "ci = CameraInfo()\nci.width, ci.height = " +
      std::to_string(k.width) + ", " + std::to_string(k.height) + "\nci.distortion_model = '" +
      perception::to_string(c.distortion.model) + "'\nci.D = [" + d.str() + "]\nci.K = " + K.str() +
      "\nci.R = [1, 0, 0, 0, 1, 0, 0, 0, 1]\nk = ci.K\nci.P = [k[0], 0, k[2], 0, 0, k[4], k[5], 0, 0, 0, 1, 0]\n"
      "m.fromCameraInfo(ci)\nfor v in range(0, ci.height + 1, 24):\n  for u in range(0, ci.width + 1, 32):\n"
      "    r = m.rectifyPoint((u, v))\n    print(u, v, repr(float(r[0])), repr(float(r[1])))\n";
  const std::string path = write_temp(script, ".py");
  FILE* p = ::popen(("/usr/bin/python3 '" + path + "' 2>&1").c_str(), "r");
  std::vector<std::array<double, 4>> out;
  std::array<double, 4> row{};
  while (p && std::fscanf(p, "%lf %lf %lf %lf", &row[0], &row[1], &row[2], &row[3]) == 4) out.push_back(row);
  EXPECT_EQ(p ? ::pclose(p) : -1, 0) << "image_geometry (tools/setup.sh installs python3-image-geometry)";
  fs::remove(path);
  return out;
}

}  // namespace

// Undistortion as ROS's image_geometry computes it, for plumb_bob and rational_polynomial
// (the ini files' lenses). OpenCV's undistortPoints, under rectifyPoint, stops after its
// default 5 fixed-point iterations; enclose's Newton inverse converges (the distortion of
// its answer gives the raw pixel back to 1e-9 px). So the two agree to what OpenCV's
// iterations left: its answer re-distorted misses the raw pixel by a residual r, and the
// answers differ by r through the inverse lens (measured: at most 2.08 r for plumb_bob,
// 2.09 r for rational_polynomial; OpenCV's largest r 0.45 and 0.47 px, at the corners);
// and to 1e-9 px where r vanishes.
TEST(FieldCalibrations, UndistortionAgreesWithRossImageGeometry) {
  for (const std::string& text : {std::string(kIni5), ini8()}) {
    const std::string path = write_temp(text, ".ini");
    const perception::CameraModel camera = io::load_calibration(path);
    fs::remove(path);
    SCOPED_TRACE(perception::to_string(camera.distortion.model));
    const std::vector<std::array<double, 4>> ros = rectified_by_ros(camera);
    ASSERT_EQ(ros.size(), 21u * 24u);
    double worst_ratio = 0, worst_residual = 0, worst_difference = 0;
    for (const auto& [u, v, ru, rv] : ros) {
      const Eigen::Vector2d raw(u, v), theirs(ru, rv);
      const Eigen::Vector2d ours = camera.undistorted_pixel(raw);
      EXPECT_NEAR((camera.distorted_pixel(ours) - raw).norm(), 0.0, 1e-9) << u << "," << v;
      const double residual = (camera.distorted_pixel(theirs) - raw).norm(), difference = (ours - theirs).norm();
      EXPECT_LE(difference, 1e-9 + 4 * residual) << u << "," << v << ": residual " << residual;
      worst_ratio = std::max(worst_ratio, difference / (residual + 1e-12));
      worst_residual = std::max(worst_residual, residual);
      worst_difference = std::max(worst_difference, difference);
    }
    std::printf("%s: largest difference %.3g px, OpenCV's largest residual %.3g px, ratio %.3g\n",
                perception::to_string(camera.distortion.model), worst_difference, worst_residual, worst_ratio);
  }
}
