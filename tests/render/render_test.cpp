// Renderer tests: projection, exact silhouettes, distortion, determinism, backends,
// ground truth and input validation. Every image is rendered headless (llvmpipe).
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "enclose/perception/tags.hpp"
#include "enclose/render/degrade.hpp"
#include "enclose/render/ground_truth.hpp"
#include "enclose/render/renderer.hpp"
#include "enclose/render/scene_checks.hpp"
#include "enclose/render/world.hpp"
#include "distortion_warp.hpp"

namespace enclose::render {
namespace {

using perception::Intrinsics;

struct View {
  double distance;    // camera to target axis [m]
  double yaw_offset;  // camera yaw minus the bearing to the target [rad]
  double tilt;        // [rad], positive down
  double height;      // camera height [m]
};

/// A white, untextured, evenly lit target on black: pixel value = 255 x coverage.
Scene flat_scene(const View& v, const perception::CameraModel& model) {
  Scene s;
  s.camera.model = model;
  s.camera.T_WC = perception::camera_to_world(Eigen::Vector2d(-v.distance, 0.0), v.height, v.yaw_offset, v.tilt);
  s.ground.visible = false;
  s.lighting.ambient = 1.0;
  s.lighting.sun = 0.0;
  s.lighting.background = Eigen::Vector3d::Zero();
  Cylinder c;
  c.object_id = -1;
  c.radius = 1.0;
  c.height = 1.5;
  c.side_color = Eigen::Vector3d::Ones();
  c.top_color = Eigen::Vector3d::Ones();
  s.cylinders.push_back(c);
  return s;
}

/// Tangent points computed independently of render::tangent_points: on the circle
/// where the radius is perpendicular to the line of sight, cos(angle) = r / D.
std::array<Eigen::Vector2d, 2> tangents_independent(const Eigen::Vector2d& c, double r, const Eigen::Vector2d& eye) {
  const Eigen::Vector2d to_eye = eye - c;
  const double psi = std::atan2(to_eye.y(), to_eye.x()), a = std::acos(r / to_eye.norm());
  // Seen from the eye, the point at psi - a lies to the left (larger azimuth).
  return {c + r * Eigen::Vector2d(std::cos(psi - a), std::sin(psi - a)),
          c + r * Eigen::Vector2d(std::cos(psi + a), std::sin(psi + a))};
}

cv::Mat camera_matrix(const Intrinsics& K) { return (cv::Mat_<double>(3, 3) << K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1); }

cv::Mat dist_coeffs(const perception::Distortion& d) { return cv::Mat(d.coefficients(), true).reshape(1, 1); }

/// cv::projectPoints of world points seen by the scene's camera.
std::vector<cv::Point2d> project_cv(const Scene& s, const std::vector<Eigen::Vector3d>& pts, bool with_distortion) {
  const Eigen::Isometry3d T_CW = s.camera.T_WC.inverse();
  cv::Mat R(3, 3, CV_64F), rvec, tvec(3, 1, CV_64F);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) R.at<double>(r, c) = T_CW.linear()(r, c);
    tvec.at<double>(r) = T_CW.translation()[r];
  }
  cv::Rodrigues(R, rvec);
  std::vector<cv::Point3d> obj;
  obj.reserve(pts.size());
  for (const auto& p : pts) obj.emplace_back(p.x(), p.y(), p.z());
  std::vector<cv::Point2d> out;
  if (with_distortion && s.camera.model.distortion.model == perception::DistortionModel::equidistant) {
    cv::fisheye::projectPoints(obj, out, rvec, tvec, camera_matrix(s.camera.model.intrinsics),
                               dist_coeffs(s.camera.model.distortion));
    return out;
  }
  cv::Mat D = with_distortion ? dist_coeffs(s.camera.model.distortion) : cv::Mat::zeros(1, 5, CV_64F);
  cv::projectPoints(obj, rvec, tvec, camera_matrix(s.camera.model.intrinsics), D, out);
  return out;
}

/// Sub-pixel edge in row v from box-filter coverage: the row's coverage sums to the
/// distance from the edge to the end of the window (exact for a straight edge).
double measured_edge(const cv::Mat& gray, int v, double u_guess, bool inside_right) {
  const int a = static_cast<int>(std::floor(u_guess)) - 4, b = static_cast<int>(std::floor(u_guess)) + 5;
  double sum = 0;
  for (int u = a; u <= b; ++u) sum += gray.at<unsigned char>(v, u) / 255.0;
  return inside_right ? b + 0.5 - sum : a - 0.5 + sum;
}

struct EdgeError {
  double max_abs = 0, mean = 0;
  int rows = 0;
};

