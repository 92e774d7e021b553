// The shipped conditions set (datasets/image_sets/edges_conditions): far targets, views
// from above, a flat sky, glossy rims, sRGB images, heavy blur, turned tags, negatives.
// Each test asserts what the perception achieves there today, so that a change shows.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <set>
#include <string>
#include <vector>

#include "enclose/sim/edge_bench.hpp"

using namespace enclose;

namespace {

const std::string kConditionsSet = std::string(ENCLOSE_SOURCE_DIR) + "/datasets/image_sets/edges_conditions";

sim::BenchErrorStats line_stats(const sim::ImageSet& set, const std::vector<sim::ImageResult>& rs,
                                const std::function<bool(const sim::LabeledImage&)>& keep) {
  std::vector<double> e;
  for (const sim::ImageResult& r : rs)
    if (keep(set.images[r.image])) {
      e.push_back(r.error_left_px);
      e.push_back(r.error_right_px);
    }
  return sim::error_stats(e);
}

int valid_in(const sim::ImageSet& set, const std::vector<sim::ImageResult>& rs, const std::string& group) {
  int n = 0;
  for (const sim::ImageResult& r : rs) n += set.images[r.image].group == group && r.valid;
  return n;
}

class ConditionsSet : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    set_ = new sim::ImageSet(sim::read_image_set(kConditionsSet));
    sim::EdgeBenchOptions truth;
    truth.seed = sim::EdgeBenchSeed::truth;
    truth.methods = {perception::EdgeMethod::area};
    truth_ = new std::vector<sim::ImageResult>(sim::run_edge_bench(*set_, truth));
    truth.transfer = perception::Transfer::linear;  // every image read as linear, the sRGB ones too
    as_linear_ = new std::vector<sim::ImageResult>(sim::run_edge_bench(*set_, truth));
    sim::EdgeBenchOptions tags;
    tags.methods = {perception::EdgeMethod::area};
    tags_ = new std::vector<sim::ImageResult>(sim::run_edge_bench(*set_, tags));
  }
  static void TearDownTestSuite() {
    delete set_;
    delete truth_;
    delete as_linear_;
    delete tags_;
  }
  static sim::ImageSet* set_;
  static std::vector<sim::ImageResult>* truth_;
  static std::vector<sim::ImageResult>* as_linear_;
  static std::vector<sim::ImageResult>* tags_;
};
sim::ImageSet* ConditionsSet::set_ = nullptr;
std::vector<sim::ImageResult>* ConditionsSet::truth_ = nullptr;
std::vector<sim::ImageResult>* ConditionsSet::as_linear_ = nullptr;
std::vector<sim::ImageResult>* ConditionsSet::tags_ = nullptr;

auto in_group(const std::string& g) {
  return [g](const sim::LabeledImage& im) { return im.group == g; };
}

/// The set with only the images of `groups`.
sim::ImageSet only_groups(const sim::ImageSet& set, const std::set<std::string>& groups) {
  sim::ImageSet kept = set;
  kept.images.clear();
  for (const sim::LabeledImage& im : set.images)
    if (groups.count(im.group)) kept.images.push_back(im);
  return kept;
}

}  // namespace

TEST_F(ConditionsSet, FarTargetsDownToTwentyPixelsAreMeasured) {
  // 14 to 30 m: 46 to 21 px wide, 27 to 13 rows tall. Before the row count adapted to the
  // edge's length, 2 of these 8 were measured (4 too_small); before the rim margin kept a
  // far target's end rows (1.5 px, not 3), the line weighed its rows by contrast and the
  // shading-free plane read the rows below the horizon, 6 (26 and 30 m refused as too
  // occluded: a tag at the edge and a ground as dark as the side left 3 of 9 rows).
  // Measured: 8 of 8, RMS 0.024 px, bias -0.008 px, worst 0.063 px (30 m). It was 0.044
  // px, worst 0.125 px, until a short edge whose tag band is most of it (at 30 m 7 of 10
  // rows) had the tag's own square judged by the others where the band cannot be: a tag
  // at the limb put those rows 0.1-0.3 px off.
  EXPECT_EQ(valid_in(*set_, *truth_, "far"), 8);
  const sim::BenchErrorStats s = line_stats(*set_, *truth_, in_group("far"));
  EXPECT_GE(s.n, 12);
  EXPECT_LE(s.rms, 0.03);
  EXPECT_LE(std::abs(s.bias), 0.02);
}

