#include "enclose/io/calibration.hpp"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>

namespace enclose::io {
namespace {

using perception::DistortionModel;
using perception::Intrinsics;

const char* kRos = R"(image_width: 640
image_height: 480
camera_name: head_camera
camera_matrix:
  rows: 3
  cols: 3
  data: [321.5, 0, 318.25, 0, 320.75, 241.5, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.28, 0.09, 0.001, -0.0005, -0.012]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [321.5, 0, 318.25, 0, 0, 320.75, 241.5, 0, 0, 0, 1, 0]
)";

// What OpenCV's calibration sample writes, produced by OpenCV itself.
std::string opencv_file(bool with_distortion) {
  cv::FileStorage fs("calib.yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  fs << "image_width" << 800 << "image_height" << 600;
  fs << "camera_matrix" << cv::Mat(cv::Matx33d(500.5, 0, 401.0, 0, 499.5, 298.0, 0, 0, 1));
  if (with_distortion) fs << "distortion_coefficients" << cv::Mat(cv::Matx<double, 5, 1>(0.1, -0.02, 0.0, 0.001, 0.0));
  return fs.releaseAndGetString();
}

TEST(Calibration, RosCameraInfoWithDistortion) {
  const CameraModel c = parse_calibration(kRos, "head.yaml");
  EXPECT_EQ(c.intrinsics.width, 640);
  EXPECT_EQ(c.intrinsics.height, 480);
  EXPECT_DOUBLE_EQ(c.intrinsics.fx, 321.5);
  EXPECT_DOUBLE_EQ(c.intrinsics.fy, 320.75);
  EXPECT_DOUBLE_EQ(c.intrinsics.cx, 318.25);
  EXPECT_DOUBLE_EQ(c.intrinsics.cy, 241.5);
  EXPECT_DOUBLE_EQ(c.distortion.k1, -0.28);
  EXPECT_DOUBLE_EQ(c.distortion.k3, -0.012);
}

TEST(Calibration, RosCameraInfoWithoutDistortionAndRoundTrip) {
  CameraModel cam;
  cam.intrinsics = Intrinsics::from_horizontal_fov(640, 480, M_PI / 2);
  const CameraModel back = parse_calibration(ros_camera_info_yaml(cam, "sim"), "sim.yaml");
  EXPECT_DOUBLE_EQ(back.intrinsics.fx, cam.intrinsics.fx);
  EXPECT_DOUBLE_EQ(back.intrinsics.cx, cam.intrinsics.cx);
  EXPECT_FALSE(back.distortion.any());
}

TEST(Calibration, OpenCvFileStorageWithAndWithoutDistortion) {
  const CameraModel a = parse_calibration(opencv_file(true), "cv.yaml");
  EXPECT_EQ(a.intrinsics.width, 800);
  EXPECT_DOUBLE_EQ(a.intrinsics.fx, 500.5);
  EXPECT_DOUBLE_EQ(a.intrinsics.cy, 298.0);
  EXPECT_DOUBLE_EQ(a.distortion.k1, 0.1);
  EXPECT_DOUBLE_EQ(a.distortion.p2, 0.001);
  const CameraModel b = parse_calibration(opencv_file(false), "cv.yaml");
  EXPECT_FALSE(b.distortion.any());
}

struct Bad {
  const char* name;
  std::string text;
  std::vector<std::string> expect;
};

std::string ros_with(const std::string& from, const std::string& to) {
  std::string t = kRos;
  t.replace(t.find(from), from.size(), to);
  return t;
}

class BadCalibration : public ::testing::TestWithParam<Bad> {};

TEST_P(BadCalibration, OneLineErrorNamingFieldAndRule) {
  const Bad& b = GetParam();
  try {
    parse_calibration(b.text, "bad.yaml");
    FAIL() << "accepted";
  } catch (const CalibrationError& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.find('\n'), std::string::npos) << m;
    EXPECT_EQ(m.rfind("bad.yaml: ", 0), 0u) << m;
    for (const std::string& s : b.expect) EXPECT_NE(m.find(s), std::string::npos) << "'" << s << "' not in " << m;
  }
}

INSTANTIATE_TEST_SUITE_P(
    Rules, BadCalibration,
    ::testing::Values(
        Bad{"Empty", "  \n", {"empty"}}, Bad{"NotYaml", "image_width: [640\n", {"not valid YAML"}},
        Bad{"MissingWidth", ros_with("image_width: 640\n", ""), {"image_width", "missing"}},
        Bad{"ZeroHeight", ros_with("image_height: 480", "image_height: 0"), {"image_height", "1..8192"}},
        Bad{"HugeSides", ros_with("image_width: 640", "image_width: 100000"), {"image_width", "100000", "1..8192"}},
        Bad{"HugeMatrix",
            ros_with("rows: 3\n  cols: 3\n  data: [321.5", "rows: 100000\n  cols: 100000\n  data: [321.5"),
            {"camera_matrix.rows", "1..16"}},
        Bad{"DuplicateKey", std::string(kRos) + "image_width: 320\n", {"image_width", "given twice"}},
        Bad{"NotUtf8", ros_with("head_camera", "head\xff\xfe"), {"line 3", "not UTF-8"}},
        Bad{"FisheyeCount", ros_with("plumb_bob", "equidistant"), {"distortion_model", "'equidistant'", "takes 4"}},
        Bad{"CountMismatch",
            ros_with("data: [321.5, 0, 318.25, 0, 320.75, 241.5, 0, 0, 1]", "data: [321.5, 0, 318.25]"),
            {"camera_matrix.data", "rows x cols = 9"}},
        Bad{"NegativeFocal",
            ros_with("data: [321.5, 0, 318.25", "data: [-321.5, 0, 318.25"),
            {"camera_matrix.data", "fx and fy"}},
        Bad{"Skew", ros_with("data: [321.5, 0, 318.25", "data: [321.5, 2, 318.25"), {"no skew"}},
        Bad{"PrincipalPointOutside", ros_with("318.25, 0, 320.75", "918.25, 0, 320.75"), {"principal point"}},
        Bad{"RationalCount", ros_with("plumb_bob", "rational_polynomial"), {"distortion_model", "takes 8"}},
        Bad{"OtherModel", ros_with("plumb_bob", "kannala"), {"distortion_model", "'kannala'", "equidistant"}},
        Bad{"WrongDistortionCount",
            ros_with("cols: 5\n  data: [-0.28, 0.09, 0.001, -0.0005, -0.012]", "cols: 3\n  data: [-0.28, 0.09, 0.001]"),
            {"distortion_coefficients.data", "5 coefficients"}},
        Bad{"XmlNotStorage", "<?xml version=\"1.0\"?>\n<calib><a>1</a></calib>\n", {"line", "<opencv_storage>"}},
        Bad{"XmlUnclosed", "<?xml version=\"1.0\"?>\n<opencv_storage>\n<image_width>640", {"does not end"}},
        Bad{"JsonNoMatrix", "{\"image_width\": 640, \"image_height\": 480}", {"camera_matrix", "missing"}},
        Bad{"OpenCvFisheye",
            "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ndistortion_model: fisheye\ncamera_matrix: "
            "!!opencv-matrix\n"
            "  rows: 3\n  cols: 3\n  dt: d\n  data: [320, 0, 319.5, 0, 320, 239.5, 0, 0, 1]\n",
            {"distortion_model", "'fisheye'"}},
        Bad{"OpenCvHugeMatrix",
            "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n"
            "  rows: 100000\n  cols: 100000\n  dt: d\n  data: [320, 0, 319.5]\n",
            {"camera_matrix", "100000x100000", "1..16"}},
        Bad{"OpenCvMissingMatrix",
            "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n",
            {"camera_matrix", "missing"}}),
    [](const ::testing::TestParamInfo<Bad>& param_info) { return std::string(param_info.param.name); });

// OpenCV FileStorage in each of its formats and with the key spellings its own tools
// write, read by name; XML by this project's strict reader (OpenCV 4.6's XML parser
// crashes on malformed text: tests/fuzz/regressions/calibration).
TEST(Calibration, OpenCvXmlJsonAndYamlInEverySpelling) {
  const cv::Matx33d K(500.5, 0, 401.0, 0, 499.5, 298.0, 0, 0, 1);
  const cv::Mat D = (cv::Mat_<double>(1, 8) << -0.2, 0.05, 0.001, -0.002, 0.01, 0.1, -0.01, 0.002);
  for (int format : {cv::FileStorage::FORMAT_XML, cv::FileStorage::FORMAT_JSON, cv::FileStorage::FORMAT_YAML}) {
    for (int spelling = 0; spelling < 3; ++spelling) {
      cv::FileStorage fs("calib", cv::FileStorage::WRITE | cv::FileStorage::MEMORY | format);
      if (spelling == 1) {
        fs << "cameraResolution" << std::vector<int>{800, 600} << "cameraMatrix" << cv::Mat(K) << "dist_coeffs" << D;
      } else {
        fs << "image_width" << 800 << "image_height" << 600 << "camera_matrix" << cv::Mat(K)
           << (spelling == 0 ? "distortion_coefficients" : "distCoeffs") << D;
      }
      const std::string text = fs.releaseAndGetString();
      const CameraModel m = parse_calibration(text, "calib");
      EXPECT_EQ(m.intrinsics.width, 800) << text;
      EXPECT_EQ(m.intrinsics.height, 600);
      EXPECT_DOUBLE_EQ(m.intrinsics.fx, 500.5);
      EXPECT_DOUBLE_EQ(m.intrinsics.cy, 298.0);
      EXPECT_EQ(m.distortion.model, DistortionModel::rational_polynomial);  // 8 coefficients, k4..k6 set
      EXPECT_DOUBLE_EQ(m.distortion.k5, -0.01);
    }
  }
}

// ROS camera_info in both spellings and every model camera_calibration writes.
TEST(Calibration, RosModelsAndTheMessageSpelling) {
  const std::string ros1 =
      "image_width: 640\nimage_height: 480\ncamera_name: c\ncamera_matrix:\n  rows: 3\n  cols: 3\n"
      "  data: [320, 0, 319.5, 0, 321, 239.5, 0, 0, 1]\ndistortion_model: equidistant\n"
      "distortion_coefficients:\n  rows: 1\n  cols: 4\n  data: [0.1, -0.02, 0.003, -0.0004]\n";
  const CameraModel f = parse_calibration(ros1, "fisheye.yaml");
  EXPECT_EQ(f.distortion.model, DistortionModel::equidistant);
  EXPECT_DOUBLE_EQ(f.distortion.k4, -0.0004);
  const std::string ros2 =
      "height: 480\nwidth: 640\ndistortion_model: rational_polynomial\n"
      "d: [-0.2, 0.05, 0.001, -0.002, 0.01, 0.1, -0.01, 0.002]\nk: [320, 0, 319.5, 0, 321, 239.5, 0, 0, 1]\n"
      "r: [1, 0, 0, 0, 1, 0, 0, 0, 1]\np: [320, 0, 319.5, 0, 0, 321, 239.5, 0, 0, 0, 1, 0]\n";
  const CameraModel r = parse_calibration(ros2, "info.yaml");
  EXPECT_EQ(r.distortion.model, DistortionModel::rational_polynomial);
  EXPECT_DOUBLE_EQ(r.intrinsics.fy, 321);
  EXPECT_DOUBLE_EQ(r.distortion.k6, 0.002);
}

TEST(Calibration, MissingFile) { EXPECT_THROW(load_calibration("/nonexistent/calib.yaml"), CalibrationError); }

}  // namespace
}  // namespace enclose::io
