// Perception against ground truth: accuracy on the shipped image set, tag-based
// identification with look-alike robots in view, the reasons for invalid
// measurements and tracking without tags on rendered views, and the edge-bench CLI.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "enclose/io/image_files.hpp"
#include "enclose/perception/image.hpp"
#include "enclose/perception/target.hpp"
#include "enclose/render/ground_truth.hpp"
#include "enclose/render/renderer.hpp"
#include "enclose/render/world.hpp"
#include "enclose/sim/edge_bench.hpp"
#include "cli_runner.hpp"

namespace fs = std::filesystem;
using namespace enclose;

namespace {

const std::string kShippedSet = std::string(ENCLOSE_SOURCE_DIR) + "/datasets/image_sets/edges_small";

std::vector<double> line_errors(const sim::ImageSet& set, const std::vector<sim::ImageResult>& rs,
                                const std::function<bool(const sim::LabeledImage&)>& keep, bool beta = false) {
  std::vector<double> e;
  for (const sim::ImageResult& r : rs) {
    if (!keep(set.images[r.image])) continue;
    if (beta) {
      e.push_back(r.error_beta);
    } else {
      e.push_back(r.error_left_px);
      e.push_back(r.error_right_px);
    }
  }
  return e;
}

double param(const sim::LabeledImage& im, const char* key) { return im.params.value(key, -1.0); }

class ShippedSet : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    set_ = new sim::ImageSet(sim::read_image_set(kShippedSet));
    sim::EdgeBenchOptions truth;
    truth.seed = sim::EdgeBenchSeed::truth;
    truth.methods = {perception::EdgeMethod::area};
    truth_seeded_ = new std::vector<sim::ImageResult>(sim::run_edge_bench(*set_, truth));
    sim::EdgeBenchOptions tags;
    tags_seeded_ = new std::vector<sim::ImageResult>(sim::run_edge_bench(*set_, tags));
  }
  static void TearDownTestSuite() {
    delete set_;
    delete truth_seeded_;
    delete tags_seeded_;
  }
  static sim::ImageSet* set_;
  static std::vector<sim::ImageResult>* truth_seeded_;
  static std::vector<sim::ImageResult>* tags_seeded_;
};
sim::ImageSet* ShippedSet::set_ = nullptr;
std::vector<sim::ImageResult>* ShippedSet::truth_seeded_ = nullptr;
std::vector<sim::ImageResult>* ShippedSet::tags_seeded_ = nullptr;

}  // namespace

TEST_F(ShippedSet, NoiseFreeTangentLinesWithinTheTargets) {
  // The `distance` group: noise-free, 2.2 to 11 m, the target anywhere across the image.
  auto clean = [](const sim::LabeledImage& im) { return im.group == "distance"; };
  const sim::BenchErrorStats line = sim::error_stats(line_errors(*set_, *truth_seeded_, clean));
  EXPECT_GE(line.n, 20);
  EXPECT_LE(line.rms, 0.05);
  EXPECT_LE(std::abs(line.bias), 0.02);
  const sim::BenchErrorStats beta = sim::error_stats(line_errors(*set_, *truth_seeded_, clean, true));
  EXPECT_GE(beta.n, 10);
  EXPECT_LE(beta.rms, 2e-4);
}

TEST_F(ShippedSet, NoisyBlurredTangentLinesWithinTheTarget) {
  auto noisy = [](const sim::LabeledImage& im) { return param(im, "noise") == 0.02 && param(im, "blur") == 1.0; };
  const sim::BenchErrorStats line = sim::error_stats(line_errors(*set_, *truth_seeded_, noisy));
  EXPECT_EQ(line.n, 4);  // two images, two edges
  // Measured 0.062 px RMS, bias +0.041 px; before the limb model was kept to sharp edges
  // (a blurred transition's second mixed pixel), 0.07-0.13 px RMS. Before the rows were
  // weighed by contrast, 0.044 px RMS and +0.024 px: the rows against the ground pulled
  // these two lines back from the sky rows' outward pull under noise. Four edges are too
  // few to pin a bias (one edge's noise moves it by 0.05 px): FindEdge's many-seed test
  // holds the issue's 0.03 px bound on the noise's mean effect.
  EXPECT_LE(line.rms, 0.10);
  EXPECT_LE(std::abs(line.bias), 0.05);
}

