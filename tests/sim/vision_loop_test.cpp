// The vision-in-the-loop simulation (render -> perception -> control), headless: a
// short run of the shipped Gazebo vision scenario keeps every true safety constraint
// and converges; injected faults (frames without the target, lost neighbour
// messages, a wrong detection) are survived, counted exactly, and never put a NaN
// into a command.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "enclose/sim/metrics.hpp"
#include "enclose/sim/scenario.hpp"
#include "enclose/sim/simulator.hpp"
#include "enclose/sim/vision_source.hpp"
#include "cli_runner.hpp"
#include "source_paths.hpp"

using namespace enclose;

namespace {

std::string scenario_text(const std::string& extra_measurement_lines, const std::string& name = "paper_gazebo_vision") {
  std::string text = enclose::testing::read_text(enclose::testing::scenario_path(name));
  const std::string anchor = "  link: {latency: 0.033, loss: 0.02}\n";
  const std::size_t at = text.find(anchor);
  EXPECT_NE(at, std::string::npos);
  text.insert(at + anchor.size(), extra_measurement_lines);
  return text;
}

/// Records whether any command was not finite, and the true separation errors.
struct CommandCheck : sim::Observer {
  bool non_finite = false;
  std::vector<double> initial_abs_e_alpha;
  void observe(const sim::Model&, const sim::Snapshot& snap) override {
    if (initial_abs_e_alpha.empty())
      for (const sim::ConstrainedError& a : snap.errors.alpha) initial_abs_e_alpha.push_back(std::abs(a.e));
    for (const control::LawOutput& l : snap.law)
      non_finite |= !std::isfinite(l.v) || !std::isfinite(l.w) || !std::isfinite(l.vhat_dot);
  }
};

struct Run {
  sim::Model model;
  std::unique_ptr<sim::MetricsRecorder> metrics;
  std::unique_ptr<sim::VisionMeasurementSource> source;
  CommandCheck commands;
  sim::State final_state;
  const std::vector<sim::VisionRobotStats>& stats() const { return sim::vision_state(final_state).stats; }
  const sim::LinkState& link() const { return sim::vision_state(final_state).link; }
};

std::unique_ptr<Run> run_vision(const std::string& extra, double duration, double tail,
                                const std::string& name = "paper_gazebo_vision",
                                const std::vector<std::string>& set = {}) {
  auto r = std::make_unique<Run>();
  sim::ScenarioOverrides ov;
  ov.duration = duration;
  ov.set = set;
  r->model = sim::parse_scenario(scenario_text(extra, name), name + ".yaml", ov);
  r->metrics = std::make_unique<sim::MetricsRecorder>(r->model, tail);
  r->source = std::make_unique<sim::VisionMeasurementSource>(r->model);
  sim::ObserverList observers;
  observers.add(*r->metrics);
  observers.add(r->commands);
  r->final_state = sim::simulate(r->model, *r->source, observers);
  return r;
}

}  // namespace

TEST(VisionLoop, ShortRunKeepsSafetyAndConverges) {
  const auto r = run_vision("", 8.0, 2.0);
  EXPECT_FALSE(r->metrics->violated_safety());
  EXPECT_FALSE(r->metrics->violated_precision());
  EXPECT_FALSE(r->commands.non_finite);
  // Converging: every separation error in the last 2 s is below its initial value.
  // Converging as the ideal sampled loop does: the same tail errors to within 0.02 rad.
  sim::Model ideal = r->model;
  ideal.measurement = sim::MeasurementKind::ideal;
  sim::MetricsRecorder ideal_metrics(ideal, 2.0);
  sim::IdealMeasurementSource ideal_source(ideal);
  sim::simulate(ideal, ideal_source, ideal_metrics);
  for (std::size_t i = 0; i < r->metrics->alpha.size(); ++i) {
    const double ideal_tail = ideal_metrics.alpha[i].max_abs_e_tail;
    EXPECT_NEAR(r->metrics->alpha[i].max_abs_e_tail, ideal_tail, 0.02 + 0.15 * ideal_tail) << "pair " << i + 1;
    EXPECT_LT(r->metrics->alpha[i].max_abs_e_tail, r->commands.initial_abs_e_alpha[i]) << "pair " << i + 1;
  }
  for (std::size_t i = 0; i < r->metrics->radial.size(); ++i)
    EXPECT_NEAR(r->metrics->radial[i].max_abs_e_tail, ideal_metrics.radial[i].max_abs_e_tail,
                0.02 + 0.15 * ideal_metrics.radial[i].max_abs_e_tail)
        << "robot " << i + 1;
  // The cameras measured what is there: errors against the truth.
  for (const sim::VisionRobotStats& s : r->stats()) {
    EXPECT_EQ(s.frames, 240);
    EXPECT_GE(s.valid, 200);
    // Measured per robot: beta 4.6e-5 to 1.94e-4 rad RMS, phi 1.09e-3 to 1.19e-3 rad.
    EXPECT_LT(std::sqrt(s.sum2_beta / s.error_samples), 3.8e-4);
    EXPECT_LT(std::sqrt(s.sum2_phi / s.error_samples), 2.3e-3);
  }
}

