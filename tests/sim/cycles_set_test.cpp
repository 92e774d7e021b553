// The shipped path-traced set (datasets/image_sets/cycles_physical, Blender Cycles through
// tools/cycles/make_cycles_set.py): the project's geometry and truth, physical light. Each
// test asserts what perception achieves there today, so that a change shows; the issue's
// targets (0.05 px RMS, 0.02 px bias, 95% measured from the tags) are not met yet, and the
// figures below say by how much.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "enclose/io/image_files.hpp"
#include "enclose/perception/target.hpp"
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
const std::vector<sim::ImageResult>& model_from_truth() {
  static const auto r = bench(perception::EdgeMethod::model, sim::EdgeBenchSeed::truth);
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
  // Measured when the set was made with its silhouette bands at 2048 samples (December
  // 2026): 81 of 90 views, line RMS 0.218 px, bias -0.076 px (inward: see the next test),
  // beta RMS 6.5e-4 rad. At 128 samples throughout it was 80, 0.305 and -0.136: the path
  // tracer's own noise at the edges moved them by 0.046 px a render, and inward on the whole.
  // Since each measured line is the world vertical through its rows and a JPEG view's
  // colour is not read (next tests): 80 of 90, RMS 0.209 px, bias -0.066 px, beta RMS
  // 5.1e-4 rad (the view lost, 000079.jpg at 24 m, was measured on its half-resolution
  // colour, -0.34 and +0.51 px off by the model method).
  const Figures f = figures(area_from_truth());
  EXPECT_GE(f.detected, 80);
  EXPECT_LE(f.lines.rms, 0.23);
  EXPECT_LE(std::abs(f.lines.bias), 0.08);
}

TEST(PathTracedSet, EachLineIsTheWorldVerticalThroughItsRowsWhichHalvesBetasError) {
  // A silhouette's generator is vertical in the world: where the camera's attitude is known
  // only the line's position is measured, through its rows' weighted centroid, not its
  // lean as well. From the tags, area: beta RMS 1.1e-3 -> 5.1e-4 rad; model 6.4e-4 ->
  // 3.5e-4 (the lines' own RMS 0.207 -> 0.210 and 0.173 -> 0.155 px).
  std::vector<double> beta_area, beta_model;
  for (const sim::ImageResult& r : area_from_tags())
    if (!std::isnan(r.error_beta)) beta_area.push_back(r.error_beta);
  for (const sim::ImageResult& r : model_from_tags())
    if (!std::isnan(r.error_beta)) beta_model.push_back(r.error_beta);
  EXPECT_GE(beta_area.size(), 76u);
  EXPECT_LE(sim::error_stats(beta_area).rms, 6.5e-4);
  EXPECT_LE(sim::error_stats(beta_model).rms, 4.5e-4);
}

TEST(PathTracedSet, WhetherAnEdgeGoesOnPastTheTopIsAskedOfFlatFlanks) {
  // A dim sensor's view at 2.5 m (000065.png, sky noise 7 grey levels): past the right
  // limb's top the edge model's free shading terms fit steps of 3-5 sigmas into the flat
  // sky, and 16 of 39 rows lined up by chance: `edges_run_on` once its lines were upright.
  // The run-on test reads rows with the area method, whose flanks must be flat.
  int seen = 0;
  for (const sim::ImageResult& r : model_from_tags()) {
    const std::string& file = cycles_set().images[r.image].file;
    if (file.size() >= 10 && file.compare(file.size() - 10, 10, "000065.png") == 0) {
      ++seen;
      EXPECT_TRUE(r.valid) << perception::to_string(r.status);
      EXPECT_LT(std::abs(r.error_left_px), 0.3);
      EXPECT_LT(std::abs(r.error_right_px), 0.3);
    }
  }
  EXPECT_EQ(seen, 1);
}

