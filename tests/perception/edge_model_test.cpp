// The physical edge model (EdgeMethod::model) on rows made from the physics it stands on,
// not from its own tables: a Lambertian cylinder's limb under a distant light, its exact
// shading (not the model's square-root expansion), seen through a Gaussian or defocus-disc
// PSF and the pixel's box, integrated numerically.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <opencv2/core.hpp>

#include "enclose/perception/edges.hpp"

using namespace enclose::perception;

namespace {

struct Limb {
  double edge = 20.3;                                ///< where the silhouette lies in the row [index units]
  double radius = 60;                                ///< the limb's radius in the image [px]
  double ambient = 70;                               ///< the side's light from the sky
  double sun = 60;                                   ///< the sun's, at normal incidence
  double sun_angle = 0.9;                            ///< the sun's direction from the limb's normal [rad]
  double background = 200, background_slope = -1.5;  ///< per px away from the edge
  double blur = 0;                                   ///< Gaussian sigma, or disc radius [px]
  bool disc = false;
};

/// The scene's radiance x px from the row's start: the target on the right of `edge`.
/// Orthographically, a point u px inside the limb has its normal turned by acos(1 - u / R)
/// from the limb's, and Lambert's cosine follows it.
double radiance(const Limb& l, double x) {
  const double u = x - l.edge;
  if (u < 0) return l.background + l.background_slope * u;
  const double turn = std::acos(std::max(-1.0, 1.0 - u / l.radius));
  return l.ambient + l.sun * std::max(0.0, std::cos(turn - l.sun_angle));
}

/// Pixel i: the radiance through the PSF over the pixel's box, by quadrature.
/// The box by 64 samples, the PSF by taps 1/16 px apart (a symmetric kernel moves no edge,
/// however coarsely sampled).
std::vector<float> row(const Limb& l, int n) {
  constexpr int kSub = 64, kTapsPerPx = 16;
  const double reach = l.disc ? l.blur : 4.0 * l.blur;
  const int taps = static_cast<int>(std::ceil(reach * kTapsPerPx));
  std::vector<double> w(2 * taps + 1, 1.0);
  double total = 0;
  for (int k = -taps; k <= taps; ++k) {
    const double z = static_cast<double>(k) / kTapsPerPx;
    if (l.blur > 0)
      w[k + taps] =
          l.disc ? std::sqrt(std::max(0.0, l.blur * l.blur - z * z)) : std::exp(-0.5 * z * z / (l.blur * l.blur));
    total += w[k + taps];
  }
  std::vector<float> p(n);
  for (int i = 0; i < n; ++i) {
    double sum = 0;
    for (int s = 0; s < kSub; ++s) {
      const double x = i - 0.5 + (s + 0.5) / kSub;
      for (int k = -taps; k <= taps; ++k) sum += w[k + taps] * radiance(l, x - static_cast<double>(k) / kTapsPerPx);
    }
    p[i] = static_cast<float>(sum / (kSub * total));
  }
  return p;
}

double worst_row_error(Limb l, EdgeMethod method, double sigma_given) {
  EdgeOptions o;
  o.method = method;
  o.model_blur_sigma_px = sigma_given;
  double worst = 0;
  for (int k = 0; k < 10; ++k) {
    l.edge = 20.0 + k / 10.0;
    const std::vector<float> p = row(l, 41);
    ProfileEdge e;
    EXPECT_TRUE(locate_profile_edge(p.data(), 41, 20.0, o, +1, &e)) << "edge " << l.edge;
    worst = std::max(worst, std::abs(e.position - l.edge));
  }
  return worst;
}

/// A near-vertical edge on 120 rows of a 120 x 140 image, each row its own phase: `l`'s
/// rows (target to the right of u = kU0 + kSlope (v - kVRef)), each passed through
/// `filter`; and the search for it, a pixel off.
constexpr double kU0 = 60.2, kSlope = 0.03, kVRef = 70;
template <class Filter>
cv::Mat slanted_limb(Limb l, const Filter& filter) {
  cv::Mat image(140, 120, CV_32FC1);
  for (int v = 0; v < image.rows; ++v) {
    l.edge = kU0 + kSlope * (v - kVRef);
    const std::vector<float> p = filter(row(l, image.cols));
    for (int u = 0; u < image.cols; ++u) image.at<float>(v, u) = p[u];
  }
  return image;
}
EdgeSearch slanted_limb_search() {
  EdgeSearch s;
  s.side = EdgeSide::left;
  s.u0 = 61.0, s.slope = 0, s.v_ref = kVRef, s.v_begin = 10, s.v_end = 130;
  return s;
}

}  // namespace