TEST_F(ShippedSet, RobotsAreNeverTakenForTheTarget) {
  // Robots only: no bearing, and the status says why: no_target_tag where no pair of
  // lines was found, else why the strongest look-alike was refused (a robot is shorter
  // than the target at the range its width gives: ends_missing).
  using perception::MeasurementStatus;
  const std::set<MeasurementStatus> reasons{MeasurementStatus::no_target_tag, MeasurementStatus::ends_missing,
                                            MeasurementStatus::edges_run_on,  MeasurementStatus::wrong_identity,
                                            MeasurementStatus::not_vertical,  MeasurementStatus::width_mismatch,
                                            MeasurementStatus::rims_missing};
  int negatives = 0, distractor_hits = 0, refused_look_alikes = 0;
  for (const sim::ImageResult& r : *tags_seeded_) {
    const sim::LabeledImage& im = set_->images[r.image];
    EXPECT_FALSE(r.false_detection) << im.file << " " << perception::to_string(r.method);
    if (!im.target_present) {
      ++negatives;
      EXPECT_FALSE(r.valid) << im.file;
      EXPECT_TRUE(reasons.count(r.status)) << im.file << ": " << perception::to_string(r.status);
      refused_look_alikes += r.status != MeasurementStatus::no_target_tag;
    }
    if (im.group == "distractors" && r.valid) ++distractor_hits;
  }
  EXPECT_EQ(negatives, 9);        // 3 robots-only images x 3 methods
  EXPECT_EQ(distractor_hits, 6);  // the target among 3 look-alike robots, found every time
  // Measured: all 9 ends_missing (a robot's outline fits the target's width at a range
  // where the target would be taller).
  EXPECT_GE(refused_look_alikes, 6);
}

TEST_F(ShippedSet, TagsIdentifyTheTargetWhereTheyAreReadable) {
  int readable = 0, found = 0;
  for (const sim::ImageResult& r : *tags_seeded_) {
    const sim::LabeledImage& im = set_->images[r.image];
    if (r.method != perception::EdgeMethod::area || !r.detectable || im.target_tags_visible.empty()) continue;
    if (param(im, "distance") > 7) continue;  // 11 m: a 0.3 m tag is under 9 px wide
    ++readable;
    found += r.status != perception::MeasurementStatus::no_target_tag;  // identified (edges aside)
  }
  EXPECT_GE(readable, 20);
  EXPECT_EQ(found, readable);
}

TEST_F(ShippedSet, AnOccludingRobotsTagKeepsItsRowsOutOfTheEdgeSearch) {
  // Robots in front of the target carry their tags lower than the target's: acquisition
  // reads the target's tag band, then the target's region for such tags, whose rows cross
  // the robot's own edge. Missing one put a line 0.78 px off.
  std::vector<double> e;
  for (const sim::ImageResult& r : *tags_seeded_)
    if (set_->images[r.image].group == "occluded" && r.method == perception::EdgeMethod::area)
      e.insert(e.end(), {r.error_left_px, r.error_right_px});
  const sim::BenchErrorStats line = sim::error_stats(e);
  EXPECT_GE(line.n, 4);
  EXPECT_LE(line.max, 0.019);  // measured 0.00995 px
}

TEST(Tags, DetectedCornersMatchTheShippedTruth) {
  // Golden data: libapriltag on the noise-free shipped images against the renderer's
  // analytic corners (labels order TL, TR, BR, BL; libapriltag's p[0..3] BL, BR, TR, TL).
  std::ifstream in(kShippedSet + "/labels.jsonl");
  std::string line;
  std::getline(in, line);
  perception::TagDetector detector;
  double sum_x = 0, sum_y = 0, sum2 = 0;
  int corners = 0;
  while (std::getline(in, line)) {
    const nlohmann::json j = nlohmann::json::parse(line);
    if (j["params"]["noise"].get<double>() > 0 || j["params"]["blur"].get<double>() > 0) continue;
    const cv::Mat gray = perception::as_gray8(io::read_image(kShippedSet + "/" + j["file"].get<std::string>()), "img");
    const std::vector<perception::TagDetection> found = detector.detect(gray);
    for (const nlohmann::json& t : j["truth"]["tags"])
      for (const perception::TagDetection& d : found) {
        if (d.id != t["id"].get<int>()) continue;
        for (int k = 0; k < 4; ++k) {
          const double ex = d.corners_px[3 - k].x() - t["corners_px"][k][0].get<double>();
          const double ey = d.corners_px[3 - k].y() - t["corners_px"][k][1].get<double>();
          sum_x += ex;
          sum_y += ey;
          sum2 += ex * ex + ey * ey;
          ++corners;
        }
      }
  }
  ASSERT_GE(corners, 150);
  // Measured: mean (-0.05, -0.08) px, RMS 0.26 px; without the half-pixel shift to
  // OpenCV's convention the mean would be about +0.45 px.
  EXPECT_LT(std::abs(sum_x / corners), 0.15);
  EXPECT_LT(std::abs(sum_y / corners), 0.15);
  EXPECT_LT(std::sqrt(sum2 / corners), 0.4);
}