TEST_F(ConditionsSet, FarTargetsAreAcquiredFromTheirSilhouetteBeforeTheirTags) {
  // Beyond ~11 m no tag is readable: with the camera's height known, the silhouette
  // alone (width fitting the radius at the range whose rows the height fills) acquires
  // the target. Before, none of these 8 was acquired (no_target_tag); then 5, while an
  // edge had to show the whole height in grey by itself (the ground below the horizon is
  // as dark as the side: the other edge, or the shading-free plane, shows it goes on).
  int acquired = 0;
  for (const sim::ImageResult& r : *tags_)
    if (set_->images[r.image].group == "far") acquired += r.valid;
  EXPECT_EQ(acquired, 8);
  const auto far = in_group("far");
  const sim::BenchErrorStats s = line_stats(*set_, *tags_, far);
  EXPECT_LE(s.rms, 0.06);
}

TEST_F(ConditionsSet, NoiseAndBlurLeaveNoSystematicBias) {
  // 2% noise and a 1 px defocus, alone and together, at 3.5 and 7 m (issue targets: RMS
  // 0.10 px, |bias| 0.03 px). Measured: RMS 0.046 px, bias -0.022 px; it was 0.053 px,
  // +0.021 px while each row of a blurred edge chose its own window (before the rows'
  // contrast weights: 0.037 px, +0.013 px).
  const auto degraded = [](const sim::LabeledImage& im) {
    return im.group == "noise_blur" && (im.params.value("noise", 0.0) > 0 || im.params.value("blur", 0.0) > 0);
  };
  const sim::BenchErrorStats s = line_stats(*set_, *truth_, degraded);
  EXPECT_EQ(s.n, 12);
  EXPECT_LE(s.rms, 0.10);
  EXPECT_LE(std::abs(s.bias), 0.03);
}

TEST_F(ConditionsSet, LinesUprightInTheWorldGiveBetaToAFewMicroradians) {
  // Each measured line is the world vertical through its rows' weighted centroid (the
  // camera's attitude is known here), its lean not measured: beta's RMS error from the
  // tags 1.6e-4 -> 4.6e-5 rad, from the truth 9.1e-5 -> 4.4e-5 (the flat target:
  // 1e-4). (The rows' own slope is kept in EdgeLine::fitted_slope for the lean test.)
  std::vector<double> from_tags, from_truth;
  for (const sim::ImageResult& r : *tags_)
    if (!std::isnan(r.error_beta)) from_tags.push_back(r.error_beta);
  for (const sim::ImageResult& r : *truth_)
    if (!std::isnan(r.error_beta)) from_truth.push_back(r.error_beta);
  EXPECT_GE(from_tags.size(), 54u);
  EXPECT_LE(sim::error_stats(from_tags).rms, 7e-5);
  EXPECT_LE(sim::error_stats(from_truth).rms, 6e-5);
}

TEST_F(ConditionsSet, AHeavyDefocusLeavesNoSystematicBias) {
  // A 2 and a 3 px pillbox defocus at 5 m, noise-free and with 2% noise. Measured from the
  // truth: RMS 0.053 px, bias -0.005 px. While each row's window grew until its background
  // settled (a pillbox's soft start settles it early, the target's flank then lying on the
  // transition's tail) it was 0.147 px, +0.108 px; one window for the edge, from its rows'
  // pooled profile, holds the whole transition (FindEdge.AHeavyDefocusIsReadWith...).
  const sim::BenchErrorStats s = line_stats(*set_, *truth_, in_group("heavy_blur"));
  EXPECT_EQ(s.n, 8);
  EXPECT_LE(s.rms, 0.08);
  EXPECT_LE(std::abs(s.bias), 0.03);
}