TEST(EdgeModel, ALitLimbsEdgeIsFoundWhereTheStepModelsReadItsShadingAsTransition) {
  // A sharp edge (the box alone) and one through a 0.6 px Gaussian, the sun 0.9 rad from the
  // limb's normal: the side brightens steeply inward (the square root of the distance).
  for (double sigma : {0.0, 0.6}) {
    Limb l;
    l.blur = sigma;
    const double model = worst_row_error(l, EdgeMethod::model, sigma);
    const double area = worst_row_error(l, EdgeMethod::area, -1);
    std::cout << "sigma " << sigma << ": model worst " << model << " px, area worst " << area << " px\n";
    EXPECT_LT(model, 0.01) << sigma;      // measured 0.0066 at both
    EXPECT_GT(area, 3 * model) << sigma;  // what the model buys on such a limb
  }
}

TEST(EdgeModel, AnEdgeWhosePsfIsNotGivenIsReadWithThePsfItsRowsFit) {
  // find_edge fits the PSF to the edge's rows: a defocus disc of 2 px and a Gaussian of
  // 0.45 px, neither given. A near-vertical edge on 120 rows, each row its own phase.
  CameraModel cam;
  cam.intrinsics = Intrinsics::from_horizontal_fov(120, 140, 1.2);
  for (bool disc : {false, true}) {
    Limb l;
    l.disc = disc;
    l.blur = disc ? 2.0 : 0.45;
    const cv::Mat image = slanted_limb(l, [](std::vector<float> p) { return p; });
    const double u0 = kU0, slope = kSlope, v_ref = kVRef;
    const EdgeSearch s = slanted_limb_search();
    EdgeOptions o;
    o.method = EdgeMethod::model;
    const EdgeLine line = find_edge(image, cam, s, o);
    ASSERT_TRUE(line.found) << disc;
    std::cout << (disc ? "disc 2 px" : "gaussian 0.45 px") << ": line off by " << line.u_at(v_ref) - u0 << " px, slope "
              << line.slope << ", inliers " << line.inliers << "/" << line.rows_searched << "\n";
    // Measured: 4e-5 and 3.2e-3 px, slopes within 4.2e-6.
    EXPECT_NEAR(line.u_at(v_ref), u0, 0.0065) << disc;
    EXPECT_NEAR(line.slope, slope, 1e-5) << disc;
    EXPECT_GE(line.inliers, line.rows_searched * 9 / 10) << disc;
  }
}

namespace {

/// `row` filtered on its pixels (a blur applied to the sampled image, as an image-processing
/// pipeline or a simulation's post-process applies it): a disc of radius `radius` px whose
/// taps are its line spread, sqrt(r^2 - z^2), integrated over each pixel by quadrature.
std::vector<float> pixel_filtered(const std::vector<float>& p, double radius) {
  const int reach = static_cast<int>(std::ceil(radius));
  std::vector<double> taps(2 * reach + 1, 0.0);
  double total = 0;
  for (int m = -reach; m <= reach; ++m) {
    for (int s = 0; s < 256; ++s) {
      const double z = m - 0.5 + (s + 0.5) / 256;
      taps[m + reach] += std::sqrt(std::max(0.0, radius * radius - z * z));
    }
    total += taps[m + reach];
  }
  std::vector<float> out(p.size());
  const int n = static_cast<int>(p.size());
  for (int i = 0; i < n; ++i) {
    double sum = 0;
    for (int m = -reach; m <= reach; ++m) sum += taps[m + reach] * p[std::clamp(i - m, 0, n - 1)];
    out[i] = static_cast<float>(sum / total);
  }
  return out;
}

}  // namespace

TEST(EdgeModel, ABlurAppliedToTheSampledImageIsReadAsTheFilterItIs) {
  // A filter on the pixels spreads whole pixels, not the scene: the PSF it makes is its
  // taps at whole-pixel offsets times the pixel's box, not a continuous disc's. The model
  // tabulates both (BlurKind::sampled_*); find_edge chooses. A sharp lit limb filtered by a
  // disc of 1, 2 and 3 px, 120 rows each its own phase.
  CameraModel cam;
  cam.intrinsics = Intrinsics::from_horizontal_fov(120, 140, 1.2);
  for (double radius : {1.0, 2.0, 3.0}) {
    const cv::Mat image = slanted_limb(Limb{}, [&](const std::vector<float>& p) { return pixel_filtered(p, radius); });
    const double u0 = kU0, v_ref = kVRef;
    const EdgeSearch s = slanted_limb_search();
    EdgeOptions o;
    o.method = EdgeMethod::model;
    const EdgeLine line = find_edge(image, cam, s, o);
    o.method = EdgeMethod::area;
    const EdgeLine area = find_edge(image, cam, s, o);
    ASSERT_TRUE(line.found && area.found) << radius;
    std::cout << "filtered disc " << radius << " px: model line off by " << line.u_at(v_ref) - u0 << " px ("
              << line.inliers << "/" << line.rows_searched << " rows), area " << area.u_at(v_ref) - u0 << " px\n";
    EXPECT_NEAR(line.u_at(v_ref), u0, 0.01) << radius;
    EXPECT_GE(line.inliers, line.rows_searched * 9 / 10) << radius;
  }
}