/// Compares each row's rendered edges with the lines through cv::projectPoints of the
/// 3-D tangent generators (undistorted) or with the distorted generator curve.
EdgeError silhouette_error(const Scene& s, const cv::Mat& image, bool distorted) {
  cv::Mat gray;
  cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  const Cylinder& c = s.cylinders[0];
  const Eigen::Vector3d eye = s.camera.T_WC.translation();
  const auto tp = tangents_independent(c.center_W, c.radius, eye.head<2>());
  EdgeError e;
  double sum = 0;
  for (int side = 0; side < 2; ++side) {
    // The generator sampled densely; its image is a line (or, distorted, a curve).
    std::vector<Eigen::Vector3d> gen;
    const int n = 400;
    for (int i = 0; i <= n; ++i) gen.emplace_back(tp[side].x(), tp[side].y(), c.height * (0.2 + 0.6 * i / n));
    const auto px = project_cv(s, gen, distorted);
    for (int i = 1; i <= n; ++i) {
      // Rows whose centre this segment of the curve crosses.
      const double v0 = px[i - 1].y, v1 = px[i].y;
      for (int v = static_cast<int>(std::ceil(std::min(v0, v1))); v <= std::floor(std::max(v0, v1)); ++v) {
        if (v0 == v1) continue;
        const double t = (v - v0) / (v1 - v0);
        if (t < 0 || t >= 1) continue;
        const double u = px[i - 1].x + t * (px[i].x - px[i - 1].x);
        if (u < 6 || u > gray.cols - 7 || v < 0 || v >= gray.rows) continue;
        const double err = measured_edge(gray, v, u, side == 0) - u;
        e.max_abs = std::max(e.max_abs, std::abs(err));
        sum += err;
        ++e.rows;
      }
    }
  }
  e.mean = e.rows ? sum / e.rows : 0;
  return e;
}

const std::vector<View> kViews = {
    {3.0, 0.0, 0.0, 0.35}, {2.2, 0.45, 0.0, 0.5}, {6.0, -0.5, 0.15, 0.8}, {12.0, 0.2, -0.1, 0.3}, {4.0, 0.6, 0.3, 1.4}};

perception::CameraModel wide_camera() {
  perception::CameraModel m;
  m.intrinsics = Intrinsics::from_horizontal_fov(640, 480, M_PI / 2);
  return m;
}

perception::CameraModel uneven_camera() {
  perception::CameraModel m;
  m.intrinsics.fx = 400.0;
  m.intrinsics.fy = 380.0;
  m.intrinsics.cx = 300.2;
  m.intrinsics.cy = 250.7;
  return m;
}

TEST(Projection, GlTransformMatchesProjectPoints) {
  // The GL projection (window = clip / w, minus the half-pixel) against cv::projectPoints.
  for (const auto& model : {wide_camera(), uneven_camera()}) {
    const Scene s = flat_scene({3.0, 0.3, 0.2, 0.6}, model);
    const RenderTarget rt = RenderTarget::for_camera(s.camera);
    const Eigen::Matrix4d M = rt.clip_from_camera() * s.camera.T_WC.inverse().matrix();
    std::vector<Eigen::Vector3d> pts;
    pts.reserve(50);
    for (int i = 0; i < 50; ++i) pts.emplace_back(-0.5 + 0.07 * i, std::sin(i) * 1.5, 0.1 + 0.03 * i);
    const auto cv_px = project_cv(s, pts, false);
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const Eigen::Vector4d clip = M * pts[i].homogeneous();
      const double u = (clip.x() / clip.w() + 1) * 0.5 * rt.K.width - 0.5;
      const double v = (clip.y() / clip.w() + 1) * 0.5 * rt.K.height - 0.5;
      EXPECT_NEAR(u, cv_px[i].x, 1e-9);
      EXPECT_NEAR(v, cv_px[i].y, 1e-9);
    }
  }
}

class Silhouette : public ::testing::TestWithParam<std::tuple<int, bool>> {};

TEST_P(Silhouette, RenderedEdgesLieOnTheAnalyticTangentLines) {
  const auto [view, uneven] = GetParam();
  const Scene s = flat_scene(kViews[static_cast<std::size_t>(view)], uneven ? uneven_camera() : wide_camera());
  Renderer r;
  const EdgeError e = silhouette_error(s, r.render(s), false);
  ASSERT_GT(e.rows, 40);
  EXPECT_LT(e.max_abs, 0.02) << e.rows << " rows";
  std::printf("silhouette: max %.4f px, mean %.4f px over %d rows\n", e.max_abs, e.mean, e.rows);
  // The mean over rows is where a rendered point lands: the 0.01 px projection bound.
  EXPECT_LT(std::abs(e.mean), 0.01);
}

INSTANTIATE_TEST_SUITE_P(Views, Silhouette, ::testing::Combine(::testing::Range(0, 5), ::testing::Bool()));

TEST(Silhouette, Msaa4KeepsTheAnalyticEdges) {
  const Scene s = flat_scene(kViews[2], wide_camera());
  Renderer r({Backend::osmesa, Antialiasing::msaa4});
  const EdgeError e = silhouette_error(s, r.render(s), false);
  EXPECT_LT(e.max_abs, 0.02);
}

TEST(Silhouette, WithoutAntialiasingEdgesSnapToPixels) {
  const Scene s = flat_scene(kViews[2], wide_camera());
  Renderer r({Backend::osmesa, Antialiasing::none});
  const EdgeError e = silhouette_error(s, r.render(s), false);
  // A hard step puts the edge at a pixel boundary: errors up to half a pixel.
  EXPECT_LE(e.max_abs, 0.5 + 1e-6);
  EXPECT_GT(e.max_abs, 0.2);
}