namespace {

struct View {
  render::World world;
  render::CameraMount mount;
  double pan = 0;
  render::Scene scene() const { return render::camera_view(world, 0, mount, pan); }
};

View basic_view(double distance) {
  View v;
  v.world.robot_poses = {{distance, 0.0, M_PI}};
  v.world.sensor_offset = 0.0;
  v.mount.model.intrinsics = perception::Intrinsics::from_horizontal_fov(640, 480, M_PI / 2);
  v.pan = render::pan_towards_target(v.world, 0);
  return v;
}

perception::Frame frame_of(render::Renderer& r, const View& v, double t = 0) {
  const render::Scene s = v.scene();
  cv::Mat gray;
  cv::cvtColor(r.render(s), gray, cv::COLOR_BGR2GRAY);
  perception::Frame f;
  f.image = gray;
  f.time = t;
  f.pose = {v.world.robot_poses[0].z() + v.pan, v.mount.tilt, true};
  return f;
}

}  // namespace

TEST(Perception, AFarTargetIsAcquiredFromItsSilhouetteAndARobotIsNot) {
  render::Renderer r;
  View v = basic_view(22.0);  // 29 px wide: its 0.3 m tags are 4 px, unreadable
  v.pan += 0.1;
  perception::Frame f = frame_of(r, v);
  f.pose.height = v.mount.height;
  perception::TargetPerception p(v.mount.model, perception::TargetSpec{});
  const perception::Measurement m = p.process(f);
  ASSERT_TRUE(m.valid) << perception::to_string(m.status);
  EXPECT_TRUE(m.from_silhouette);
  const render::GroundTruth truth = render::compute_ground_truth(v.scene());
  EXPECT_NEAR(std::remainder(m.phi - truth.phi_W, 2 * M_PI), 0.0, 2e-4);
  // Measured -5.2e-5 rad (phi -1.5e-4): 10 and 5 of 15 rows; on the right edge a tag
  // takes the middle rows and the ground below the horizon is within 13 grey levels of
  // the side, whose points sit 0.5 px off and are dropped. Before the rows' weights, the
  // rim margin for a far target's few rows and the two-edge height check: -5.8e-4 rad.
  EXPECT_NEAR(m.beta, truth.beta, 2e-4);
  EXPECT_TRUE(p.tracking());  // the next frame follows it
  // Without the camera's height there is no ground to stand the silhouette on.
  perception::TargetPerception q(v.mount.model, perception::TargetSpec{});
  f.pose.height = -1;
  EXPECT_EQ(q.process(f).status, perception::MeasurementStatus::no_target_tag);

  // Robots only, near and far (a robot 4 m away is as wide as the target at 22 m).
  View robots = basic_view(6.0);
  robots.world.target_present = false;
  for (double d : {2.5, 4.0, 7.0}) robots.world.robot_poses.emplace_back(6.0 - d, 0.12 * d, 0.4 * d);
  robots.pan = 0.0;
  perception::Frame g = frame_of(r, robots);
  g.pose.height = robots.mount.height;
  perception::TargetPerception none(robots.mount.model, perception::TargetSpec{});
  EXPECT_FALSE(none.process(g).valid);
}

