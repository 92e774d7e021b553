// The shared camera model against OpenCV's own projection: the renderer and
// perception both rely on it landing where cv::projectPoints does.
#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>
#include <random>

#include "enclose/perception/camera.hpp"

namespace enclose::perception {
namespace {

cv::Point2d opencv_project(const CameraModel& cam, const Eigen::Vector3d& p_C) {
  const cv::Matx33d K(cam.intrinsics.fx, 0, cam.intrinsics.cx, 0, cam.intrinsics.fy, cam.intrinsics.cy, 0, 0, 1);
  const Distortion& d = cam.distortion;
  const std::vector<double> D{d.k1, d.k2, d.p1, d.p2, d.k3};
  std::vector<cv::Point3d> obj{{p_C.x(), p_C.y(), p_C.z()}};
  std::vector<cv::Point2d> img;
  cv::projectPoints(obj, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, D, img);
  return img[0];
}

class CameraTest : public ::testing::TestWithParam<Distortion> {};

TEST_P(CameraTest, ProjectionMatchesOpenCvAndBackProjectionInvertsIt) {
  CameraModel cam;
  cam.intrinsics = Intrinsics{640, 480, 321.7, 318.2, 322.4, 236.9};
  cam.distortion = GetParam();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < 2000; ++k) {
    const Eigen::Vector3d p(0.9 * u(rng), 0.7 * u(rng), 1.0 + 4 * std::abs(u(rng)));
    const Eigen::Vector2d px = cam.project(p);
    const cv::Point2d ref = opencv_project(cam, p);
    ASSERT_NEAR(px.x(), ref.x, 0.01);
    ASSERT_NEAR(px.y(), ref.y, 0.01);
    const Eigen::Vector3d ray = cam.back_project(px);
    ASSERT_NEAR((ray - p.normalized()).norm(), 0.0, 1e-9);
  }
}

INSTANTIATE_TEST_SUITE_P(Distortions, CameraTest,
                         ::testing::Values(Distortion{}, Distortion{-0.28, 0.09, 0.001, -0.0005, -0.012},
                                           Distortion{0.12, -0.05, 0.0, 0.0, 0.0}));

TEST(CameraPose, OpticalAxesFollowPanAndTilt) {
  const Eigen::Isometry3d T = camera_to_world({1.0, 2.0}, 0.3, M_PI / 2, 0.1);
  // Optical z (forward) points north, tilted 0.1 rad down; optical y (down) has -z.
  EXPECT_NEAR((T.linear().col(2) - Eigen::Vector3d(0, std::cos(0.1), -std::sin(0.1))).norm(), 0, 1e-12);
  EXPECT_LT(T.linear().col(1).z(), 0.0);
  EXPECT_NEAR(T.linear().determinant(), 1.0, 1e-12);
  EXPECT_NEAR((T.translation() - Eigen::Vector3d(1, 2, 0.3)).norm(), 0, 1e-12);
  const Intrinsics k = Intrinsics::from_horizontal_fov(640, 480, M_PI / 2);
  EXPECT_NEAR(k.horizontal_fov(), M_PI / 2, 1e-12);
  EXPECT_DOUBLE_EQ(k.fx, 320.0);
}

}  // namespace
}  // namespace enclose::perception

namespace {

using namespace enclose::perception;

// Every lens model against OpenCV's own projection (cv::projectPoints with 5 or 8
// coefficients, cv::fisheye::projectPoints), and back-projection as its exact inverse.
TEST(CameraModels, MatchOpenCvAndInvert) {
  CameraModel cam;
  cam.intrinsics = {640, 480, 330, 331, 321.3, 238.2};
  std::vector<cv::Point3d> points;
  for (double x = -1.0; x <= 1.0; x += 0.25)
    for (double y = -0.7; y <= 0.7; y += 0.35) points.emplace_back(x, y, 1.0 + 0.3 * x * x);
  const cv::Matx33d K(330, 0, 321.3, 0, 331, 238.2, 0, 0, 1);
  for (int which = 0; which < 3; ++which) {
    std::vector<cv::Point2d> expected;
    if (which == 0) {
      cam.distortion = make_distortion("plumb_bob", {-0.12, 0.02, 0.0012, -0.0008, 0.003});
      cv::projectPoints(points, cv::Vec3d(), cv::Vec3d(), K, cam.distortion.coefficients(), expected);
    } else if (which == 1) {
      cam.distortion = make_distortion("rational_polynomial", {-0.3, 0.09, 0.001, -0.002, 0.01, 0.05, 0.02, 0.004});
      cv::projectPoints(points, cv::Vec3d(), cv::Vec3d(), K, cam.distortion.coefficients(), expected);
    } else {
      cam.distortion = make_distortion("equidistant", {0.05, -0.01, 0.002, -0.0003});
      cv::fisheye::projectPoints(points, expected, cv::Vec3d(), cv::Vec3d(), K, cam.distortion.coefficients());
    }
    for (std::size_t i = 0; i < points.size(); ++i) {
      const Eigen::Vector3d p(points[i].x, points[i].y, points[i].z);
      const Eigen::Vector2d px = cam.project(p);
      EXPECT_NEAR(px.x(), expected[i].x, 0.01) << to_string(cam.distortion.model) << " point " << i;
      EXPECT_NEAR(px.y(), expected[i].y, 0.01) << to_string(cam.distortion.model) << " point " << i;
      EXPECT_LT((cam.back_project(px) - p.normalized()).norm(), 1e-9) << to_string(cam.distortion.model);
      // Where a pinhole puts the ray, and back: the edge lines are fitted there.
      const Eigen::Vector2d pinhole(330 * p.x() / p.z() + 321.3, 331 * p.y() / p.z() + 238.2);
      EXPECT_LT((cam.distorted_pixel(pinhole) - px).norm(), 1e-9) << to_string(cam.distortion.model);
      EXPECT_LT((cam.undistorted_pixel(px) - pinhole).norm(), 1e-7) << to_string(cam.distortion.model);
    }
  }
}

}  // namespace