TEST(Distortion, WarpMapMatchesProjectPointsWithDistortion) {
  perception::CameraModel m = wide_camera();
  m.distortion = {-0.12, 0.02, 0.0012, -0.0008, 0.0};
  const Scene s = flat_scene({3.0, 0.2, 0.1, 0.5}, m);
  const RenderTarget rt = RenderTarget::for_camera(s.camera);
  const DistortionWarp w = make_distortion_warp(m, rt, {{0.0, 0.0}});
  std::vector<Eigen::Vector3d> pts;
  pts.reserve(200);
  for (int i = 0; i < 200; ++i)
    pts.emplace_back(-0.9 + 0.9 * std::sin(0.37 * i), 2.2 * std::sin(1.3 * i), 0.75 + 0.7 * std::cos(0.71 * i));
  const auto distorted = project_cv(s, pts, true), ideal = project_cv(s, pts, false);
  int checked = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const cv::Point2d d = distorted[i];
    if (d.x < 0 || d.y < 0 || d.x > m.intrinsics.width - 2 || d.y > m.intrinsics.height - 2) continue;
    // The warp samples map(u, v) with bilinear interpolation: do the same here.
    const int u0 = static_cast<int>(d.x), v0 = static_cast<int>(d.y);
    const double fu = d.x - u0, fv = d.y - v0;
    auto bilinear = [&](const cv::Mat& map) {
      return (1 - fu) * (1 - fv) * map.at<float>(v0, u0) + fu * (1 - fv) * map.at<float>(v0, u0 + 1) +
             (1 - fu) * fv * map.at<float>(v0 + 1, u0) + fu * fv * map.at<float>(v0 + 1, u0 + 1);
    };
    EXPECT_NEAR(bilinear(w.maps[0]) - rt.offset_u, ideal[i].x, 0.01);
    EXPECT_NEAR(bilinear(w.maps[1]) - rt.offset_v, ideal[i].y, 0.01);
    ++checked;
  }
  EXPECT_GT(checked, 50);
}

TEST(Distortion, RenderedEdgesFollowTheDistortedGenerators) {
  perception::CameraModel m = wide_camera();
  m.distortion = {-0.12, 0.02, 0.0012, -0.0008, 0.0};
  for (const View& v : {View{3.0, 0.5, 0.05, 0.5}, View{5.0, -0.6, 0.0, 0.4}}) {
    const Scene s = flat_scene(v, m);
    Renderer r;
    const EdgeError e = silhouette_error(s, r.render(s), true);
    ASSERT_GT(e.rows, 40);
    // The supersampled warp keeps edges to a few hundredths of a pixel.
    EXPECT_LT(e.max_abs, 0.05);
    std::printf("distorted silhouette: max %.4f px, mean %.4f px over %d rows\n", e.max_abs, e.mean, e.rows);
    EXPECT_LT(std::abs(e.mean), 0.02);
  }
}

// The same for the other lens models, against OpenCV's projections of them
// (cv::projectPoints with 8 coefficients, cv::fisheye::projectPoints).
TEST(Distortion, EveryLensModelsEdgesFollowItsGenerators) {
  for (const auto& [name, coefficients] :
       {std::pair<const char*, std::vector<double>>{"rational_polynomial",
                                                    {-0.3, 0.09, 0.001, -0.002, 0.01, 0.05, 0.02, 0.004}},
        {"equidistant", {0.05, -0.01, 0.002, -0.0003}}}) {
    perception::CameraModel m = wide_camera();
    m.distortion = perception::make_distortion(name, coefficients);
    const Scene s = flat_scene(View{3.0, 0.5, 0.05, 0.5}, m);
    Renderer r;
    const EdgeError e = silhouette_error(s, r.render(s), true);
    ASSERT_GT(e.rows, 40) << name;
    EXPECT_LT(e.max_abs, 0.05) << name;
    std::printf("%s silhouette: max %.4f px, mean %.4f px over %d rows\n", name, e.max_abs, e.mean, e.rows);
    EXPECT_LT(std::abs(e.mean), 0.02) << name;
  }
}

World five_robot_world() {
  World w;
  for (int i = 0; i < 5; ++i) {
    const double a = 2 * M_PI * i / 5;
    w.robot_poses.emplace_back(3 * std::cos(a), 3 * std::sin(a), a + M_PI / 2);
  }
  return w;
}

CameraMount mount() {
  CameraMount m;
  m.model = wide_camera();
  return m;
}