TEST(PathTracedSet, OnAJpegViewNoLineComesFromItsHalfResolutionColour) {
  // JPEG codes colour at half grey's resolution (4:2:0). On a 12 m overcast view
  // (000077.jpg, green satin against a grey sky) grey's left line is short, and the
  // shading-free plane, made from the colour, gave one 1.0 px inside the limb (model
  // method, from the truth). Read as the lossy frame it is, no colour plane is used.
  const sim::LabeledImage* view = nullptr;
  for (const sim::LabeledImage& im : cycles_set().images)
    if (im.file.size() >= 10 && im.file.compare(im.file.size() - 10, 10, "000077.jpg") == 0) view = &im;
  ASSERT_NE(view, nullptr);
  bool lossy = false;
  perception::Frame frame;
  frame.image = io::read_image(view->file, &lossy);
  frame.pose = view->pose;
  ASSERT_TRUE(lossy);
  perception::TargetGeometry g;
  g.axis_xy = view->target_center_W - view->position_W.head<2>();
  g.z_bottom = -view->position_W.z();
  g.z_top = view->target->height - view->position_W.z();
  auto measure = [&](bool told_lossy) {
    perception::PerceptionOptions o;
    o.edges.method = perception::EdgeMethod::model;
    o.edges.transfer = view->transfer;
    perception::TargetPerception perceive(view->camera, *view->target, o);
    frame.lossy = told_lossy;
    return perceive.process_with_prior(frame, g);
  };
  const perception::Measurement as_lossy = measure(true), as_lossless = measure(false);
  ASSERT_TRUE(as_lossy.valid);
  EXPECT_EQ(as_lossy.left.channel, -1);
  EXPECT_EQ(as_lossy.right.channel, -1);
  // The same pixels, told lossless, take the colour plane's line on the left.
  ASSERT_TRUE(as_lossless.valid);
  EXPECT_EQ(as_lossless.left.channel, perception::kShadingFreeChannel);
}

TEST(PathTracedSet, BothEdgesErrInwardWhichOurOwnShadersCoatModelDoesNotMend) {
  // Both edges err inward (left -0.071 px, right -0.080 px from the truth): no camera
  // misalignment, which would move them oppositely. A principled BSDF's specular layer
  // reflects more of the environment towards grazing incidence, so the side's last pixels
  // take the background's brightness. The coat model (CoatedRim: a clear coat's rim from
  // the Fresnel equations, a dielectric of index 1.5) does not mend it: told of a rim
  // reflectance of 0.3, bias -0.063 px and RMS 0.231 px on the whole set against the
  // matte reading's -0.066 and 0.209 (at 1, +0.224 and 0.328). A principled BSDF's rim is
  // not a coat mixed over a Lambertian body, and the set's labels claim no finish. (With
  // Schlick's rim, the project's shader's until December 2026: -0.061 and 0.271.)
  const std::vector<sim::ImageResult>& rs = area_from_truth();
  std::vector<double> left, right;
  for (const sim::ImageResult& r : rs) {
    if (!std::isnan(r.error_left_px)) left.push_back(r.error_left_px);
    if (!std::isnan(r.error_right_px)) right.push_back(r.error_right_px);
  }
  EXPECT_LT(sim::error_stats(left).bias, -0.04);
  EXPECT_LT(sim::error_stats(right).bias, -0.04);
  const Figures matte = figures(rs), rim = figures(coated_from_truth());
  EXPECT_LT(rim.lines.bias, -0.04);
  EXPECT_GT(rim.lines.rms, matte.lines.rms);
}

TEST(PathTracedSet, AcquiredFromTheTagsAsTodayAndNeverFalse) {
  // As the loop acquires, each view on its own: 76 of 90 measured (the targets ask 95%),
  // RMS 0.207 px, bias -0.075 px; the robots-only views and every other view give no false
  // bearing. Six of the 76 (4.5, 9, 12, 14 and twice 16 m) are acquired from their outline;
  // a backlit 16 m view whose edges stop 4-5 rows above the foot, since edges that fade out
  // there (no step across the line below their last rows) reach the bottom, and a backlit
  // 9 m one whose edges stop at the horizon (below). Two (6 and 12 m) by the outline at
  // their small tag's range (next test but one).
  const Figures f = figures(area_from_tags());
  EXPECT_GE(f.detected, 76);
  EXPECT_EQ(f.false_detections, 0);
  EXPECT_LE(f.lines.rms, 0.23);
}