TEST_F(ConditionsSet, TheEdgeModelReadsBlurredViewsWithOnePsfForBothEdgesAndAFilterAsAFilter) {
  // The edge model's PSF is one per target (choose_shared_psf) and its table holds blurs
  // applied to the sampled image (this renderer's defocus is a filter on its pixels).
  // From the tags, the blurred groups: chosen per edge among the optics' PSFs alone, a
  // noisy 2 and 3 px view's edges came out +0.58 and +0.77 px, the heavy group 0.285 px
  // RMS and the 1 px group 0.058; measured now 0.047 and 0.035 px, worst 0.09 px.
  const sim::ImageSet blurred = only_groups(*set_, {"heavy_blur", "noise_blur"});
  sim::EdgeBenchOptions tags;
  tags.methods = {perception::EdgeMethod::model};
  const std::vector<sim::ImageResult> rs = sim::run_edge_bench(blurred, tags);
  const sim::BenchErrorStats heavy = line_stats(blurred, rs, in_group("heavy_blur"));
  const sim::BenchErrorStats light = line_stats(blurred, rs, in_group("noise_blur"));
  EXPECT_EQ(heavy.n, 8);
  EXPECT_EQ(light.n, 16);
  EXPECT_LE(heavy.rms, 0.07);
  EXPECT_LE(light.rms, 0.05);
  for (const sim::ImageResult& r : rs)
    for (double e : {r.error_left_px, r.error_right_px}) {
      if (std::isnan(e)) continue;
      EXPECT_LT(std::abs(e), 0.15) << blurred.images[r.image].file;
    }
}

TEST_F(ConditionsSet, SrgbImagesAreMeasuredInLinearLight) {
  // The clean ones (the noisy shadowed views have their own test).
  const auto srgb = [](const sim::LabeledImage& im) {
    return im.transfer == perception::Transfer::srgb && im.params.value("shading", "") == "matte" &&
           im.params.value("noise", 0.0) == 0;
  };
  const sim::BenchErrorStats decoded = line_stats(*set_, *truth_, srgb);
  const sim::BenchErrorStats raw = line_stats(*set_, *as_linear_, srgb);
  ASSERT_GE(decoded.n, 4);
  EXPECT_LE(decoded.rms, 0.02);
  EXPECT_LE(std::abs(decoded.bias), 0.01);
  // Read as linear, the concave curve brightens the mixed pixel: the edge moves inward
  // (measured -0.041 px; the path-traced images gave -0.038).
  EXPECT_LT(raw.bias, decoded.bias - 0.02);
}

TEST_F(ConditionsSet, TurnedTagsStillPlaceTheTarget) {
  // A quarter turn, upside down, three quarters: the IPPE pose taken with the corner
  // order whose up axis is the world's. Before, an upside-down tag put the target 1.2 m
  // too high and nothing was measured.
  int identified = 0, valid = 0, images = 0;
  for (const sim::ImageResult& r : *tags_) {
    if (set_->images[r.image].group != "tags_turned") continue;
    ++images;
    identified += r.status != perception::MeasurementStatus::no_target_tag;
    valid += r.valid;
  }
  EXPECT_EQ(images, 6);
  EXPECT_EQ(identified, 6);
  EXPECT_GE(valid, 5);
  const sim::BenchErrorStats s = line_stats(*set_, *tags_, in_group("tags_turned"));
  EXPECT_LE(s.rms, 0.03);
}