TEST(Determinism, SameSceneSameBytes) {
  const World w = five_robot_world();
  const Scene s = camera_view(w, 0, mount(), pan_towards_target(w, 0));
  Renderer a, b;
  const cv::Mat x = a.render(s), y = b.render(s), z = a.render(s);
  EXPECT_EQ(cv::norm(x, y, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(x, z, cv::NORM_INF), 0.0);
}

/// Views that exercise every shader region: the five-robot scene from several robots,
/// a high camera that sees the caps, a close tilted one, a far one, odd intrinsics and
/// a distorted camera.
std::vector<Scene> region_scenes() {
  std::vector<Scene> scenes;
  World w = five_robot_world();
  for (int robot : {0, 2}) scenes.push_back(camera_view(w, robot, mount(), pan_towards_target(w, robot)));
  CameraMount high = mount();
  high.height = 2.2;
  high.tilt = 0.45;
  scenes.push_back(camera_view(w, 1, high, pan_towards_target(w, 1) + 0.2));
  CameraMount uneven = mount();
  uneven.model = uneven_camera();
  uneven.tilt = -0.2;
  scenes.push_back(camera_view(w, 3, uneven, pan_towards_target(w, 3) - 0.3));
  CameraMount distorted = mount();
  distorted.model.distortion = {-0.12, 0.02, 0.0012, -0.0008, 0.0};
  scenes.push_back(camera_view(w, 4, distorted, pan_towards_target(w, 4)));
  World close = w;
  close.robot_poses[0] = Eigen::Vector3d(1.5, 0.4, 2.6);  // 0.55 m from the target's side
  CameraMount tilted = mount();
  tilted.tilt = 0.35;
  scenes.push_back(camera_view(close, 0, tilted, pan_towards_target(close, 0) + 0.25));
  World far = w;
  far.robot_poses[0] = Eigen::Vector3d(14.0, -3.0, 0.0);
  scenes.push_back(camera_view(far, 0, mount(), pan_towards_target(far, 0)));
  // A robot right beside the camera, part of it behind the near plane: the fallback.
  World beside = w;
  const Eigen::Vector3d p0 = w.robot_poses[0];
  beside.robot_poses[1] = p0 + Eigen::Vector3d(-0.45 * std::sin(p0.z()), 0.45 * std::cos(p0.z()), 0.0);
  scenes.push_back(camera_view(beside, 0, mount(), pan_towards_target(beside, 0) + 1.15));
  return scenes;
}

TEST(ShaderRegions, TheTiledShaderDrawsTheSameImageAsTheFullShader) {
  // The tiling runs the supersampling and tag code only where rims and tags are, and
  // a cheaper opaque path inside the silhouette; the reference runs the full shader
  // over each cylinder's whole bounding rectangle.
  Renderer tiled({Backend::osmesa, Antialiasing::analytic, true});
  Renderer reference({Backend::osmesa, Antialiasing::analytic, false});
  const std::vector<Scene> scenes = region_scenes();
  for (std::size_t i = 0; i < scenes.size(); ++i) {
    const cv::Mat a = tiled.render(scenes[i]), b = reference.render(scenes[i]);
    cv::Mat diff;
    cv::absdiff(a, b, diff);
    diff = diff.reshape(1);
    const int differing = cv::countNonZero(diff);
    double most = 0;
    cv::minMaxLoc(diff, nullptr, &most);
    std::printf("view %zu: %d of %d channel values differ, by at most %.0f\n", i, differing, diff.rows * diff.cols,
                most);
    EXPECT_LE(most, 1.0) << "view " << i;
    EXPECT_LT(differing, diff.rows * diff.cols / 10000) << "view " << i;
  }
}

TEST(Regions, InsideTheRegionsThePixelsAreTheFullImagesAndOutsideBlack) {
  // Region-of-interest readout: three rectangles (two overlapping, one reaching past the
  // border); msaa4 and a distorted camera render the whole image.
  const std::vector<Scene> scenes = region_scenes();
  const std::vector<cv::Rect> regions{{150, 60, 90, 300}, {220, 100, 60, 200}, {600, 400, 100, 100}};
  for (Antialiasing aa : {Antialiasing::analytic, Antialiasing::msaa4, Antialiasing::none}) {
    Renderer r({Backend::osmesa, aa});
    for (std::size_t i = 0; i < scenes.size(); ++i) {
      const cv::Mat full = r.render(scenes[i]), part = r.render(scenes[i], regions);
      ASSERT_EQ(part.size(), full.size());
      cv::Mat inside(full.size(), CV_8UC1, cv::Scalar(0));
      for (const cv::Rect& q : regions) inside(q & cv::Rect(0, 0, full.cols, full.rows)).setTo(255);
      const bool distorted = scenes[i].camera.model.distortion.any() || aa == Antialiasing::msaa4;
      cv::Mat diff;
      cv::absdiff(full, part, diff);
      cv::Mat differs;
      cv::cvtColor(diff, differs, cv::COLOR_BGR2GRAY);
      cv::threshold(differs, differs, 0, 255, cv::THRESH_BINARY);
      if (distorted) {
        EXPECT_EQ(cv::countNonZero(differs), 0) << "view " << i << " " << antialiasing_name(aa);
        continue;
      }
      cv::Mat wrong_inside, lit_outside, outside;
      cv::bitwise_and(differs, inside, wrong_inside);
      EXPECT_EQ(cv::countNonZero(wrong_inside), 0) << "view " << i << " " << antialiasing_name(aa);
      cv::bitwise_not(inside, outside);
      cv::Mat part_gray;
      cv::cvtColor(part, part_gray, cv::COLOR_BGR2GRAY);
      cv::bitwise_and(part_gray, outside, lit_outside);
      EXPECT_EQ(cv::countNonZero(lit_outside), 0) << "view " << i << " " << antialiasing_name(aa);
    }
  }
}

TEST(Regions, GreyRenderingIsTheColourImageConverted) {
  const std::vector<Scene> scenes = region_scenes();
  const std::vector<cv::Rect> regions{{150, 60, 90, 300}, {400, 100, 60, 200}};
  for (Antialiasing aa : {Antialiasing::analytic, Antialiasing::msaa4}) {
    Renderer r({Backend::osmesa, aa});
    for (std::size_t i = 0; i < scenes.size(); ++i)
      for (const auto& set : {std::vector<cv::Rect>{}, regions}) {
        cv::Mat expected;
        cv::cvtColor(r.render(scenes[i], set), expected, cv::COLOR_BGR2GRAY);
        const cv::Mat gray = r.render_gray(scenes[i], set);
        ASSERT_EQ(gray.type(), CV_8UC1);
        EXPECT_EQ(cv::norm(gray, expected, cv::NORM_INF), 0.0) << "view " << i << " " << antialiasing_name(aa);
      }
  }
}

TEST(Ground, BoxesMustNotDipBelowIt) {
  // The ground is drawn without depth (nothing may be below it): a box that dips under
  // is refused, one standing on it is drawn.
  const World w = five_robot_world();
  CameraMount m = mount();
  m.tilt = 0.3;
  Scene s = camera_view(w, 0, m, pan_towards_target(w, 0));
  const Eigen::Vector3d ahead = s.camera.T_WC * Eigen::Vector3d(0, 0, 1.5);
  s.boxes.push_back({Eigen::Vector3d(ahead.x(), ahead.y(), 0.0), Eigen::Vector3d(0.3, 0.3, 0.5), 0.0,
                     Eigen::Vector3d(1.0, 0.0, 0.0)});
  try {
    validate(s);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(),
                 "boxes[0].center.z = 0: the box's bottom (center.z - size.z / 2) must be >= 0: boxes stand "
                 "on or above the ground");
  }
  s.boxes[0].center_W.z() = 0.25;
  Renderer r;
  const cv::Mat img = r.render(s);
  int red = 0;
  for (int v = 0; v < img.rows; ++v)
    for (int u = 0; u < img.cols; ++u) {
      const cv::Vec3b& p = img.at<cv::Vec3b>(v, u);
      red += p[2] > 2 * p[1] + 20;
    }
  EXPECT_GT(red, 300);
}