TEST(Perception, AcquiringReadsTagsOnlyWhereTheTargetsCanBeAndFindsThemAll) {
  // With the camera's height known, acquisition reads only the rows where the target's
  // tag band can appear (PerceptionOptions::tag_search_min_distance out to the horizon).
  // Across ranges, mount heights, tilts and places in the view it must find every target
  // tag and give every result that reading the whole image gives.
  render::Renderer r;
  const perception::TargetSpec target;
  auto target_tags = [&](const perception::Measurement& m) {
    std::set<int> ids;
    for (const perception::TagDetection& t : m.tags)
      if (target.tag_ids.count(t.id)) ids.insert(t.id);
    return ids;
  };
  int with_tags = 0, measured = 0, differing_status = 0;
  for (double distance : {1.8, 3.0, 6.0, 10.0})
    for (double height : {0.35, 1.0, 2.2})
      for (double tilt : {-0.3, 0.0, 0.3})
        for (double off_centre : {0.0, 0.45}) {
          View v = basic_view(distance);
          v.mount.height = height;
          v.mount.tilt = tilt;
          v.pan += off_centre;
          perception::Frame f = frame_of(r, v);
          perception::PerceptionOptions options;
          options.acquire_from_silhouette = false;  // tags or nothing, both ways
          perception::TargetPerception whole(v.mount.model, target, options);
          const perception::Measurement a = whole.process(f);  // height unknown: the whole image
          f.pose.height = height;
          perception::TargetPerception band(v.mount.model, target, options);
          const perception::Measurement b = band.process(f);
          const std::string where = "distance " + std::to_string(distance) + " height " + std::to_string(height) +
                                    " tilt " + std::to_string(tilt) + " off centre " + std::to_string(off_centre);
          const std::set<int> ids = target_tags(a);
          with_tags += !ids.empty();
          EXPECT_EQ(target_tags(b), ids) << where;
          // libapriltag's corners depend on where its image starts, even for a tag far inside
          // it: one view read from rows 0, 100, 200 and 320 moves one corner by 0.05, 0.04 and
          // 0.11 px. The measurement comes from the silhouette, which that does not move.
          for (const perception::TagDetection& ta : a.tags)
            for (const perception::TagDetection& tb : b.tags)
              if (ta.id == tb.id && target.tag_ids.count(ta.id)) {
                for (int k = 0; k < 4; ++k) EXPECT_LT((ta.corners_px[k] - tb.corners_px[k]).norm(), 0.2) << where;
              }
          // A view on the edge of a bound may fall either side of it with a hair's move of
          // the corners: one here has 24 against 25 of 81 rows of an edge agreeing, 30% the bound.
          differing_status += b.status != a.status;
          if (!a.valid || !b.valid) continue;
          // The detector's thresholds are tiled from the region's corner: corners may move
          // by a hair.
          EXPECT_NEAR(b.phi, a.phi, 1e-6) << where;
          EXPECT_NEAR(b.beta, a.beta, 1e-6) << where;
          ++measured;
        }
  // Of the 72 views, 21 are measured reading the whole image (the others see the target
  // cut by the border, from above against the ground, or not at all).
  EXPECT_GE(with_tags, 30);
  EXPECT_GE(measured, 18);
  EXPECT_LE(differing_status, 2);
}

TEST(Perception, AnUpsideDownTagPlacesTheTargetOnTheGround) {
  render::Renderer r;
  View v = basic_view(6.0);
  v.world.target.tags.quarter_turns.assign(v.world.target.tags.ids.size(), 2);
  perception::Frame f = frame_of(r, v);
  perception::TargetPerception p(v.mount.model, perception::TargetSpec{});
  const perception::Measurement m = p.process(f);
  ASSERT_TRUE(m.valid) << perception::to_string(m.status);
  EXPECT_FALSE(m.from_silhouette);  // the tags placed it (no camera height given)
  ASSERT_TRUE(p.tracking());
  // The ground is 0.35 m below the camera; a pose from the tag read upright put it 1.2 m too high.
  EXPECT_NEAR(p.track_state().track->z_bottom, -v.mount.height, 0.1);
}

TEST(Perception, MeasuresPhiAndBetaOfARenderedView) {
  render::Renderer r;
  View v = basic_view(3.5);
  v.pan += 0.2;  // the target off centre
  perception::TargetPerception p(v.mount.model, perception::TargetSpec{});
  const perception::Measurement m = p.process(frame_of(r, v));
  ASSERT_TRUE(m.valid) << perception::to_string(m.status);
  const render::GroundTruth truth = render::compute_ground_truth(v.scene());
  EXPECT_NEAR(std::remainder(m.phi - truth.phi_W, 2 * M_PI), 0.0, 2e-4);
  EXPECT_NEAR(m.beta, truth.beta, 2e-4);
  EXPECT_FALSE(m.tracked);
  EXPECT_GT(m.quality, 0.3);
  EXPECT_GT(m.sigma_beta, 0);
  EXPECT_LT(m.sigma_beta, 1e-3);
}