// Remark 6 through the cameras (camera on the axle, heading loop closed between frames on
// the robot's heading): the first 8 s keep every true constraint and the heading funnel.
TEST(VisionLoop, CameraOnTheAxleKeepsSafetyThroughItsHeadingLoop) {
  const auto r = run_vision("", 8.0, 2.0, "paper_gazebo_d0_vision");
  ASSERT_TRUE(r->model.heading_loop);
  EXPECT_FALSE(r->metrics->violated_safety());
  EXPECT_FALSE(r->metrics->violated_precision());
  EXPECT_FALSE(r->commands.non_finite);
  for (const sim::ErrorStats& h : r->metrics->heading) EXPECT_FALSE(h.violated_precision);
  for (std::size_t i = 0; i + 1 < r->metrics->alpha.size(); ++i)
    EXPECT_LT(r->metrics->alpha[i].max_abs_e_tail, r->commands.initial_abs_e_alpha[i]) << "pair " << i + 1;
}

TEST(VisionLoop, FaultsAreSurvivedAndCounted) {
  const auto r = run_vision(
      "  faults:\n"
      "    - {kind: blind, robot: 2, from: 1.0, to: 1.5}\n"
      "    - {kind: link_down, robot: 3, from: 1.0, to: 2.0}\n"
      "    - {kind: wrong_detection, robot: 1, from: 2.0, to: 2.1, phi_offset: 0.3}\n",
      3.0, 1.0);
  const std::vector<sim::VisionRobotStats>& s = r->stats();
  EXPECT_EQ(s[1].blind_frames, 15);  // 1.0 <= t < 1.5 at 30 Hz
  EXPECT_GE(s[1].held, 15);          // bridged by prediction, not passed on as nothing
  EXPECT_EQ(s[1].unavailable, 0);
  EXPECT_GE(r->link().lost[2], 30);   // the link down for 30 frames, plus random 2% losses
  EXPECT_GE(r->link().stale[2], 20);  // older than the 0.25 s timeout from t = 1.25 s on
  EXPECT_EQ(s[0].wrong_detections, 3);
  EXPECT_GE(s[0].outliers, 3);  // each rejected against the prediction
  EXPECT_FALSE(r->commands.non_finite);
  // When the link returns after 1 s, robot 2's separation error jumps; its command,
  // scaled to the actuator limits, keeps the true constraints.
  EXPECT_FALSE(r->metrics->violated_safety());
}

// A renderer that fails for robot 3 while robot 2's frame is still being perceived on
// the worker thread: the run stops with a RunError naming the robot, and the worker is
// done with the frame's buffers before they go (under ASan a use after free otherwise).
// The fault is set for each robot from 2 to 5 in turn, so that every position of the
// failure in the frame's render/perceive pipeline is taken.
TEST(VisionLoop, ARendererFailingMidFrameStopsTheRunCleanly) {
  for (int robot = 2; robot <= 5; ++robot) {
    const std::string fault =
        "  faults:\n    - {kind: renderer_error, robot: " + std::to_string(robot) + ", from: 0.3, to: 1.0}\n";
    try {
      run_vision(fault, 1.0, 0.5);
      ADD_FAILURE() << "robot " << robot << ": the run went on";
    } catch (const sim::RunError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find("robot " + std::to_string(robot) + "'s camera"), std::string::npos) << m;
      EXPECT_NE(m.find("renderer_error"), std::string::npos) << m;
    }
  }
}

TEST(VisionLoop, FieldOfViewMustHoldTheTargetAtBetaMax) {
  std::string text = scenario_text("");
  text.replace(text.find("hfov: 90 deg"), 12, "hfov: 60 deg");
  try {
    sim::parse_scenario(text, "v.yaml");
    FAIL();
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("v.yaml: camera: horizontal field of view = 1.04"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("must be >= 2 beta_max + 0.1 = 1.147"), std::string::npos) << e.what();
  }
}

TEST(VisionLoop, BadVisionKeysNameTheKey) {
  std::string text = scenario_text("  faults: [{kind: fog, robot: 1}]\n");
  try {
    sim::parse_scenario(text, "v.yaml");
    FAIL();
  } catch (const std::exception& e) {
    EXPECT_STREQ(
        e.what(),
        "v.yaml: measurement.faults[0].kind = 'fog': must be blind, wrong_detection, link_down or renderer_error");
  }
}