TEST(Determinism, DegradationsRepeatForTheSameSeed) {
  const World w = five_robot_world();
  const Scene s = camera_view(w, 0, mount(), pan_towards_target(w, 0));
  Renderer r;
  const cv::Mat img = r.render(s);
  Degradations d;
  d.gaussian_noise = 0.02;
  d.shot_noise_full_well = 5000;
  d.defocus_px = 1.0;
  d.motion_blur_px = 2.5;
  d.motion_blur_angle = 0.3;
  d.exposure = 1.2;
  d.gamma = 2.2;
  d.vignetting = 0.3;
  d.jpeg_quality = 85;
  const cv::Mat a = degrade(img, d, 7), b = degrade(img, d, 7), c = degrade(img, d, 8);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a, c, cv::NORM_L1), 0.0);
  EXPECT_GT(cv::norm(a, img, cv::NORM_L1), 0.0);
}

TEST(Degradations, NoiseHasTheRequestedSigma) {
  cv::Mat grey(200, 200, CV_8UC1, cv::Scalar(128));
  Degradations d;
  d.gaussian_noise = 0.02;
  const cv::Mat out = degrade(grey, d, 3);
  cv::Scalar mean, sd;
  cv::meanStdDev(out, mean, sd);
  EXPECT_NEAR(mean[0], 128, 0.3);
  EXPECT_NEAR(sd[0] / 255.0, 0.02, 0.001);
}

TEST(Degradations, BlurKeepsAStraightEdgeInPlace) {
  // A symmetric kernel moves no edge: the coverage sum of a blurred edge is unchanged.
  const Scene s = flat_scene(kViews[0], wide_camera());
  Renderer r;
  const cv::Mat img = r.render(s);
  Degradations d;
  d.defocus_px = 1.5;
  const EdgeError e = silhouette_error(s, degrade(img, d, 1), false);
  EXPECT_LT(e.max_abs, 0.03);
}

TEST(Degradations, BadSettingsNameTheField) {
  Degradations d;
  d.vignetting = 1.5;
  try {
    validate(d);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("degradations.vignetting = 1.5"), std::string::npos) << e.what();
  }
}