TEST(Perception, ReasonsForInvalidMeasurements) {
  render::Renderer r;
  const perception::TargetSpec target;
  {  // nothing tagged as the target in view
    View v = basic_view(4);
    v.world.target_present = false;
    v.world.robot_poses.push_back({0.0, 0.4, 0.0});
    perception::TargetPerception p(v.mount.model, target);
    EXPECT_EQ(p.process(frame_of(r, v)).status, perception::MeasurementStatus::no_target_tag);
  }
  {  // the target's left edge beyond the image's left border
    View v = basic_view(2.5);
    v.pan -= 0.55;
    perception::TargetPerception p(v.mount.model, target);
    EXPECT_EQ(p.process(frame_of(r, v)).status, perception::MeasurementStatus::cut_by_border);
  }
  {  // a robot right in front of one edge
    View v = basic_view(4);
    const double beta = std::asin(1.0 / 4.0);
    const double a = M_PI + beta;  // direction of p_TL seen from the camera
    const double reach = 1.2;
    v.world.robot_poses.push_back({4 + reach * std::cos(a), reach * std::sin(a), 0.0});
    v.world.robot.height = 1.3;  // as tall as the target: hides the whole edge
    perception::TargetPerception p(v.mount.model, target);
    const perception::Measurement m = p.process(frame_of(r, v));
    EXPECT_FALSE(m.valid);
    EXPECT_EQ(m.status, perception::MeasurementStatus::too_occluded);
  }
  {  // far away: predicted from a prior, too few rows
    View v = basic_view(4);
    perception::TargetPerception p(v.mount.model, target);
    perception::TargetGeometry g;
    g.axis_xy = {-150.0, 0.0};
    EXPECT_EQ(p.process_with_prior(frame_of(r, v), g).status, perception::MeasurementStatus::too_small);
  }
}

// The check stage: lines found where the tags put the target that do not behave as its
// silhouette would are refused, with the reason, and start no track.
TEST(Perception, LinesThatAreNotTheTargetsSilhouetteAreRefusedWithTheReason) {
  render::Renderer r;
  {  // a cylinder with the target's tags, 5% wider: its width puts it 4% nearer than its tags
    View v = basic_view(5);
    v.world.target_radius = 1.05;
    perception::PerceptionOptions strict;
    strict.max_width_range_mismatch = 0.02;
    perception::TargetPerception p(v.mount.model, perception::TargetSpec{}, strict);
    const perception::Measurement m = p.process(frame_of(r, v));
    EXPECT_FALSE(m.valid);
    EXPECT_EQ(m.status, perception::MeasurementStatus::width_mismatch) << perception::to_string(m.status);
    EXPECT_FALSE(p.tracking());
    // The default tolerance, 15%, takes it (a tag's pose places the axis to a few percent).
    perception::TargetPerception lenient(v.mount.model, perception::TargetSpec{});
    EXPECT_TRUE(lenient.process(frame_of(r, v)).valid);
  }
  {  // a pillar with the target's radius and tags, 3 m tall: its edges go on above the target's top
    View v = basic_view(5);
    v.world.target.height = 3.0;
    perception::TargetPerception p(v.mount.model, perception::TargetSpec{});
    const perception::Measurement m = p.process(frame_of(r, v));
    EXPECT_FALSE(m.valid);
    EXPECT_EQ(m.status, perception::MeasurementStatus::edges_run_on) << perception::to_string(m.status);
    EXPECT_FALSE(p.tracking());
  }
  {  // the camera's tilt misreported by 0.1 rad: the lines lean in the world it assumes
    View v = basic_view(3);
    v.pan += 0.3;  // the target off centre, where a tilt error leans a vertical
    perception::Frame f = frame_of(r, v);
    f.pose.tilt += 0.1;
    perception::TargetPerception p(v.mount.model, perception::TargetSpec{});
    const perception::Measurement m = p.process(f);
    EXPECT_FALSE(m.valid);
    EXPECT_EQ(m.status, perception::MeasurementStatus::not_vertical) << perception::to_string(m.status);
  }
  {  // and the target itself passes
    View v = basic_view(5);
    perception::TargetPerception p(v.mount.model, perception::TargetSpec{});
    const perception::Measurement m = p.process(frame_of(r, v));
    EXPECT_TRUE(m.valid) << perception::to_string(m.status);
  }
}

TEST(Perception, TrackedTargetGoneIsLostAndALookAlikeIsAWrongIdentity) {
  render::Renderer r;
  View v = basic_view(3.5);
  perception::PerceptionOptions options;
  options.tag_interval = 1000;  // no tag check while tracking
  perception::TargetPerception lost(v.mount.model, perception::TargetSpec{}, options);
  ASSERT_TRUE(lost.process(frame_of(r, v, 0.0)).valid);
  View empty = v;
  empty.world.target_present = false;
  const perception::Measurement m = lost.process(frame_of(r, empty, 1 / 30.0));
  EXPECT_TRUE(m.tracked);
  EXPECT_EQ(m.status, perception::MeasurementStatus::target_lost);

  // A robot that looks exactly like the target (same size, tags where the target's
  // are) but carries robot tag ids, standing where the tracked target was.
  options.tag_interval = 1;
  perception::TargetPerception fooled(v.mount.model, perception::TargetSpec{}, options);
  ASSERT_TRUE(fooled.process(frame_of(r, v, 0.0)).valid);
  View look_alike = v;
  look_alike.world.target_present = false;
  look_alike.world.robot.radius = 1.0;
  look_alike.world.robot.height = 1.2;
  look_alike.world.robot.tag_size = 0.3;
  look_alike.world.robot.tag_center_height = 0.6;
  look_alike.world.robot_poses.push_back({0.0, 0.0, 0.0});
  EXPECT_EQ(fooled.process(frame_of(r, look_alike, 1 / 30.0)).status, perception::MeasurementStatus::wrong_identity);
  EXPECT_FALSE(fooled.tracking());
}