TEST(VisionLoop, RenderingOnlyWhatPerceptionReadsGivesTheSameRun) {
  // measurement.render: regions draws only the windows each tracking perceiver will
  // read; the pixels there are the full image's, so every measurement, command and
  // state is the same as with full frames, bit for bit.
  const auto regions = run_vision("", 2.0, 1.0);
  const auto full = run_vision("  render: full\n", 2.0, 1.0);
  EXPECT_TRUE(regions->model.vision.loop.render_regions);
  EXPECT_FALSE(full->model.vision.loop.render_regions);
  const sim::VisionTimings& t = regions->source->timings();
  EXPECT_EQ(full->source->timings().region_images, 0);
  // Tags every 10th frame and the first frames read the whole image; the rest not.
  EXPECT_GT(t.region_images, t.images * 8 / 10) << t.region_images << " of " << t.images;
  for (std::size_t i = 0; i < regions->stats().size(); ++i) {
    const sim::VisionRobotStats& a = regions->stats()[i];
    const sim::VisionRobotStats& b = full->stats()[i];
    EXPECT_EQ(a.valid, b.valid) << "robot " << i;
    EXPECT_EQ(a.status, b.status) << "robot " << i;
    EXPECT_EQ(a.sum_phi, b.sum_phi) << "robot " << i;
    EXPECT_EQ(a.sum2_beta, b.sum2_beta) << "robot " << i;
    EXPECT_EQ(a.max_beta, b.max_beta) << "robot " << i;
  }
  for (std::size_t i = 0; i < regions->metrics->alpha.size(); ++i)
    EXPECT_EQ(regions->metrics->alpha[i].max_abs_e_tail, full->metrics->alpha[i].max_abs_e_tail) << "pair " << i + 1;
}

TEST(VisionLoop, RenderModeMustBeRegionsOrFull) {
  try {
    sim::parse_scenario(scenario_text("  render: partial\n"), "v.yaml");
    FAIL();
  } catch (const std::exception& e) {
    EXPECT_STREQ(e.what(), "v.yaml: measurement.render = 'partial': must be regions or full");
  }
}

TEST(VisionLoop, GeometricPerceptionIsExactUpToTheEncodersAndSeesOnlyTheFieldOfView) {
  // measurement.perception: geometry (the error budget's camera rows): no images; the
  // target measured exactly where it lies in view, turned by the reported camera yaw.
  const auto exact = run_vision("  perception: geometry\n", 4.0, 1.0, "paper_gazebo_vision",
                                {"measurement.encoder_noise={pan: 0, heading: 0}"});
  EXPECT_EQ(exact->source->timings().render_s, 0.0);  // nothing rendered
  EXPECT_TRUE(exact->source->last_images()[0].empty());
  for (const sim::VisionRobotStats& st : exact->stats()) {
    EXPECT_EQ(st.valid, st.frames);
    EXPECT_LT(st.max_phi, 1e-12);
    EXPECT_EQ(st.max_beta, 0.0);
  }
  // With the encoders' noise only phi errs, by the two sigmas together (1e-3 and 5e-4 rad).
  const auto noisy = run_vision("  perception: geometry\n", 4.0, 1.0);
  for (const sim::VisionRobotStats& st : noisy->stats()) {
    const double rms = std::sqrt(st.sum2_phi / st.error_samples);
    EXPECT_NEAR(rms, std::hypot(1e-3, 5e-4), 0.15 * std::hypot(1e-3, 5e-4));
    EXPECT_EQ(st.max_beta, 0.0);
  }
  // A pan held within 0.05 rad of straight ahead loses robots' targets: cut by the border,
  // held and predicted as perception's own refusals are.
  const auto narrow =
      run_vision("  perception: geometry\n", 2.0, 1.0, "paper_gazebo_vision", {"measurement.pan.max_angle=0.05"});
  std::int64_t cut = 0, held = 0;
  for (const sim::VisionRobotStats& st : narrow->stats()) {
    cut += st.status[static_cast<std::size_t>(perception::MeasurementStatus::cut_by_border)];
    held += st.held + st.unavailable;
  }
  EXPECT_GT(cut, 0);
  EXPECT_EQ(held, cut);
}

TEST(VisionLoop, TheSummaryCountsEveryPerceptionStatus) {
  // The table per status is as long as the statuses (it was 7 for 11: the check stage's
  // refusals were counted past its end).
  const auto r = run_vision("  perception: geometry\n", 0.5, 0.2);
  const nlohmann::json s = sim::vision_summary_json(r->final_state, *r->source, 1.0);
  const nlohmann::json& status = s["robots"][0]["perception_status"];
  EXPECT_EQ(status.size(), perception::kMeasurementStatusCount);
  EXPECT_TRUE(status.contains("edges_run_on"));
  EXPECT_TRUE(status.contains("width_mismatch"));
  // The count is the statuses': each below it has a name, the one at it none (a status
  // added after edges_run_on without the count would fail here).
  for (std::size_t k = 0; k < perception::kMeasurementStatusCount; ++k)
    EXPECT_STRNE(perception::to_string(static_cast<perception::MeasurementStatus>(k)), "?") << k;
  EXPECT_STREQ(perception::to_string(static_cast<perception::MeasurementStatus>(perception::kMeasurementStatusCount)),
               "?");
}