TEST(Shadows, ACylinderShadesTheGroundAwayFromTheSunAndNowhereElse) {
  // The target alone, the sun low in the -y direction from it... seen from +x.
  World w;
  w.robot_poses = {{6.0, 0.0, M_PI}};
  w.sensor_offset = 0.0;
  w.target.tags.ids.clear();
  w.lighting.sun_direction_W = Eigen::Vector3d(0.0, -1.0, 0.5);
  CameraMount m = mount();
  m.height = 3.0;
  m.tilt = 0.5;
  const Scene lit = camera_view(w, 0, m, pan_towards_target(w, 0));
  Scene shaded = lit;
  shaded.lighting.shadows = true;
  Renderer r;
  cv::Mat a, b;
  cv::cvtColor(r.render(lit), a, cv::COLOR_BGR2GRAY);
  cv::cvtColor(r.render(shaded), b, cv::COLOR_BGR2GRAY);
  // A ground point 1.5 m on the target's far side from the sun (+y) and one on its sunny side.
  auto pixel_of = [&](const Eigen::Vector3d& p_W) {
    const Eigen::Vector3d p_C = lit.camera.T_WC.inverse() * p_W;
    return lit.camera.model.project(p_C);
  };
  const Eigen::Vector2d in_shadow = pixel_of({0.0, 1.8, 0.0}), in_sun = pixel_of({0.0, -1.8, 0.0});
  auto grey = [](const cv::Mat& img, const Eigen::Vector2d& px) {
    return static_cast<int>(
        img.at<uint8_t>(static_cast<int>(std::lround(px.y())), static_cast<int>(std::lround(px.x()))));
  };
  // The sun's share of the ground's light (sun 0.65 x sin(elevation) against ambient 0.35) is gone.
  const double sun_share = 0.65 * 0.5 / std::sqrt(1.25) / (0.35 + 0.65 * 0.5 / std::sqrt(1.25));
  EXPECT_NEAR(grey(b, in_shadow), grey(a, in_shadow) * (1 - sun_share), 3.0);
  EXPECT_EQ(grey(b, in_sun), grey(a, in_sun));
  Scene bad = shaded;
  bad.lighting.sun_angular_radius = 0.5;
  EXPECT_THROW(validate(bad), std::invalid_argument);
}

TEST(Shadows, APostsShadowFallsAcrossTheTargetsSide) {
  // The target seen from +x at 4 m, a low sun 1 rad round from the camera, and a 3 m post
  // 2.5 m from the target towards it: the post hides the sun from a vertical band of the
  // side facing the sun (in view: the side is seen out to 1.32 rad), which keeps only the
  // ambient light there.
  const double sun_azimuth = 1.0;
  World w;
  w.robot_poses = {{4.0, 0.0, M_PI}};
  w.sensor_offset = 0.0;
  w.target.tags.ids.clear();
  w.lighting.sun_direction_W = Eigen::Vector3d(std::cos(sun_azimuth), std::sin(sun_azimuth), 0.36);
  w.lighting.shadows = true;
  Scene open = camera_view(w, 0, mount(), pan_towards_target(w, 0));
  Scene posted = open;
  Cylinder post;
  post.object_id = -2;
  post.center_W = 2.5 * Eigen::Vector2d(std::cos(sun_azimuth), std::sin(sun_azimuth));
  post.radius = 0.12;
  post.height = 3.0;
  post.tags.ids.clear();
  posted.cylinders.push_back(post);
  Renderer r;
  cv::Mat a, b;
  cv::cvtColor(r.render(open), a, cv::COLOR_BGR2GRAY);
  cv::cvtColor(r.render(posted), b, cv::COLOR_BGR2GRAY);
  auto pixel_of = [&](const Eigen::Vector3d& p_W) {
    const Eigen::Vector2d px = open.camera.model.project(open.camera.T_WC.inverse() * p_W);
    return cv::Point(static_cast<int>(std::lround(px.x())), static_cast<int>(std::lround(px.y())));
  };
  const double radius = w.target_radius;
  const cv::Point facing_sun = pixel_of({radius * std::cos(sun_azimuth), radius * std::sin(sun_azimuth), 0.6});
  const cv::Point facing_camera = pixel_of({radius, 0.0, 0.6});
  // The sun's part of the side's light is gone in the band; the ambient part stays.
  const double n_dot_sun = 1.0 / std::sqrt(1.0 + 0.36 * 0.36);
  const double lit = a.at<uint8_t>(facing_sun), shaded = b.at<uint8_t>(facing_sun);
  EXPECT_NEAR(shaded, lit * 0.35 / (0.35 + 0.65 * n_dot_sun), 3.0);
  // Outside the band the side is lit as before.
  EXPECT_EQ(a.at<uint8_t>(facing_camera), b.at<uint8_t>(facing_camera));
  // Without shadows, the post changes the target nowhere.
  Scene without = posted, open_without = open;
  without.lighting.shadows = open_without.lighting.shadows = false;
  cv::Mat c, d;
  cv::cvtColor(r.render(without), c, cv::COLOR_BGR2GRAY);
  cv::cvtColor(r.render(open_without), d, cv::COLOR_BGR2GRAY);
  EXPECT_EQ(c.at<uint8_t>(facing_sun), d.at<uint8_t>(facing_sun));
}

TEST(Degradations, SrgbReplacesGammaAndFollowsTheStandardCurve) {
  Degradations d;
  d.srgb = true;
  d.gamma = 2.2;
  EXPECT_THROW(validate(d), std::invalid_argument);
  d.gamma = 1.0;
  // Linear 0.5 (128 of 255 after rounding: 0.50196) encodes as 1.055 x^(1/2.4) - 0.055.
  const cv::Mat in(1, 3, CV_8UC1, cv::Scalar(128));
  const cv::Mat out = degrade(in, d, 1);
  const double expected = 255.0 * (1.055 * std::pow(128.0 / 255.0, 1.0 / 2.4) - 0.055);
  EXPECT_NEAR(out.at<uint8_t>(0, 0), expected, 0.51);
  EXPECT_EQ(degrade(cv::Mat(1, 1, CV_8UC1, cv::Scalar(0)), d, 1).at<uint8_t>(0, 0), 0);
  EXPECT_EQ(degrade(cv::Mat(1, 1, CV_8UC1, cv::Scalar(255)), d, 1).at<uint8_t>(0, 0), 255);
}