TEST(Perception, FollowsTheTargetWhenNoTagIsReadable) {
  render::Renderer r;
  View v = basic_view(3.5);
  perception::PerceptionOptions options;
  options.tag_interval = 1;  // tags every frame, so their absence is seen
  perception::TargetPerception p(v.mount.model, perception::TargetSpec{}, options);
  ASSERT_TRUE(p.process(frame_of(r, v, 0.0)).valid);
  // The tags turned away: the ring is rotated so that the camera looks between two tags,
  // then every tag removed from the view.
  v.world.target.tags.ids.clear();
  v.world.robot_poses[0].y() += 0.02;
  const perception::Measurement m = p.process(frame_of(r, v, 1 / 30.0));
  ASSERT_TRUE(m.valid) << perception::to_string(m.status);
  EXPECT_TRUE(m.tracked);
  const render::GroundTruth truth = render::compute_ground_truth(v.scene());
  EXPECT_NEAR(std::remainder(m.phi - truth.phi_W, 2 * M_PI), 0.0, 3e-4);
  EXPECT_NEAR(m.beta, truth.beta, 3e-4);
}

TEST(Perception, TheModelMethodsTrackedFramesReadWithThePsfItsLastTagFrameChose) {
  // The edge model's PSF is chosen on a frame that reads the target's tags and carried by
  // the track to the frames between (TrackState::model_psf). Here the camera's focus goes
  // soft from frame 6 on (a 1.3 px Gaussian filter on the image), a tracked frame: read
  // with the carried PSF its rows are refused, so it chooses its own, and the track
  // carries that one on.
  render::Renderer r;
  View v = basic_view(3.5);
  perception::PerceptionOptions options;
  options.tag_interval = 4;
  options.edges.method = perception::EdgeMethod::model;
  perception::TargetPerception p(v.mount.model, perception::TargetSpec{}, options);
  perception::TrackState track;
  const render::GroundTruth truth = render::compute_ground_truth(v.scene());
  int chosen = -1, sharp_psf = -1, soft_psf = -1, tracked = 0;
  for (int k = 0; k < 14; ++k) {
    perception::Frame f = frame_of(r, v, k / 30.0);
    if (k >= 6) cv::GaussianBlur(f.image, f.image, cv::Size(), 1.3);
    const perception::Measurement m = p.process(f, track);
    ASSERT_TRUE(m.valid) << k << ": " << perception::to_string(m.status);
    EXPECT_NEAR(m.beta, truth.beta, 3e-4) << k;
    ASSERT_GE(m.model_psf, 0) << k;
    EXPECT_EQ(track.model_psf, m.model_psf) << k;
    if (k == 6) { EXPECT_FALSE(m.tags_searched) << "frame 6 is a tracked frame"; }
    if (m.tags_searched || k == 6) {
      chosen = m.model_psf;
      (k < 6 ? sharp_psf : soft_psf) = chosen;
    } else {
      ++tracked;
      EXPECT_EQ(m.model_psf, chosen) << k << ": a tracked frame reads with its tag frame's PSF";
    }
  }
  EXPECT_GE(tracked, 8);
  std::cout << "PSF levels: sharp " << sharp_psf << ", soft " << soft_psf << "\n";
  ASSERT_GE(sharp_psf, 0);
  ASSERT_GE(soft_psf, 0);
  EXPECT_NE(soft_psf, sharp_psf) << "the frame whose focus went soft chose again";
  // Another method reads with no model PSF.
  perception::TargetPerception area(v.mount.model, perception::TargetSpec{}, perception::PerceptionOptions{});
  EXPECT_EQ(area.process(frame_of(r, v)).model_psf, -1);
}

