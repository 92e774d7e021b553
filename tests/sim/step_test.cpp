// The step API: simulate() is a loop over step(), and a State copied between steps holds
// everything the rest of the run depends on (MuJoCo's mj_step / mjData snapshot): the
// continuation from the copy reproduces the original to the last bit, for the ideal
// loop in both time modes (with a noise generator) and for the vision loop (pans,
// camera tracks, link queues, its noise), even with a new source object.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <stdexcept>

#include "enclose/sim/measurement_source.hpp"
#include "enclose/sim/scenario.hpp"
#include "enclose/sim/simulator.hpp"
#include "enclose/sim/vision_source.hpp"
#include "cli_runner.hpp"
#include "source_paths.hpp"

namespace enclose::sim {
namespace {

Model load(const std::string& name, double duration, std::vector<std::string> set = {}) {
  ScenarioOverrides ov;
  ov.duration = duration;
  ov.set = std::move(set);
  return parse_scenario(enclose::testing::read_text(enclose::testing::scenario_path(name)), name + ".yaml", ov);
}

/// Every snapshot a run reports, as numbers, so that two runs compare exactly.
struct Recording : Observer {
  std::vector<std::vector<double>> rows;
  void observe(const Model&, const Snapshot& snap) override {
    std::vector<double> row{snap.t, snap.is_output ? 1.0 : 0.0, snap.target.x(), snap.target.y()};
    for (std::size_t i = 0; i < snap.pose.size(); ++i) {
      row.insert(row.end(), {snap.pose[i].x(), snap.pose[i].y(), snap.pose[i].z(), snap.vhat[i]});
      row.insert(row.end(), {snap.law[i].v, snap.law[i].w, snap.law[i].vhat_dot});
    }
    rows.push_back(std::move(row));
  }
};

/// Bit-for-bit equality, NaN equal to NaN (a held-out law input is NaN on both sides).
void expect_same_rows(const Recording& a, const Recording& b) {
  ASSERT_EQ(a.rows.size(), b.rows.size());
  for (std::size_t k = 0; k < a.rows.size(); ++k) {
    ASSERT_EQ(a.rows[k].size(), b.rows[k].size());
    for (std::size_t j = 0; j < a.rows[k].size(); ++j) {
      const double x = a.rows[k][j], y = b.rows[k][j];
      if (std::isnan(x) && std::isnan(y)) continue;
      ASSERT_EQ(x, y) << "snapshot " << k << " (t = " << a.rows[k][0] << "), value " << j;
    }
  }
}

void expect_same_end(const State& a, const State& b) {
  EXPECT_EQ(a.t, b.t);
  EXPECT_EQ(a.steps, b.steps);
  EXPECT_EQ(a.rejected_steps, b.rejected_steps);
  EXPECT_EQ(a.rhs_evaluations, b.rhs_evaluations);
  for (std::size_t i = 0; i < a.pose.size(); ++i) {
    EXPECT_EQ(a.pose[i], b.pose[i]) << "robot " << i + 1;
    EXPECT_EQ(a.vhat[i], b.vhat[i]) << "robot " << i + 1;
    EXPECT_EQ(a.events[i].guard_radial, b.events[i].guard_radial);
    EXPECT_EQ(a.events[i].saturated, b.events[i].saturated);
  }
}

/// simulate() against a hand-written loop over step(), each with its own source.
template <class Source>
void expect_stepping_equals_simulate(const Model& model) {
  Source source_a(model), source_b(model);
  Recording a, b;
  const State end_a = simulate(model, source_a, a);
  State s = State::initial(model, source_b);
  int calls = 0;
  while (step(model, s, source_b, b)) ++calls;
  EXPECT_TRUE(s.finished());
  EXPECT_FALSE(step(model, s, source_b, b)) << "a finished run takes no more steps";
  EXPECT_EQ(calls, s.steps) << "one step() per accepted step or control tick";
  expect_same_rows(a, b);
  expect_same_end(end_a, s);
}

/// Runs to about half way, copies the State, finishes; then finishes again from the copy
/// with a new source object: the two continuations are identical.
template <class Source>
void expect_snapshot_continues_the_run(const Model& model) {
  Source source(model);
  Recording before;
  State s = State::initial(model, source);
  while (s.t < 0.5 * model.duration) ASSERT_TRUE(step(model, s, source, before));
  const State snapshot = s;  // a deep copy, the source's part included
  Recording original, resumed;
  const State end_original = simulate(model, std::move(s), source, original);
  Source fresh(model);
  const State end_resumed = simulate(model, snapshot, fresh, resumed);
  ASSERT_GT(original.rows.size(), 10u);
  expect_same_rows(original, resumed);
  expect_same_end(end_original, end_resumed);
}

TEST(StepApi, SteppingTheContinuousLoopEqualsSimulate) {
  expect_stepping_equals_simulate<IdealMeasurementSource>(load("paper_matlab", 8));
}

TEST(StepApi, SteppingTheSampledLoopWithNoiseEqualsSimulate) {
  expect_stepping_equals_simulate<IdealMeasurementSource>(
      load("paper_gazebo", 8,
           {"simulation.mode=sampled", "simulation.prediction_substeps=4", "measurement.noise.phi_std=0.01",
            "measurement.seed=7"}));
}

TEST(StepApi, ACopiedStateContinuesTheContinuousLoopExactly) {
  // The next trial step and the first-same-as-last stage are part of the state.
  expect_snapshot_continues_the_run<IdealMeasurementSource>(load("paper_matlab", 6));
}

TEST(StepApi, ACopiedStateContinuesTheSampledLoopWithNoiseExactly) {
  // The noise generator's position is part of the state, and so is the last frame the
  // prediction ticks between frames extrapolate.
  expect_snapshot_continues_the_run<IdealMeasurementSource>(
      load("paper_gazebo", 6,
           {"simulation.mode=sampled", "simulation.prediction_substeps=3", "measurement.noise.beta_std=0.001",
            "measurement.seed=3"}));
}

TEST(StepApi, ACopiedStateContinuesTheVisionHeadingLoopExactly) {
  // Remark 6's inner loop plans each tick's sub-interval commands: part of the state too.
  expect_snapshot_continues_the_run<VisionMeasurementSource>(load("paper_gazebo_d0_vision", 2));
}

TEST(StepApi, SteppingTheVisionLoopEqualsSimulate) {
  expect_stepping_equals_simulate<VisionMeasurementSource>(load("paper_gazebo_vision", 1.5));
}

TEST(StepApi, ACopiedStateContinuesTheVisionLoopExactlyWithANewSource) {
  // Link loss and latency (the scenario's), held frames and tag intervals all carry over.
  const Model model = load("paper_gazebo_vision", 3, {"measurement.link.loss=0.2"});
  expect_snapshot_continues_the_run<VisionMeasurementSource>(model);
}

TEST(StepApi, AStateMadeForAnotherSourceIsRefused) {
  const Model model = load("paper_gazebo_vision", 1);
  VisionMeasurementSource vision(model);
  Recording r;
  State plain = State::initial(model);  // no camera loop in it
  EXPECT_THROW(step(model, plain, vision, r), std::logic_error);
  const Model noisy = load("paper_gazebo", 1, {"simulation.mode=sampled", "measurement.noise.phi_std=0.01"});
  IdealMeasurementSource ideal(noisy);
  State for_vision = State::initial(model, vision);
  EXPECT_THROW(step(noisy, for_vision, ideal, r), std::logic_error);
}

}  // namespace
}  // namespace enclose::sim