TEST(Tags, TurnedTagsDecodeWithTheirCornersInThePatternsOrder) {
  // A tag's pattern turned on the side: libapriltag decodes it and reports its corners
  // from the pattern's own top-left; the labels list them the same way.
  World w = five_robot_world();
  w.robot_poses.resize(1);
  w.robot_poses[0] = {4.0, 0.0, M_PI};
  for (int turns = 0; turns < 4; ++turns) {
    w.target.tags.quarter_turns.assign(w.target.tags.ids.size(), turns);
    const Scene s = camera_view(w, 0, mount(), pan_towards_target(w, 0));
    Renderer r;
    cv::Mat gray;
    cv::cvtColor(r.render(s), gray, cv::COLOR_BGR2GRAY);
    const std::vector<perception::TagDetection> found = perception::TagDetector().detect(gray);
    const GroundTruth truth = compute_ground_truth(s);
    int matched = 0;
    for (const TagTruth& t : truth.tags)
      for (const perception::TagDetection& d : found) {
        if (d.id != t.id || t.object_id != -1) continue;
        ++matched;
        // Labels: TL, TR, BR, BL; libapriltag: BL, BR, TR, TL.
        for (int k = 0; k < 4; ++k)
          EXPECT_LT((d.corners_px[static_cast<std::size_t>(3 - k)] - t.corners_px[static_cast<std::size_t>(k)]).norm(),
                    1.0)
              << "turns " << turns << " tag " << t.id << " corner " << k;
      }
    EXPECT_GE(matched, 1) << "turns " << turns;
  }
}

TEST(Backends, EglSurfacelessRendersTheSameImageAsOsmesa) {
  if (!backend_available(Backend::egl)) GTEST_SKIP() << "no EGL surfaceless display on this machine";
  const World w = five_robot_world();
  const Scene s = camera_view(w, 0, mount(), pan_towards_target(w, 0));
  Renderer osmesa({Backend::osmesa, Antialiasing::analytic}), egl({Backend::egl, Antialiasing::analytic});
  const cv::Mat a = osmesa.render(s), b = egl.render(s);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  const EdgeError e =
      silhouette_error(flat_scene(kViews[1], wide_camera()), egl.render(flat_scene(kViews[1], wide_camera())), false);
  EXPECT_LT(e.max_abs, 0.02);
}

TEST(GroundTruth, AnglesAndLines) {
  const Scene s = flat_scene({4.0, 0.3, 0.1, 0.5}, wide_camera());
  const GroundTruth g = compute_ground_truth(s);
  ASSERT_TRUE(g.target_present);
  EXPECT_NEAR(g.rho, 4.0, 1e-12);
  EXPECT_NEAR(g.beta, std::asin(0.25), 1e-12);
  EXPECT_NEAR(g.phi_W, 0.0, 1e-12);
  EXPECT_NEAR(g.phi_C, -0.3, 1e-12);
  EXPECT_NEAR(g.left.azimuth_W, g.beta, 1e-12);
  EXPECT_NEAR(g.right.azimuth_W, -g.beta, 1e-12);
  // Both projected tangent points lie on their lines.
  const auto px = project_cv(s, {g.left.bottom_W, g.left.top_W, g.right.bottom_W, g.right.top_W}, false);
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector3d& l = i < 2 ? g.left.line_px : g.right.line_px;
    EXPECT_NEAR(l.x() * px[i].x + l.y() * px[i].y + l.z(), 0.0, 1e-9);
  }
  EXPECT_LT(px[0].x, px[2].x);  // p_TL on the image's left
  EXPECT_DOUBLE_EQ(g.left.visible_fraction, 1.0);
  EXPECT_TRUE(g.occluding_robots.empty());
}

TEST(GroundTruth, RobotInFrontOccludesAndTagsAreListed) {
  World w = five_robot_world();
  // Robot 2 stands between robot 0's camera and the target's left edge.
  const Eigen::Vector2d p0 = w.robot_poses[0].head<2>();
  w.robot_poses[2] = Eigen::Vector3d(0.55 * p0.x(), 0.55 * p0.y() + 0.45, 0.0);
  const Scene s = camera_view(w, 0, mount(), pan_towards_target(w, 0));
  const GroundTruth g = compute_ground_truth(s);
  ASSERT_TRUE(g.target_present);
  EXPECT_NE(std::find(g.occluding_robots.begin(), g.occluding_robots.end(), 2), g.occluding_robots.end());
  EXPECT_LT(g.visible_fraction, 1.0);
  bool target_tag = false, robot_tag = false;
  for (const TagTruth& t : g.tags) {
    target_tag = target_tag || (t.object_id == -1 && t.id >= 0 && t.id <= 5);
    robot_tag = robot_tag || (t.object_id >= 0 && t.id >= 100);
    EXPECT_LT(t.view_angle, kTagMaxViewAngle);
  }
  EXPECT_TRUE(target_tag);
  EXPECT_TRUE(robot_tag);
}