TEST(Perception, TrackedFramesReadTheTargetsTagsAtEveryRangeTheFullImageDoes) {
  // While tracking, a region whose nearest tag is predicted at 28 px or more is read at
  // half resolution (PerceptionOptions::decimated_tags_min_side_px); a smaller one at full
  // resolution. Either way the target's tags must be found, with the corners a
  // full-resolution read gives: from 2.5 m (tags about 60 px) to 9 m (12 px, which half
  // resolution misses here: the test fails with the bound at 1 px).
  render::Renderer r;
  const perception::TagDetector full_resolution;
  for (double distance : {2.5, 3.0, 4.0, 4.5, 5.0, 6.0, 8.0, 9.0}) {
    SCOPED_TRACE("distance " + std::to_string(distance));
    View v = basic_view(distance);
    perception::PerceptionOptions options;
    options.tag_interval = 1;
    perception::TargetPerception p(v.mount.model, perception::TargetSpec{}, options);
    ASSERT_TRUE(p.process(frame_of(r, v, 0.0)).valid);
    v.world.robot_poses[0].y() += 0.02;
    const perception::Frame frame = frame_of(r, v, 1 / 30.0);
    const perception::Measurement m = p.process(frame);
    ASSERT_TRUE(m.valid) << perception::to_string(m.status);
    ASSERT_TRUE(m.tags_searched);
    EXPECT_FALSE(m.tracked);  // the tags placed it
    const std::vector<perception::TagDetection> reference = full_resolution.detect(frame.image);
    int target_tags = 0;
    for (const perception::TagDetection& t : reference) {
      if (t.id >= 100) continue;  // robots' ids
      ++target_tags;
      const auto same = std::find_if(m.tags.begin(), m.tags.end(), [&](const auto& u) { return u.id == t.id; });
      ASSERT_NE(same, m.tags.end()) << "tag " << t.id;
      for (int k = 0; k < 4; ++k) EXPECT_LT((same->corners_px[k] - t.corners_px[k]).norm(), 0.3) << "tag " << t.id;
    }
    EXPECT_GE(target_tags, 1);
  }
  const perception::TagDetector detector;
  const cv::Mat image(64, 64, CV_8UC1, cv::Scalar(128));
  EXPECT_THROW(detector.detect(image, {}, 0.5f), std::invalid_argument);
}

TEST(Perception, ATrackedTargetWhoseTagsMisplaceItIsMeasuredWhereTheTrackPredicts) {
  // A tag's pose can be wrong where the track is right (a small tag seen face-on fixes its
  // turn poorly). Here frame 1's tags are drawn smaller than the target's spec says, so
  // they place it half as far again: its edges are not where they say, but the tags still
  // confirm the target, and the track from frame 0 finds the edges.
  render::Renderer r;
  View v = basic_view(3.5);
  perception::PerceptionOptions options;
  options.tag_interval = 1;
  perception::TargetPerception p(v.mount.model, perception::TargetSpec{}, options);
  ASSERT_TRUE(p.process(frame_of(r, v, 0.0)).valid);
  v.world.target.tags.size = 0.2;
  v.world.robot_poses[0].y() += 0.02;
  const perception::Measurement m = p.process(frame_of(r, v, 1 / 30.0));
  ASSERT_TRUE(m.valid) << perception::to_string(m.status);
  EXPECT_FALSE(m.tracked);  // a target tag was read
  const render::GroundTruth truth = render::compute_ground_truth(v.scene());
  EXPECT_NEAR(std::remainder(m.phi - truth.phi_W, 2 * M_PI), 0.0, 3e-4);
  EXPECT_NEAR(m.beta, truth.beta, 3e-4);
}

