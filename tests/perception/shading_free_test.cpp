// The shading-free plane on synthetic colour images with exactly known silhouettes: a
// target side whose brightness varies (a limb, a shadow across it) against a background
// of another colour, each pixel its exact area mix in linear light, then encoded.
#include <gtest/gtest.h>

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "enclose/perception/shading_free.hpp"

using namespace enclose::perception;

namespace {

/// A linear value (0..255) as the 8-bit code of `transfer`.
uint8_t encode(double linear, Transfer transfer) {
  double x = std::clamp(linear / 255.0, 0.0, 1.0);
  if (transfer == Transfer::srgb) x = x <= 0.0031308 ? 12.92 * x : 1.055 * std::pow(x, 1 / 2.4) - 0.055;
  return static_cast<uint8_t>(std::lround(255.0 * x));
}

/// The scene: the target on the left of the silhouette u = edge + slope (v - 60), the
/// background (neutral grey `ground`) on its right. The target's colour is `albedo`
/// (linear BGR, 0..1) times an irradiance that falls from `lit` towards the silhouette
/// (a limb's darkening) and is `shadow` over the last `band` px inside it. Each pixel
/// holds its 16 x 16 sub-samples' mean in linear light.
struct ShadowedSide {
  double edge = 140.3, slope = 0.02;
  Eigen::Vector3d albedo{0.26, 0.59, 1.0};
  double lit = 200, shadow = 60, ground = 51, band = 2.0;
};

Eigen::Vector3d scene_colour(const ShadowedSide& s, double u, double v) {
  const double silhouette = s.edge + s.slope * (v - 60);
  if (u >= silhouette) return Eigen::Vector3d::Constant(s.ground);
  const double inside = silhouette - u;
  const double irradiance = inside < s.band ? s.shadow : s.lit * std::min(1.0, 0.55 + 0.45 * std::sqrt(inside / 30));
  return irradiance * s.albedo;
}

cv::Mat render(const ShadowedSide& s, Transfer transfer) {
  cv::Mat img(120, 200, CV_8UC3);
  constexpr int kSub = 16;
  for (int v = 0; v < img.rows; ++v)
    for (int u = 0; u < img.cols; ++u) {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (int i = 0; i < kSub; ++i)
        for (int j = 0; j < kSub; ++j) sum += scene_colour(s, u - 0.5 + (i + 0.5) / kSub, v - 0.5 + (j + 0.5) / kSub);
      sum /= kSub * kSub;
      for (int k = 0; k < 3; ++k) img.at<cv::Vec3b>(v, u)[k] = encode(sum[k], transfer);
    }
  return img;
}

/// Target samples on the lit side, well inside; background samples beyond the edge.
std::vector<cv::Point> grid(int u0, int u1, int v0, int v1) {
  std::vector<cv::Point> px;
  for (int v = v0; v < v1; v += 7)
    for (int u = u0; u < u1; u += 5) px.emplace_back(u, v);
  return px;
}

EdgeSearch right_edge_search(double u0) {
  EdgeSearch s;
  s.side = EdgeSide::right;  // the target on the left
  s.u0 = u0;
  s.slope = 0.02;
  s.v_ref = 60;
  s.v_begin = 8;
  s.v_end = 112;
  return s;
}

}  // namespace

TEST(ShadingFree, TheSilhouetteBehindAShadowAsDarkAsTheGroundIsLocatedWhereGreyFindsTheShadowsEnd) {
  ShadowedSide scene;
  // The band's grey (BT.601 weights, as the grey conversion) equals the ground's.
  scene.shadow = scene.ground / (0.114 * scene.albedo[0] + 0.587 * scene.albedo[1] + 0.299 * scene.albedo[2]);
  CameraModel cam;
  cam.intrinsics = Intrinsics::from_horizontal_fov(200, 120, 1.2);
  for (Transfer transfer : {Transfer::linear, Transfer::srgb}) {
    const cv::Mat bgr = render(scene, transfer);
    EdgeOptions o;
    o.transfer = transfer;
    const EdgeSearch search = right_edge_search(scene.edge - 1.0);

    // Grey: the band and the ground are one level, so the only edge is the shadow's end.
    cv::Mat gray;
    cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
    const EdgeLine grey_line = find_edge(gray, cam, search, o);
    ASSERT_TRUE(grey_line.found) << to_string(transfer);
    EXPECT_NEAR(grey_line.u_at(60), scene.edge - scene.band, 0.15) << to_string(transfer);

    const auto direction =
        shading_free_direction(bgr, transfer, grid(20, 120, 5, 115), grid(150, 195, 5, 115), o.min_contrast);
    ASSERT_TRUE(direction) << to_string(transfer);
    EXPECT_NEAR(direction->target_bgr.dot(scene.albedo.normalized()), 1.0, 1e-4) << to_string(transfer);
    EXPECT_NEAR(direction->weights.dot(direction->target_bgr), 0.0, 1e-12);
    const cv::Mat plane = shading_free_plane(bgr, transfer, direction->weights, {cv::Rect(0, 0, 200, 120)});
    const EdgeLine line = find_edge(plane, cam, search, o);
    ASSERT_TRUE(line.found) << to_string(transfer);
    EXPECT_NEAR(line.u_at(60), scene.edge, 0.02) << to_string(transfer);
    EXPECT_NEAR(line.slope, scene.slope, 0.002) << to_string(transfer);
    EXPECT_GT(line.inliers, 90) << to_string(transfer);
  }
}

TEST(ShadingFree, TheTargetsSideReadsZeroAtEveryBrightnessAndTheBackgroundItsColourContrast) {
  const ShadowedSide scene;
  const cv::Mat bgr = render(scene, Transfer::linear);
  const auto d = shading_free_direction(bgr, Transfer::linear, grid(20, 120, 5, 115), grid(150, 195, 5, 115), 12.0);
  ASSERT_TRUE(d);
  // The limb's darkening and the shadow leave no trace beyond the 8-bit rounding.
  for (int u = 10; u < 139; ++u)
    EXPECT_LT(std::abs(shading_free_value(bgr, Transfer::linear, d->weights, {u, 60})), 1.0) << "u " << u;
  const double ground = d->weights.dot(Eigen::Vector3d::Constant(scene.ground));
  EXPECT_NEAR(d->background, ground, 0.5);
  EXPECT_GT(d->background, 12.0);
  // Only the regions asked for are computed; the rest reads 0.
  const cv::Mat plane = shading_free_plane(bgr, Transfer::linear, d->weights, {cv::Rect(150, 0, 500, 10)});
  EXPECT_NEAR(plane.at<float>(5, 180), ground, 0.5);
  EXPECT_EQ(plane.at<float>(50, 180), 0.0f);
}

TEST(ShadingFree, AGreyTargetOnGreyGroundHasNoPlane) {
  ShadowedSide scene;
  scene.albedo = Eigen::Vector3d::Constant(0.8);  // brighter than the ground, the same hue
  const cv::Mat bgr = render(scene, Transfer::linear);
  EXPECT_FALSE(shading_free_direction(bgr, Transfer::linear, grid(20, 120, 5, 115), grid(150, 195, 5, 115), 12.0));
  // Nor without samples: too few of the target, none of the background.
  scene.albedo = {0.26, 0.59, 1.0};
  const cv::Mat coloured = render(scene, Transfer::linear);
  EXPECT_FALSE(shading_free_direction(coloured, Transfer::linear, grid(20, 30, 5, 20), grid(150, 195, 5, 115), 12.0));
  EXPECT_FALSE(shading_free_direction(coloured, Transfer::linear, grid(20, 120, 5, 115), {}, 12.0));
}