TEST(EdgeModel, ATargetsTwoEdgesAreReadWithThePsfBothFit) {
  // Both generators of a silhouette lie at one depth, so one PSF blurs both
  // (choose_shared_psf). A left edge of strong contrast and a right one of weak contrast
  // (the ground behind it nearly as dark as the side), both under the same filtered 2 px
  // disc and 2 grey levels of noise: the weak edge's rows alone choose a PSF by their noise
  // as much as by their blur; chosen from both edges' rows it is the blur's more often.
  CameraModel cam;
  cam.intrinsics = Intrinsics::from_horizontal_fov(200, 140, 1.2);
  const double v_ref = 70;
  std::vector<EdgeSearch> s(2);
  s[0].side = EdgeSide::left, s[0].u0 = 41;
  s[1].side = EdgeSide::right, s[1].u0 = 159;
  for (EdgeSearch& e : s) e.slope = 0, e.v_ref = v_ref, e.v_begin = 10, e.v_end = 130;
  EdgeOptions o;
  o.method = EdgeMethod::model;
  auto image_of = [&](float noise_sigma, unsigned seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<float> noise(0.0f, noise_sigma);
    Limb strong, weak;
    weak.background = 85, weak.background_slope = 0.3;
    cv::Mat image(140, 200, CV_32FC1);
    for (int v = 0; v < image.rows; ++v) {
      strong.edge = 40.3 + 0.02 * (v - v_ref);
      weak.edge = 199 - (159.6 + 0.02 * (v - v_ref));  // mirrored: the target to the left
      const std::vector<float> a = row(strong, 100), b = row(weak, 100);
      std::vector<float> p(200);
      for (int u = 0; u < 100; ++u) p[u] = a[u], p[199 - u] = b[u];
      p = pixel_filtered(p, 2.0);
      for (int u = 0; u < 200; ++u) image.at<float>(v, u) = p[u] + (noise_sigma > 0 ? noise(rng) : 0.0f);
    }
    return image;
  };
  // The blur's PSF: what each edge chooses alone without noise.
  const cv::Mat clean = image_of(0, 0);
  const int blur = choose_shared_psf(clean, cam, {s[0]}, o);
  ASSERT_GE(blur, 0);
  ASSERT_EQ(choose_shared_psf(clean, cam, {s[1]}, o), blur);
  ASSERT_EQ(choose_shared_psf(clean, cam, s, o), blur);
  constexpr int kSeeds = 12;
  int weak_alone = 0, strong_alone = 0, both = 0;
  for (unsigned seed = 1; seed <= kSeeds; ++seed) {
    const cv::Mat image = image_of(2.0f, seed);
    weak_alone += choose_shared_psf(image, cam, {s[1]}, o) == blur;
    both += choose_shared_psf(image, cam, s, o) == blur;
    strong_alone += choose_shared_psf(image, cam, {s[0]}, o) == blur;
  }
  std::cout << "the blur's PSF chosen in " << kSeeds << " noisy images: by the weak edge alone " << weak_alone
            << ", the strong one alone " << strong_alone << ", both edges " << both << "\n";
  // Measured: 2, 8 and 5 of 12. Each edge's preference weighs alike, so the weak edge's
  // noise still moves the choice; the strong edge's rows make it the blur's more often.
  // (The others were near it: a continuous 2 px disc, a 1.3 px Gaussian.)
  EXPECT_GT(both, weak_alone);
  EXPECT_GE(strong_alone, both);
  // Not the model's method: no PSF.
  o.method = EdgeMethod::area;
  EXPECT_EQ(choose_shared_psf(clean, cam, s, o), -1);
}

TEST(EdgeModel, ARowTheModelDoesNotExplainIsRefusedByItsResidual) {
  // A tag's cells crossing the window: black and white pixels beside the edge.
  Limb l;
  std::vector<float> p = row(l, 41);
  for (int i = 22; i < 27; i += 2) p[i] = 20, p[i + 1] = 230;
  EdgeOptions o;
  o.method = EdgeMethod::model;
  ProfileEdge e;
  EXPECT_FALSE(locate_profile_edge(p.data(), 41, 20.0, o, +1, &e));
  // Unknown side: the model needs to know which side is the target's.
  const std::vector<float> clean = row(l, 41);
  EXPECT_FALSE(locate_profile_edge(clean.data(), 41, 20.0, o, 0, &e));
  EXPECT_TRUE(locate_profile_edge(clean.data(), 41, 20.0, o, +1, &e));
}

TEST(EdgeModel, TheMethodIsNamedModel) {
  EXPECT_EQ(parse_edge_method("model"), EdgeMethod::model);
  EXPECT_STREQ(to_string(EdgeMethod::model), "model");
}