namespace {

/// The view `file` measured from the tags by both methods, each line within `max_error_px`.
void expect_measured_from_the_tags(const std::string& file, double max_error_px) {
  for (const std::vector<sim::ImageResult>* rs : {&area_from_tags(), &model_from_tags()}) {
    int seen = 0;
    for (const sim::ImageResult& r : *rs) {
      if (cycles_set().images[r.image].file.find(file) == std::string::npos) continue;
      ++seen;
      EXPECT_TRUE(r.valid) << file << ": " << perception::to_string(r.status);
      for (double e : {r.error_left_px, r.error_right_px}) EXPECT_LT(std::abs(e), max_error_px) << file;
    }
    EXPECT_EQ(seen, 1) << file;
  }
}

}  // namespace

TEST(PathTracedSet, ASideAsDarkAsTheGroundShowsNoEdgeBelowTheHorizonAndIsStillAcquired) {
  // Backlit at 9 m from 0.35 m: the dark side meets the bright sky above the horizon and a
  // ground as dark as itself below it, so both edges end at the horizon, 29% of the side
  // above the foot; the tags (1.3 px a cell) are too small to read. Edges that end at the
  // horizon and fade out below it reach the bottom (reaches_both_ends); before, the view
  // was refused as no_target_tag.
  expect_measured_from_the_tags("000032.png", 0.3);
}

TEST(PathTracedSet, ATagReadOnlyWhenEnlargedPlacesTheOutlineSearchAtItsRange) {
  // 6 m, a daylight sensor's noise, JPEG q90: the one tag in view (18 px, 2.3 px a cell)
  // is read only by the fine look (TagDetector::fine_look, after the full read found none),
  // and its pose, turned about the vertical as a small face-on tag's is, put the
  // silhouette outside the first pass (too_occluded). The outline candidates at the tag's
  // range with the tag between their lines are measured through the check stage and the
  // outline acquisition's tests instead (TargetPerception::silhouette_around_tags), with
  // the foot where the tag's centre puts it. Before both: no_target_tag. (A 12 m view,
  // 000009.png, whose 9 px tag the full read reads, is gained by the area method the same
  // way: too_occluded before.)
  expect_measured_from_the_tags("000075.jpg", 0.2);
}

namespace {

/// The line errors of the views both results measured: (area's, the model's).
std::pair<sim::BenchErrorStats, sim::BenchErrorStats> on_shared_views(const std::vector<sim::ImageResult>& area,
                                                                      const std::vector<sim::ImageResult>& model) {
  EXPECT_EQ(area.size(), model.size());
  std::vector<double> a, m;
  for (std::size_t k = 0; k < std::min(area.size(), model.size()); ++k) {
    EXPECT_EQ(area[k].image, model[k].image);
    if (!area[k].valid || !model[k].valid) continue;
    for (auto side : {&sim::ImageResult::error_left_px, &sim::ImageResult::error_right_px})
      if (!std::isnan(area[k].*side) && !std::isnan(model[k].*side))
        a.push_back(area[k].*side), m.push_back(model[k].*side);
  }
  return {sim::error_stats(a), sim::error_stats(m)};
}

}  // namespace

