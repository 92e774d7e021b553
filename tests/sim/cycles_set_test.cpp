// The shipped path-traced set (datasets/image_sets/cycles_physical, Blender Cycles through
// tools/cycles/make_cycles_set.py): the project's geometry and truth, physical light. Each
// test asserts what perception achieves there today, so that a change shows; the issue's
// targets (0.05 px RMS, 0.02 px bias, 95% measured from the tags) are not met yet, and the
// figures below say by how much.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "enclose/sim/edge_bench.hpp"

using namespace enclose;

namespace {

const std::string kCyclesSet = std::string(ENCLOSE_SOURCE_DIR) + "/datasets/image_sets/cycles_physical";

struct Figures {
  int detectable = 0, detected = 0, false_detections = 0;
  sim::BenchErrorStats lines;
};

Figures figures(const std::vector<sim::ImageResult>& rs) {
  Figures f;
  std::vector<double> e;
  for (const sim::ImageResult& r : rs) {
    f.detectable += r.detectable;
    f.detected += r.detectable && r.valid;
    f.false_detections += r.false_detection;
    if (!std::isnan(r.error_left_px)) e.push_back(r.error_left_px);
    if (!std::isnan(r.error_right_px)) e.push_back(r.error_right_px);
  }
  f.lines = sim::error_stats(e);
  return f;
}

/// The set, and each benchmark run made once on first use: ctest runs every test in a
/// process of its own, so each computes only the runs it reads.
const sim::ImageSet& cycles_set() {
  static const sim::ImageSet set = sim::read_image_set(kCyclesSet);
  return set;
}

std::vector<sim::ImageResult> bench(perception::EdgeMethod method, sim::EdgeBenchSeed seed,
                                    double rim_reflectance = -1) {
  sim::EdgeBenchOptions options;
  options.methods = {method};
  options.seed = seed;
  if (rim_reflectance >= 0) {
    perception::TargetSpec coated;
    for (const sim::LabeledImage& im : cycles_set().images)
      if (im.target) {
        coated = *im.target;
        break;
      }
    coated.rim_reflectance = rim_reflectance;
    options.target = coated;
  }
  return sim::run_edge_bench(cycles_set(), options);
}

const std::vector<sim::ImageResult>& area_from_tags() {
  static const auto r = bench(perception::EdgeMethod::area, sim::EdgeBenchSeed::tags);
  return r;
}
const std::vector<sim::ImageResult>& area_from_truth() {
  static const auto r = bench(perception::EdgeMethod::area, sim::EdgeBenchSeed::truth);
  return r;
}
/// From the truth, told of a rim reflectance of 0.3 (CoatedRim).
const std::vector<sim::ImageResult>& coated_from_truth() {
  static const auto r = bench(perception::EdgeMethod::area, sim::EdgeBenchSeed::truth, 0.3);
  return r;
}
const std::vector<sim::ImageResult>& model_from_tags() {
  static const auto r = bench(perception::EdgeMethod::model, sim::EdgeBenchSeed::tags);
  return r;
}

}  // namespace

TEST(PathTracedSet, IsTheShippedSet) {
  // 94 images: 91 with the target (90 of them detectable: both edges at least half
  // visible), 3 with robots only.
  EXPECT_EQ(cycles_set().images.size(), 94u);
  EXPECT_EQ(figures(area_from_truth()).detectable, 90);
}

TEST(PathTracedSet, EdgesFromTheTruthAsToday) {
  // Measured when the set was made: 80 of 90 views, line RMS 0.305 px, bias -0.136 px
  // (inward: see the next test), beta RMS 7.6e-4 rad.
  const Figures f = figures(area_from_truth());
  EXPECT_GE(f.detected, 80);
  EXPECT_LE(f.lines.rms, 0.33);
  EXPECT_LE(std::abs(f.lines.bias), 0.15);
}

TEST(PathTracedSet, ADielectricsFresnelRimIsWhatPullsTheEdgesInward) {
  // A principled BSDF's specular layer (F0 = 0.04) reflects the environment more and more
  // towards grazing incidence: the side's last pixels take the background's brightness,
  // and a matte edge model puts the silhouette inside. Told of a rim reflectance of 0.3
  // (CoatedRim), the same views measure with half the bias: -0.069 px, RMS 0.266 px.
  const Figures matte = figures(area_from_truth()), rim = figures(coated_from_truth());
  EXPECT_LT(matte.lines.bias, -0.10);
  EXPECT_GT(rim.lines.bias, matte.lines.bias + 0.04);
  EXPECT_LT(rim.lines.rms, matte.lines.rms);
}

TEST(PathTracedSet, AcquiredFromTheTagsAsTodayAndNeverFalse) {
  // As the loop acquires, each view on its own: 72 of 90 measured (the targets ask 95%),
  // RMS 0.266 px; the robots-only views and every other view give no false bearing. Four
  // of the 72 (4.5, 12, 14 and 16 m) are acquired from their outline since a candidate is
  // placed again at its width's range, a rim may show in a colour channel only and the top
  // is reached to within two rows (68 before).
  const Figures f = figures(area_from_tags());
  EXPECT_GE(f.detected, 72);
  EXPECT_EQ(f.false_detections, 0);
  EXPECT_LE(f.lines.rms, 0.30);
}

TEST(PathTracedSet, ThePhysicalEdgeModelTakesMostOfTheRimsBiasOut) {
  // EdgeMethod::model reads the side's shading near the limb as a + b sqrt(x) + c x through
  // a PSF fitted per edge, where the area method's flat or linear flanks read the rim's
  // steep shading as part of the transition. From the tags, on the 70 views both measure
  // (139 edges): bias -0.036 px against -0.107, RMS 0.195 px against 0.252. All its views:
  // 75 of 90 measured, RMS 0.224 px, bias -0.047 px, none false.
  const std::vector<sim::ImageResult>& area = area_from_tags();
  const std::vector<sim::ImageResult>& model = model_from_tags();
  ASSERT_EQ(area.size(), model.size());
  std::vector<double> a, m;
  for (std::size_t k = 0; k < area.size(); ++k) {
    ASSERT_EQ(area[k].image, model[k].image);
    if (!area[k].valid || !model[k].valid) continue;
    for (auto side : {&sim::ImageResult::error_left_px, &sim::ImageResult::error_right_px})
      if (!std::isnan(area[k].*side) && !std::isnan(model[k].*side))
        a.push_back(area[k].*side), m.push_back(model[k].*side);
  }
  const sim::BenchErrorStats sa = sim::error_stats(a), sm = sim::error_stats(m);
  EXPECT_GE(sm.n, 130);
  EXPECT_LT(std::abs(sm.bias), 0.5 * std::abs(sa.bias));
  EXPECT_LT(sm.rms, 0.9 * sa.rms);
  const Figures f = figures(model);
  EXPECT_GE(f.detected, 75);
  EXPECT_EQ(f.false_detections, 0);
  EXPECT_LE(f.lines.rms, 0.25);
  EXPECT_LE(std::abs(f.lines.bias), 0.07);
}