TEST(Perception, PlannedReadsGiveTheWholeImagesMeasurement) {
  // Region-of-interest readout: a perceiver fed only the rectangles it planned to read
  // measures exactly what one fed whole images does, tag frames included.
  render::Renderer r;
  View v = basic_view(3.5);
  perception::PerceptionOptions options;
  options.tag_interval = 3;
  perception::TargetPerception whole(v.mount.model, perception::TargetSpec{}, options);
  perception::TargetPerception partial(v.mount.model, perception::TargetSpec{}, options);
  int partial_frames = 0;
  for (int k = 0; k < 12; ++k) {
    const double t = k / 30.0;
    v.world.robot_poses[0].y() = 0.03 * k;  // the view drifts
    const perception::Frame full = frame_of(r, v, t);
    const perception::Measurement a = whole.process(full);
    perception::Frame part = full;
    part.drawn = partial.planned_reads(full.pose, t);
    partial_frames += !part.drawn.empty();
    part.image = r.render_gray(v.scene(), part.drawn);
    perception::Measurement b = partial.process(part);
    if (b.needs_full_frame) b = partial.process(full);
    ASSERT_TRUE(a.valid) << k;
    EXPECT_EQ(a.status, b.status) << k;
    EXPECT_EQ(a.phi, b.phi) << k;
    EXPECT_EQ(a.beta, b.beta) << k;
    EXPECT_EQ(a.tracked, b.tracked) << k;
  }
  EXPECT_EQ(partial_frames, 11);  // all but the first (acquisition on the whole image)

  // Regions that miss what the frame needs: nothing measured, the perceiver untouched.
  perception::TargetPerception p(v.mount.model, perception::TargetSpec{}, options);
  perception::TargetPerception q(v.mount.model, perception::TargetSpec{}, options);
  ASSERT_TRUE(p.process(frame_of(r, v, 0.0)).valid);
  ASSERT_TRUE(q.process(frame_of(r, v, 0.0)).valid);
  perception::Frame next = frame_of(r, v, 1 / 30.0);
  next.drawn = {{0, 0, 1, 1}};
  const perception::Measurement refused = p.process(next);
  EXPECT_TRUE(refused.needs_full_frame);
  EXPECT_FALSE(refused.valid);
  next.drawn.clear();
  const perception::Measurement after = p.process(next), reference = q.process(next);
  EXPECT_EQ(after.phi, reference.phi);
  EXPECT_EQ(after.beta, reference.beta);
  EXPECT_EQ(after.status, reference.status);
}

TEST(Perception, WrongSizedFrameIsRefused) {
  perception::CameraModel cam;
  perception::TargetPerception p(cam, perception::TargetSpec{});
  perception::Frame f;
  f.image = cv::Mat(100, 100, CV_8UC1, cv::Scalar(0));
  try {
    p.process(f);
    FAIL();
  } catch (const std::exception& e) {
    EXPECT_STREQ(e.what(), "frame at t = 0: size = 100x100: must match the calibration's 640x480");
  }
}

using Cli = enclose::testing::CliResult;
using enclose::testing::run_cli;

TEST(EdgeBenchCli, WritesItsReportsAndRefusesBadInput) {
  const fs::path out = fs::temp_directory_path() / ("enclose_eb_" + std::to_string(getpid()));
  fs::remove_all(out);
  const Cli ok =
      run_cli("edge-bench " + kShippedSet + " --edge-method area,canny --no-plots --out '" + out.string() + "'");
  ASSERT_EQ(ok.code, 0) << ok.err;
  for (const char* f : {"results.csv", "summary.json", "report.md"}) EXPECT_TRUE(fs::exists(out / f)) << f;
  std::ifstream js(out / "summary.json");
  const nlohmann::json summary = nlohmann::json::parse(js);
  ASSERT_EQ(summary["methods"].size(), 2u);
  EXPECT_EQ(summary["methods"][0]["method"], "area");
  EXPECT_EQ(summary["methods"][0]["all"]["false_detections"], 0);
  EXPECT_TRUE(summary["methods"][0].contains("by_distance"));
  fs::remove_all(out);

  // --target-tags overrides the labels: with ids no object carries, nothing is the target.
  const Cli other_ids = run_cli("edge-bench " + kShippedSet +
                                " --edge-method area --target-tags 500 --no-plots --out '" + out.string() + "'");
  ASSERT_EQ(other_ids.code, 0) << other_ids.err;
  std::ifstream js2(out / "summary.json");
  const nlohmann::json overridden = nlohmann::json::parse(js2);
  EXPECT_EQ(overridden["methods"][0]["all"]["detected"], 0);
  fs::remove_all(out);

  const Cli bad_method = run_cli("edge-bench " + kShippedSet + " --edge-method sobel --out '" + out.string() + "'");
  EXPECT_EQ(bad_method.code, 2);
  EXPECT_EQ(bad_method.err,
            "enclose: error: --edge-method: edge method = 'sobel': must be canny, gradient, area or model\n");

  const fs::path set = fs::temp_directory_path() / ("enclose_badset_" + std::to_string(getpid()));
  fs::create_directories(set);
  std::ofstream(set / "labels.jsonl") << R"({"format":"enclose-image-set","version":1,"name":"x"})"
                                      << "\n"
                                      << R"({"file":"a.png","camera":{"width":640}})"
                                      << "\n";
  const Cli missing = run_cli("edge-bench '" + set.string() + "' --out '" + out.string() + "'");
  EXPECT_EQ(missing.code, 2);
  EXPECT_EQ(missing.err, "enclose: error: " + (set / "labels.jsonl").string() + ":2: camera.height: missing\n");
  fs::remove_all(set);
  EXPECT_FALSE(fs::exists(out));
}