TEST_F(ConditionsSet, ViewsFromAboveAndAFlatSkyAreMeasured) {
  EXPECT_EQ(valid_in(*set_, *truth_, "above"), 4);
  EXPECT_EQ(valid_in(*set_, *truth_, "flat_sky"), 4);
  EXPECT_EQ(valid_in(*set_, *tags_, "above"), 4);
  EXPECT_EQ(valid_in(*set_, *tags_, "flat_sky"), 4);
  // Measured:
  // - under the flat sky 0.014 px RMS from the truth and from the tags (before: 0.045):
  //   where the sky's grey nearly matches the side's, the edge is measured on the plane
  //   where the step is largest;
  // - from above 0.018 px from the truth, 0.010 px from the tags (before: 0.087, 0.115):
  //   rows whose background beside a sharp edge is not the background (a ground tile's
  //   edge inside the window) are dropped where they leave the other rows' line.
  // Both within the 0.03 px.
  for (const auto* results : {truth_, tags_}) {
    EXPECT_LE(line_stats(*set_, *results, in_group("flat_sky")).rms, 0.03);
    EXPECT_LE(line_stats(*set_, *results, in_group("above")).rms, 0.03);
  }
}

TEST_F(ConditionsSet, SoftShadowsBesideTheSilhouetteDoNotCaptureTheEdge) {
  // A low sun: the target's long, soft-edged shadow on the ground beside its edge.
  EXPECT_EQ(valid_in(*set_, *truth_, "shadows"), 4);
  const sim::BenchErrorStats s = line_stats(*set_, *truth_, in_group("shadows"));
  EXPECT_LE(s.rms, 0.06);
  EXPECT_LE(std::abs(s.bias), 0.03);
  // From the tags as well (3 of 4 before each tag was tried on its own where their mean
  // pose finds no edges). Measured 0.024 px RMS, bias -0.010 px.
  EXPECT_EQ(valid_in(*set_, *tags_, "shadows"), 4);
  const sim::BenchErrorStats from_tags = line_stats(*set_, *tags_, in_group("shadows"));
  EXPECT_EQ(from_tags.n, 8);
  EXPECT_LE(from_tags.rms, 0.06);
  EXPECT_LE(std::abs(from_tags.bias), 0.03);
}

TEST_F(ConditionsSet, NothingIsTakenForTheTargetWhereThereIsNone) {
  int negatives = 0;
  for (const std::vector<sim::ImageResult>* rs : {tags_, truth_})
    for (const sim::ImageResult& r : *rs) {
      EXPECT_FALSE(r.false_detection) << set_->images[r.image].file;
      if (!set_->images[r.image].target_present && rs == tags_) {
        ++negatives;
        EXPECT_FALSE(r.valid);
      }
    }
  EXPECT_EQ(negatives, 3);
}

TEST_F(ConditionsSet, AGlossyRimIsMeasuredWithTheCoatsModel) {
  // The Fresnel coat's rim takes the brightness of what it mirrors beside it; the labels
  // say the target is coated (objects[target].rim_reflectance), and the edges are located
  // with the coat's model. Measured: bias -0.007 px, RMS 0.020 px on the 12 edges (0.057
  // px before the line weighed its rows by contrast: the ground's low-contrast rows).
  int coated = 0;
  for (const sim::LabeledImage& im : set_->images)
    if (im.group == "glossy") coated += im.target && im.target->rim_reflectance == 1.0;
  EXPECT_EQ(coated, 6);
  const sim::BenchErrorStats s = line_stats(*set_, *truth_, in_group("glossy"));
  EXPECT_EQ(s.n, 12);
  EXPECT_LE(std::abs(s.bias), 0.02);
  EXPECT_LE(s.rms, 0.04);
  // The same images read as matte: the edge comes out inward by about 0.3 px (the issue's
  // path-traced images: 0.3 px at 10-12 m).
  sim::ImageSet glossy = only_groups(*set_, {"glossy"});
  for (sim::LabeledImage& im : glossy.images) im.target->rim_reflectance = 0.0;
  sim::EdgeBenchOptions truth;
  truth.seed = sim::EdgeBenchSeed::truth;
  truth.methods = {perception::EdgeMethod::area};
  const sim::BenchErrorStats matte = line_stats(glossy, sim::run_edge_bench(glossy, truth), in_group("glossy"));
  EXPECT_EQ(matte.n, 12);
  EXPECT_LT(matte.bias, -0.2);
}