TEST(Validation, BadScenesGetOneLineErrors) {
  struct Case {
    std::function<void(Scene&)> edit;
    std::string expect;
  };
  const std::vector<Case> cases = {
      {[](Scene& s) { s.camera.model.intrinsics.width = 0; }, "camera.width = 0"},
      {[](Scene& s) { s.camera.model.intrinsics.height = 0; }, "camera.height = 0"},
      {[](Scene& s) { s.camera.model.intrinsics.fx = -10; }, "camera.fx = -10"},
      {[](Scene& s) { s.camera.model.intrinsics.cx = 900; }, "camera.cx = 900"},
      {[](Scene& s) { s.camera.T_WC.translation().x() = -0.5; }, "the camera is inside"},
      {[](Scene& s) { s.camera.T_WC.translation().z() = -1; }, "camera.height = -1"},
      {[](Scene& s) {
         s.cylinders[0].tags.ids = {0, 1, 9999};
         s.cylinders[0].tags.size = 0.1;
       },
       "tag36h11 ids"},
      {[](Scene& s) { s.cylinders[0].radius = 0; }, "target.radius = 0"},
      {[](Scene& s) { s.camera.model.distortion.k1 = std::nan(""); }, "camera.distortion"},
  };
  for (const Case& c : cases) {
    Scene s = flat_scene(kViews[0], wide_camera());
    s.ground.visible = true;
    c.edit(s);
    try {
      validate(s);
      ADD_FAILURE() << "accepted: " << c.expect;
    } catch (const std::invalid_argument& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find(c.expect), std::string::npos) << m;
      EXPECT_EQ(m.find('\n'), std::string::npos);
    }
  }
}

TEST(Validation, FoldingDistortionIsRefused) {
  perception::CameraModel m = wide_camera();
  m.distortion.k1 = -2.5;  // folds the image back on itself well inside the corners
  Scene s = flat_scene(kViews[0], m);
  Renderer r;
  EXPECT_THROW(r.render(s), std::invalid_argument);
}

TEST(Coat, AGlossyRimTakesTheBrightnessOfWhatItMirrors) {
  // The target alone at eye level, 4 m off, against a bright sky above the horizon and a
  // dark, untextured ground below it. A clear coat's Fresnel term climbs to 1 at the
  // silhouette, so the side's outer pixels turn towards the sky's brightness on rows that
  // look up at it, and towards the ground's on rows that look down (a vertical side keeps
  // the ray's slope): the ground the coat mirrors, not a stand-in.
  World w;
  w.robot_poses = {{4.0, 0.0, M_PI}};
  w.sensor_offset = 0.0;
  w.target.tags.ids.clear();
  CameraMount m = mount();
  m.height = 0.6;
  Scene matte = camera_view(w, 0, m, pan_towards_target(w, 0));
  matte.lighting.background = Eigen::Vector3d(0.85, 0.85, 0.85);
  matte.ground.color_a = matte.ground.color_b = Eigen::Vector3d(0.08, 0.08, 0.08);
  Scene glossy = matte;
  for (Cylinder& c : glossy.cylinders) c.gloss = 1.0;
  Renderer r;
  cv::Mat a, b;
  cv::cvtColor(r.render(matte), a, cv::COLOR_BGR2GRAY);
  cv::cvtColor(r.render(glossy), b, cv::COLOR_BGR2GRAY);
  const GroundTruth t = compute_ground_truth(matte);
  ASSERT_TRUE(t.target_present);
  const Eigen::Vector3d& l = t.left.line_px;  // a u + b v + c = 0, vertical here
  const double edge = -l.z() / l.x();
  const int inside = static_cast<int>(std::ceil(edge)) + 1, far_inside = inside + 12;
  const double cy = matte.camera.model.intrinsics.cy;
  const int sky_row = static_cast<int>(cy) - 30, ground_row = static_cast<int>(cy) + 20;
  auto grey = [](const cv::Mat& img, int v, int u) { return static_cast<int>(img.at<uint8_t>(v, u)); };
  // Beside the rim: the sky above, the ground below; the coat's pixel next to the edge.
  EXPECT_GT(grey(b, sky_row, inside), grey(a, sky_row, inside) + 25);
  EXPECT_LT(grey(b, ground_row, inside), grey(a, ground_row, inside) - 10);
  // Far from the rim the coat reflects little (f0 = 0.04): the body shows. 13 grey levels
  // brighter there: the Fresnel equations' reflectance at that pixel's incidence (about
  // 0.07) mirrors the bright sky (Schlick's approximation, the shader's until December
  // 2026, reflects less at middle incidences: 12).
  EXPECT_NEAR(grey(b, sky_row, far_inside), grey(a, sky_row, far_inside), 16);
  // The coat changes the target's pixels and nothing else.
  const Eigen::Vector3d& rl = t.right.line_px;
  const double right_edge = -rl.z() / rl.x();
  cv::Mat differs;
  cv::compare(a, b, differs, cv::CMP_NE);
  std::vector<cv::Point> changed;
  cv::findNonZero(differs, changed);
  ASSERT_FALSE(changed.empty());
  for (const cv::Point& p : changed) {
    ASSERT_GE(p.x, std::floor(edge)) << p;
    ASSERT_LE(p.x, std::ceil(right_edge)) << p;
  }
}

}  // namespace
}  // namespace enclose::render