TEST(PathTracedSet, ThePhysicalEdgeModelTakesMostOfTheRimsBiasOut) {
  // EdgeMethod::model reads the side's shading near the limb as a + b sqrt(x) + c x through
  // one PSF fitted to both edges, where the area method's flat or linear flanks read the
  // rim's steep shading as part of the transition. On the views both measure, from the
  // truth (161 edges): bias -0.028 px against -0.066, RMS 0.154 px against 0.209; from the
  // tags (153 edges): -0.033 against -0.077, RMS 0.139 against 0.210.
  const auto [truth_area, truth_model] = on_shared_views(area_from_truth(), model_from_truth());
  EXPECT_GE(truth_model.n, 150);
  EXPECT_LT(std::abs(truth_model.bias), 0.5 * std::abs(truth_area.bias));
  EXPECT_LT(truth_model.rms, 0.9 * truth_area.rms);
  const auto [tags_area, tags_model] = on_shared_views(area_from_tags(), model_from_tags());
  EXPECT_GE(tags_model.n, 130);
  EXPECT_LT(std::abs(tags_model.bias), 0.6 * std::abs(tags_area.bias));
  EXPECT_LT(tags_model.rms, 0.75 * tags_area.rms);
  // All its views from the tags: 81 of 90 measured, RMS 0.138 px, bias -0.026 px, none
  // false (0.155 and -0.031 with a PSF per edge, the optics' PSFs alone; 82, 0.219 and
  // -0.046 before JPEG views' colour was left unread: the view lost,
  // 000079.jpg, was -0.34 and +1.58 px off on it). (Before its outline candidates were
  // measured with the upright prior, it took a tag's border and a line 2 px inside the
  // limb on a 10 m overcast view, 000070.png, for a target at 28 m.)
  const Figures f = figures(model_from_tags());
  EXPECT_GE(f.detected, 81);
  EXPECT_EQ(f.false_detections, 0);
  EXPECT_LE(f.lines.rms, 0.15);
  EXPECT_LE(std::abs(f.lines.bias), 0.035);
}

TEST(PathTracedSet, ARobotsEdgeBesideTheSideIsNotTakenWithTheSidesOwnRows) {
  // Robots stand beside the target's lower half, their edges 3-7 px outside its
  // silhouette (4 and 8 m). With the line free, the model method took the robot's rows
  // and the side's upper rows as one leaning line: +2.51 and +1.78 px outward, status
  // ok. Chosen among the lines upright in the world (EdgeSearch::vertical_vanishing), the
  // fit keeps to the side's rows or the view is refused as too occluded.
  int views = 0;
  for (const std::vector<sim::ImageResult>* rs : {&model_from_truth(), &model_from_tags(), &area_from_truth()})
    for (const sim::ImageResult& r : *rs) {
      const nlohmann::json& params = cycles_set().images[r.image].params;
      if (!params.contains("robots_in_view") || params["robots_in_view"].get<int>() == 0 || !r.valid) continue;
      ++views;
      for (double e : {r.error_left_px, r.error_right_px}) {
        if (std::isnan(e)) continue;
        EXPECT_LT(e, 0.5) << cycles_set().images[r.image].file;
      }
    }
  EXPECT_GE(views, 2);
}

TEST(PathTracedSet, TheReportSaysWhyEachViewWentUnmeasured) {
  // The edge benchmark's summary counts the unmeasured views by status: every detectable
  // view not measured once, the robots-only view among the images without the target. A
  // look-alike refused from its outline says why (here a robot's lines run on past the
  // target's height: edges_run_on); no_target_tag is left for views where no pair of lines
  // was found.
  const sim::MethodSummary s = sim::summarize(cycles_set(), area_from_tags(), perception::EdgeMethod::area);
  int unmeasured = 0, outline_refusals = 0;
  for (const auto& [status, count] : s.unmeasured.at("detectable")) {
    unmeasured += count;
    if (status == "ends_missing" || status == "rims_missing" || status == "edges_run_on") outline_refusals += count;
  }
  EXPECT_EQ(unmeasured, s.all.detectable - s.all.detected);
  EXPECT_GE(outline_refusals, 4);  // measured: 5 ends_missing, 1 rims_missing
  EXPECT_EQ(s.unmeasured.at("no target").at("edges_run_on"), 1);
  const std::string md = sim::markdown_report(cycles_set(), {s}, {});
  EXPECT_NE(md.find("## Views not measured, by status"), std::string::npos);
  EXPECT_NE(md.find("| area | no target | edges_run_on | 1 |"), std::string::npos);
}