TEST_F(ConditionsSet, AShadowAcrossTheRimIsMeasuredOnTheShadingFreePlane) {
  // A post's shadow falls across the target's side as a band one or two pixels wide just
  // inside one edge. Where the band is as dark as the ground behind it, grey shows no
  // silhouette there, only the shadow's edge; where it is two pixels of target between the
  // sky and the lit side, no row holds three flat pixels of it. Grey alone measured 1 of
  // these 4 views (its shadowed edge 1.06 px inward) and refused 3 as too occluded. On the
  // shading-free plane (the colour orthogonal to the target's own) the band is not there.
  EXPECT_EQ(valid_in(*set_, *truth_, "shadow_on_target"), 4);
  const sim::BenchErrorStats s = line_stats(*set_, *truth_, in_group("shadow_on_target"));
  // Measured: RMS 0.008 px, worst 0.019 px.
  EXPECT_EQ(s.n, 8);
  EXPECT_LE(s.max, 0.05);
  EXPECT_LE(s.rms, 0.02);
  EXPECT_LE(std::abs(s.bias), 0.01);
  // From tags too: one view's two tags disagree, and their mean pose put both edges outside
  // their searches; each tag on its own is tried after it (3 of 4 before).
  EXPECT_EQ(valid_in(*set_, *tags_, "shadow_on_target"), 4);

  // The same views sRGB-encoded with 2% noise: grey alone measured 2 of 4 (0.125 px RMS).
  // Measured 4 of 4, 0.019 px RMS, bias -0.000 px, worst 0.033 px (before the rows'
  // contrast weights: 0.063 px RMS, bias -0.045 px).
  EXPECT_EQ(valid_in(*set_, *truth_, "shadow_on_target_srgb_noise"), 4);
  const sim::BenchErrorStats noisy = line_stats(*set_, *truth_, in_group("shadow_on_target_srgb_noise"));
  EXPECT_EQ(noisy.n, 8);
  EXPECT_LE(noisy.max, 0.08);
  EXPECT_LE(noisy.rms, 0.04);
  EXPECT_LE(std::abs(noisy.bias), 0.03);
}

TEST_F(ConditionsSet, EveryEdgeMethodMeasuresTheShadowedViews) {
  // The shading-free plane is a float plane: gradient reads it too; canny, the 8-bit
  // pixel-level baseline, keeps to grey and the channels (it once threw on this group).
  const sim::ImageSet shadowed = only_groups(*set_, {"shadow_on_target"});
  ASSERT_EQ(shadowed.images.size(), 4u);
  sim::EdgeBenchOptions o;
  o.seed = sim::EdgeBenchSeed::truth;
  o.methods = {perception::EdgeMethod::gradient, perception::EdgeMethod::canny};
  const std::vector<sim::ImageResult> rs = sim::run_edge_bench(shadowed, o);
  ASSERT_EQ(rs.size(), 8u);
  std::vector<double> gradient;
  for (const sim::ImageResult& r : rs) {
    EXPECT_TRUE(r.valid) << shadowed.images[r.image].file << " " << perception::to_string(r.method);
    if (r.method == perception::EdgeMethod::gradient)
      gradient.insert(gradient.end(), {r.error_left_px, r.error_right_px});
  }
  // Grey alone put gradient's lines 1.24 px RMS off here.
  EXPECT_LE(sim::error_stats(gradient).rms, 0.3);
}
