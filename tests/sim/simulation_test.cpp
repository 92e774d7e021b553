// System tests of the closed loop with ideal measurements: invariants of whole
// runs (constraints kept, final bands reached), not raw trajectories.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <charconv>
#include <regex>
#include <set>
#include <yaml-cpp/yaml.h>
#include <functional>
#include <filesystem>
#include <sstream>

#include "enclose/sim/bearing_estimator.hpp"
#include "enclose/sim/dynamics.hpp"
#include "enclose/sim/laws.hpp"
#include "enclose/sim/measurement_source.hpp"
#include "enclose/sim/metrics.hpp"
#include "enclose/sim/report.hpp"
#include "enclose/sim/scenario.hpp"
#include "enclose/sim/simulator.hpp"
#include "source_paths.hpp"

namespace enclose::sim {
namespace {

using enclose::testing::scenario_path;

struct RunResult {
  Model model;
  State state;
  std::unique_ptr<MetricsRecorder> metrics;
};

RunResult run(const Model& model) {
  RunResult r{model, {}, std::make_unique<MetricsRecorder>(model)};
  IdealMeasurementSource source(r.model);
  r.state = simulate(r.model, source, *r.metrics);
  return r;
}

double max_tail(const std::vector<ErrorStats>& s, std::size_t count) {
  double m = 0;
  for (std::size_t i = 0; i < count; ++i) m = std::max(m, s[i].max_abs_e_tail);
  return m;
}

// The MATLAB scenario's 60 s: every constraint kept, the final bands reached.
void expect_matlab_bands(const RunResult& r) {
  const int n = r.model.n();
  EXPECT_NEAR(r.metrics->last_time, 60.0, 1e-9);
  EXPECT_FALSE(r.metrics->violated_safety());
  EXPECT_FALSE(r.metrics->violated_precision());
  EXPECT_FALSE(r.metrics->non_finite_command);
  EXPECT_LT(max_tail(r.metrics->radial, n), 0.005);
  EXPECT_LT(max_tail(r.metrics->alpha, n - 1), 0.012);
}

TEST(PaperScenarios, MatlabKeepsEveryConstraintAndEndsInsideTheFinalBands) {
  const RunResult r = run(load_scenario(scenario_path("paper_matlab")));
  const int n = r.model.n();
  expect_matlab_bands(r);
  for (int i = 0; i < n; ++i) EXPECT_EQ(r.state.events[i].guard_radial + r.state.events[i].guard_alpha, 0);
  // Safety radius 0.5 m for robots and target (r0 = 1): no contact.
  EXPECT_GT(r.metrics->min_robot_target_distance, 1.5);
  EXPECT_GT(r.metrics->min_robot_robot_distance, 1.0);
}

TEST(PaperScenarios, GazeboKeepsEveryConstraintAndEndsInsideTheFinalBands) {
  const RunResult r = run(load_scenario(scenario_path("paper_gazebo")));
  const int n = r.model.n();
  EXPECT_NEAR(r.metrics->last_time, 200.0, 1e-9);
  EXPECT_FALSE(r.metrics->violated_safety());
  EXPECT_FALSE(r.metrics->violated_precision());
  EXPECT_LT(max_tail(r.metrics->radial, n), 0.03);
  EXPECT_LT(max_tail(r.metrics->alpha, n - 1), 0.05);
}

// Remark 6: the MATLAB scenario with the camera on the axle (d = 0), continuous time.
// The same final bands as with d = 0.2, and every heading error inside its funnel.
TEST(PaperScenarios, MatlabWithTheCameraOnTheAxleKeepsEveryConstraint) {
  const RunResult r = run(load_scenario(scenario_path("paper_matlab_d0")));
  const int n = r.model.n();
  ASSERT_TRUE(r.model.heading_loop);
  EXPECT_EQ(r.model.sensor_offset, 0.0);
  expect_matlab_bands(r);
  ASSERT_EQ(r.metrics->heading.size(), static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    EXPECT_FALSE(r.metrics->heading[i].violated_precision) << "robot " << i + 1;
    EXPECT_GT(r.metrics->heading[i].min_precision_margin, 0.0);
    EXPECT_EQ(r.state.events[i].guard_heading, 0);
  }
  EXPECT_GT(r.metrics->min_robot_robot_distance, 1.0);
}

TEST(PaperScenarios, Remark8SettlesFartherFromZero) {
  const RunResult with = run(load_scenario(scenario_path("paper_matlab")));
  const RunResult without = run(load_scenario(scenario_path("paper_matlab_noprec")));
  const int n = with.model.n();
  EXPECT_FALSE(without.metrics->violated_safety());
  // The paper's Figs. 3-4: without funnels the errors stay visibly larger,
  // the separation errors most.
  EXPECT_GT(max_tail(without.metrics->radial, n), 3 * max_tail(with.metrics->radial, n));
  EXPECT_GT(max_tail(without.metrics->alpha, n - 1), 10 * max_tail(with.metrics->alpha, n - 1));
}

TEST(ContinuousMode, AgreesWithItselfAtTenTimesTighterTolerance) {
  const Model base = load_scenario(scenario_path("paper_matlab"));
  ScenarioOverrides tight;
  tight.rtol = base.integrator.rtol / 10;
  const RunResult a = run(base);
  const RunResult b = run(load_scenario(scenario_path("paper_matlab"), tight));
  for (int i = 0; i < base.n(); ++i) {
    EXPECT_NEAR(a.metrics->radial[i].final_e, b.metrics->radial[i].final_e, 1e-6) << "robot " << i + 1;
    EXPECT_NEAR(a.metrics->alpha[i].final_e, b.metrics->alpha[i].final_e, 1e-6) << "pair " << i + 1;
  }
  EXPECT_GT(b.state.steps, a.state.steps);  // the tolerance really was tighter
}

std::string gazebo_sampled(int substeps, double rate) {
  std::ifstream f(scenario_path("paper_gazebo"));
  std::stringstream ss;
  ss << f.rdbuf();
  std::string text = ss.str();
  text.replace(text.find("mode: continuous"), 16, "mode: sampled");
  text.replace(text.find("control_rate: 30"), 16,
               "control_rate: " + std::to_string(rate) + "\n  prediction_substeps: " + std::to_string(substeps));
  return text;
}

TEST(SampledMode, ThirtyHertzFramesWithOdometryPredictionKeepTheGazeboConstraints) {
  const RunResult r = run(parse_scenario(gazebo_sampled(4, 30), "gazebo_sampled.yaml"));
  const int n = r.model.n();
  EXPECT_EQ(r.state.steps, 200 * 30 * 4);  // one law evaluation per substep
  EXPECT_FALSE(r.metrics->violated_safety());
  EXPECT_LT(max_tail(r.metrics->radial, n), 0.03);
  EXPECT_LT(max_tail(r.metrics->alpha, n - 1), 0.05);
}

TEST(SampledMode, PlainHoldAtSixtyHertzKeepsTheGazeboConstraints) {
  const RunResult r = run(parse_scenario(gazebo_sampled(1, 60), "gazebo_60.yaml"));
  EXPECT_EQ(r.state.steps, 200 * 60);
  EXPECT_FALSE(r.metrics->violated_safety());
  EXPECT_LT(max_tail(r.metrics->alpha, r.model.n() - 1), 0.05);
}

// A plain 30 Hz hold is too slow for the barrier's gain near the funnel edge
// (where the followers ride to match their neighbour's unknown rate): the loop
// breaks. The guard must still keep every command finite and count each event.
TEST(SampledMode, PlainHoldAtThirtyHertzBreaksButNeverProducesNaN) {
  const RunResult r = run(parse_scenario(gazebo_sampled(1, 30), "gazebo_30.yaml"));
  std::int64_t guard = 0;
  for (const EventCounts& e : r.state.events) guard += e.guard_radial + e.guard_alpha;
  EXPECT_TRUE(r.metrics->violated_precision());
  EXPECT_GT(guard, 0);
  EXPECT_FALSE(r.metrics->non_finite_command);
}

TEST(SampledMode, NoiseIsSeededAndGuardEventsAreCountedNeverNaN) {
  std::ifstream f(scenario_path("paper_gazebo"));
  std::stringstream ss;
  ss << f.rdbuf();
  std::string text = ss.str();
  auto sub = [&](const std::string& from, const std::string& to) { text.replace(text.find(from), from.size(), to); };
  sub("  source: ideal", "  source: ideal\n  noise: {phi_std: 0.02, beta_std: 0.02}\n  seed: 7");
  sub("mode: continuous", "mode: sampled");
  sub("control_rate: 30", "control_rate: 30\n  prediction_substeps: 4");
  sub("duration: 200", "duration: 30");
  const Model m = parse_scenario(text, "noisy.yaml");
  const RunResult a = run(m);
  // The same run again, this time also writing the event log.
  RunResult b{m, {}, std::make_unique<MetricsRecorder>(m)};
  std::ostringstream log;
  EventLogWriter events(log);
  ObserverList both;
  both.add(*b.metrics);
  both.add(events);
  IdealMeasurementSource source(m);
  b.state = simulate(m, source, both);
  std::int64_t guard = 0, invalid = 0;
  for (const EventCounts& e : a.state.events) {
    guard += e.guard_radial + e.guard_alpha;
    invalid += e.invalid_measurement;
  }
  EXPECT_EQ(events.rows(), guard + invalid);  // every counted event is logged, once
  const std::string log_text = log.str();
  EXPECT_EQ(std::count(log_text.begin(), log_text.end(), '\n'), guard + invalid + 1);
  // With 0.02 rad noise the late funnel (0.03 / 0.05) is often crossed by the measured error.
  EXPECT_GT(guard, 0);
  EXPECT_FALSE(a.metrics->non_finite_command);
  // Same seed, same run, to the bit.
  for (int i = 0; i < m.n(); ++i) {
    EXPECT_EQ(a.state.pose[i], b.state.pose[i]);
    EXPECT_EQ(a.state.events[i].guard_radial, b.state.events[i].guard_radial);
  }
}

// The neighbour link is a stage of its own (neighbour_link.hpp): an ideal run has it too.
// Its messages reach the neighbours exactly `latency` late (no compensation: the bearing
// as it was measured then), and a lossy link loses about its share of them.
TEST(NeighbourLink, AnIdealRunsNeighboursGetTheBearingsALatencyLate) {
  ScenarioOverrides o;
  o.mode = "sampled";
  o.duration = 3;
  o.set = {"measurement.link={latency: 0.1, compensate: false}"};
  const Model m = load_scenario(scenario_path("paper_gazebo"), o);
  ASSERT_TRUE(m.link.active());
  IdealMeasurementSource source(m);
  State state = State::initial(m, source);
  const int ticks_late = static_cast<int>(std::lround(0.1 * m.integrator.control_rate));  // 3 at 30 Hz
  std::vector<std::vector<BearingMeasurement>> measured, received;
  std::vector<BearingMeasurement> now;
  for (int tick = 0; tick < 60; ++tick) {
    // What the stepper does on a measurement tick: measure, then ask what the link holds.
    // The target moves (a circle), so each tick's bearings differ.
    const double t = tick / m.integrator.control_rate;
    source.measure(m, t, state.pose, state.source.get(), now);
    measured.push_back(now);
    const std::vector<BearingMeasurement>* got = source.communicated(t, state.source.get());
    ASSERT_NE(got, nullptr);
    received.push_back(*got);
  }
  ASSERT_NE(measured[0][0].phi, measured[ticks_late][0].phi);
  for (int tick = ticks_late; tick < 60; ++tick)
    for (int i = 0; i < m.n(); ++i)
      EXPECT_EQ(received[tick][i].phi, measured[tick - ticks_late][i].phi) << "tick " << tick << ", robot " << i + 1;
  // Before the first message arrives, the robots hold each other's first bearings.
  EXPECT_EQ(received[1][0].phi, measured[0][0].phi);

  // Without latency or loss the link is the identity, and the source says so (null: the
  // measurements themselves), so an ideal run without one is what it was.
  ScenarioOverrides sampled;
  sampled.mode = "sampled";
  const Model plain = load_scenario(scenario_path("paper_gazebo"), sampled);
  IdealMeasurementSource plain_source(plain);
  const State plain_state = State::initial(plain, plain_source);
  EXPECT_EQ(plain_source.communicated(0.0, plain_state.source.get()), nullptr);
}

TEST(NeighbourLink, ALossyLinkChangesTheRunAndCountsItsLosses) {
  ScenarioOverrides o;
  o.mode = "sampled";
  o.duration = 10;
  const RunResult base = run(load_scenario(scenario_path("paper_gazebo"), o));
  o.set = {"measurement.link={latency: 0.033, loss: 0.2}"};
  const Model m = load_scenario(scenario_path("paper_gazebo"), o);
  MetricsRecorder metrics(m);
  IdealMeasurementSource source(m);
  const State s = simulate(m, source, metrics);
  std::int64_t lost = 0;
  const LinkState& link = dynamic_cast<const IdealSourceState&>(*s.source.get()).link;
  for (int i = 0; i < m.n(); ++i) lost += link.lost[i];
  // One message per robot and measurement tick, the first (t = 0) never lost.
  const double sent = m.n() * 10 * m.integrator.control_rate;
  EXPECT_GT(lost, 0.15 * sent);
  EXPECT_LT(lost, 0.25 * sent);
  bool differs = false;
  for (int i = 0; i < m.n(); ++i) differs |= s.pose[i] != base.state.pose[i];
  EXPECT_TRUE(differs);
  EXPECT_FALSE(s.pose[0].hasNaN());
}

TEST(NeighbourLink, ALinkInContinuousTimeIsRefusedByName) {
  ScenarioOverrides o;
  o.set = {"measurement.link.latency=0.05"};
  try {
    load_scenario(scenario_path("paper_gazebo"), o);
    FAIL() << "accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("measurement.link"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("needs simulation.mode: sampled"), std::string::npos) << e.what();
  }
}

// The camera loop's estimator stage on its own (bearing_estimator.hpp): a measurement far
// off the prediction is rejected and the prediction held, for hold_frames at most; once
// the estimate has gone 5 frames without a measurement any valid one is taken again.
TEST(BearingEstimator, GatesHoldsThenGivesUpAndReacquires) {
  const Model m = load_scenario(scenario_path("paper_gazebo"));
  VisionLoopSpec loop;
  loop.outlier_rad = 0.06;
  loop.hold_frames = 8;
  const Eigen::Vector3d pose = m.robots[0].initial_pose;
  const BearingMeasurement truth = true_measurement(m, pose, m.target.position(0.0));
  EstimatorState state(m.n());
  Estimate e = estimate_bearing(m, loop, 0, pose, true, truth.phi, truth.beta, state);
  EXPECT_TRUE(e.used);
  EXPECT_EQ(e.m.phi, truth.phi);
  e = estimate_bearing(m, loop, 0, pose, true, truth.phi + 0.3, truth.beta, state);
  EXPECT_TRUE(e.outlier);
  EXPECT_TRUE(e.held);
  EXPECT_NEAR(e.m.phi, truth.phi, 1e-12);  // the estimate seen from the same pose
  for (int k = 2; k <= 8; ++k) EXPECT_TRUE(estimate_bearing(m, loop, 0, pose, false, 0, 0, state).held) << k;
  e = estimate_bearing(m, loop, 0, pose, false, 0, 0, state);  // the ninth frame without one
  EXPECT_FALSE(e.held);
  EXPECT_FALSE(e.m.valid);
  e = estimate_bearing(m, loop, 0, pose, true, truth.phi + 0.3, truth.beta, state);
  EXPECT_TRUE(e.used);  // stale: the camera is believed again
  EXPECT_EQ(state.held_frames[0], 0);
  // The other robots' estimates were never touched.
  EXPECT_FALSE(state.has_anchor[1]);
}

TEST(PanServo, TurnsTowardsTheTargetWithinItsRateAndAngle) {
  VisionLoopSpec loop;
  loop.pan_gain = 10;
  loop.pan_max_rate = 3;
  loop.pan_max_angle = 1.0;
  EXPECT_NEAR(servo_pan(loop, 0.0, 0.0, 0.01, 1.0 / 30), 10 * 0.01 / 30, 1e-15);  // proportional
  EXPECT_NEAR(servo_pan(loop, 0.0, 0.0, 2.0, 1.0 / 30), 3.0 / 30, 1e-15);         // rate limited
  EXPECT_EQ(servo_pan(loop, 0.99, 0.0, 2.0, 1.0 / 30), 1.0);                      // angle limited
  EXPECT_NEAR(servo_pan(loop, 0.2, 0.5, 0.7, 1.0 / 30), 0.2, 1e-15);              // on target: stays
}

TEST(Kinematics, ArcIsExactAgainstFineIntegration) {
  const Eigen::Vector3d p0(1.0, -2.0, 0.7);
  for (double w : {0.0, 1e-8, 0.3, -2.5}) {
    const Eigen::Vector3d exact = advance_unicycle(p0, 0.8, w, 1.3);
    // Independent reference: many small midpoint steps of (1).
    Eigen::Vector3d p = p0;
    const int steps = 200000;
    const double h = 1.3 / steps;
    for (int k = 0; k < steps; ++k) {
      const double th = p.z() + 0.5 * w * h;
      p += Eigen::Vector3d(0.8 * h * std::cos(th), 0.8 * h * std::sin(th), w * h);
    }
    EXPECT_NEAR((exact - p).norm(), 0.0, 1e-9) << "w=" << w;
  }
}

TEST(TargetMotion, VelocityIsTheDerivativeOfPositionAndBoundHolds) {
  std::vector<TargetMotion> motions(5);
  motions[0].type = TargetMotion::Type::stationary;
  motions[1].type = TargetMotion::Type::constant_velocity;
  motions[1].velocity = {0.3, -0.1};
  motions[2].type = TargetMotion::Type::sine_drift;
  motions[2].velocity = {0.2, 0.0};
  motions[2].amplitude = 0.1;
  motions[2].omega = 0.1;
  motions[3].type = TargetMotion::Type::circle;
  motions[3].center = {0, -10};
  motions[3].radius = 10;
  motions[3].omega = -0.02;
  motions[3].phase = M_PI / 2;
  motions[4].type = TargetMotion::Type::waypoints;
  motions[4].points = {{0, 0}, {3, 4}, {3, 0}};
  motions[4].speed = 0.5;
  for (const TargetMotion& m : motions) {
    for (double t : {0.3, 4.0, 7.7, 25.0}) {
      if (m.type == TargetMotion::Type::waypoints && (std::abs(t - 10.0) < 0.01)) continue;
      const double h = 1e-5;
      const Eigen::Vector2d fd = (m.position(t + h) - m.position(t - h)) / (2 * h);
      EXPECT_NEAR((fd - m.velocity_at(t)).norm(), 0.0, 1e-6) << static_cast<int>(m.type) << " t=" << t;
      EXPECT_LE(m.velocity_at(t).norm(), m.speed_bound() + 1e-12);
    }
  }
  // Paper IV-B: x = 10 sin(0.02 t), y = 10 cos(0.02 t) - 10.
  const Eigen::Vector2d p = motions[3].position(37.0);
  EXPECT_NEAR(p.x(), 10 * std::sin(0.02 * 37), 1e-12);
  EXPECT_NEAR(p.y(), 10 * std::cos(0.02 * 37) - 10, 1e-12);
  EXPECT_NEAR((motions[4].position(30.0) - Eigen::Vector2d(3, 0)).norm(), 0.0, 1e-12);
}

// Every shipped scenario, vision ones included: load, emit, reload, and compare the two
// models field by field (model_fields lists every field and every derived law setting).
// The emitted text is a fixed point, and its numbers are the shortest that read back.
TEST(Scenario, ResolvedConfigReadsBackToTheSameModelFieldByField) {
  int scenarios = 0;
  for (const auto& entry :
       std::filesystem::directory_iterator(std::string(ENCLOSE_SOURCE_DIR) + "/datasets/scenarios")) {
    if (entry.path().extension() != ".yaml") continue;
    ++scenarios;
    const std::string name = entry.path().filename().string();
    const Model a = load_scenario(entry.path().string());
    const std::string text = resolved_scenario_yaml(a);
    const Model b = parse_scenario(text, "resolved " + name);
    const auto fa = model_fields(a), fb = model_fields(b);
    ASSERT_EQ(fa.size(), fb.size()) << name;
    for (std::size_t k = 0; k < fa.size(); ++k) {
      ASSERT_EQ(fa[k].first, fb[k].first) << name;
      EXPECT_EQ(fa[k].second, fb[k].second) << name << ": " << fa[k].first;
    }
    EXPECT_EQ(text, resolved_scenario_yaml(b)) << name;
    // Every decimal in it is the shortest text of its double (0.2, not 0.20000000000000001).
    const std::regex decimal(R"((^|[ \[,])(-?[0-9]+\.[0-9]+(e[-+]?[0-9]+)?)(?=[,\]\n }]))");
    for (auto it = std::sregex_iterator(text.begin(), text.end(), decimal); it != std::sregex_iterator(); ++it) {
      const std::string written = (*it)[2];
      char shortest[32];
      const auto r = std::to_chars(shortest, shortest + sizeof shortest, std::stod(written));
      EXPECT_EQ(written, std::string(shortest, r.ptr)) << name;
    }
  }
  EXPECT_GE(scenarios, 7);
}

// The key paths of `written` (a scenario file) that `emitted` (its resolved config) lacks,
// except the spellings the loader resolves into other fields: hfov and a calibration file
// into intrinsics, robots.defaults into each robot.
std::vector<std::string> keys_missing(const YAML::Node& written, const YAML::Node& emitted,
                                      const std::string& path = "") {
  static const std::set<std::string> resolved_away{"camera.hfov", "camera.calibration", "robots.defaults"};
  if (resolved_away.count(path)) return {};
  if (!emitted.IsDefined()) return {path};
  std::vector<std::string> missing;
  auto add = [&](const std::vector<std::string>& more) { missing.insert(missing.end(), more.begin(), more.end()); };
  if (written.IsMap()) {
    for (const auto& kv : written) {
      const std::string key = kv.first.as<std::string>();
      add(keys_missing(kv.second, emitted[key], path.empty() ? key : path + "." + key));
    }
  } else if (written.IsSequence() && emitted.IsSequence() && written.size() == emitted.size()) {
    for (std::size_t i = 0; i < written.size(); ++i)
      add(keys_missing(written[i], emitted[i], path + "[" + std::to_string(i) + "]"));
  }
  return missing;
}

// Reading and writing walk one field list, so nothing a scenario file says is lost in
// its resolved config.
TEST(Scenario, ResolvedConfigKeepsEveryKeyTheFileWrites) {
  int files = 0;
  for (const auto& entry :
       std::filesystem::directory_iterator(std::string(ENCLOSE_SOURCE_DIR) + "/datasets/scenarios")) {
    if (entry.path().extension() != ".yaml") continue;
    ++files;
    const YAML::Node written = YAML::LoadFile(entry.path().string());
    const YAML::Node emitted = YAML::Load(resolved_scenario_yaml(load_scenario(entry.path().string())));
    EXPECT_EQ(keys_missing(written, emitted), std::vector<std::string>{}) << entry.path().filename();
  }
  EXPECT_GE(files, 7);
  // The check can fail: a key an emitter left out is named.
  EXPECT_EQ(keys_missing(YAML::Load("scene: {lighting: {sun: 0.5}, robots: {height: 1}}"),
                         YAML::Load("scene: {lighting: {ambient: 0.3}, robots: {height: 1}}")),
            std::vector<std::string>{"scene.lighting.sun"});
}

// The comparison can fail: a model differing in one field (a vision loop setting, a
// robot's gain, a degradation) differs in exactly that row.
TEST(Scenario, ModelFieldsNameTheFieldThatDiffers) {
  const Model a = load_scenario(scenario_path("paper_gazebo_vision"));
  for (const auto& change : std::vector<std::pair<std::string, std::function<void(Model&)>>>{
           {"measurement.link.timeout", [](Model& m) { m.link.timeout += 1e-12; }},
           {"robots.list[2].gains.k2", [](Model& m) { m.robots[2].law.gains.k2 *= 2; }},
           {"scene.degradations.gamma", [](Model& m) { m.vision.degradations.gamma = 2.2; }}}) {
    Model b = a;
    change.second(b);
    const auto fa = model_fields(a), fb = model_fields(b);
    std::vector<std::string> differ;
    for (std::size_t k = 0; k < fa.size(); ++k)
      if (fa[k] != fb[k]) differ.push_back(fa[k].first);
    EXPECT_EQ(differ, std::vector<std::string>{change.first});
  }
}

TEST(Scenario, ExpressionsParse) {
  EXPECT_DOUBLE_EQ(parse_scalar_expression("pi/9"), M_PI / 9);
  EXPECT_DOUBLE_EQ(parse_scalar_expression("-2*pi/3"), -2 * M_PI / 3);
  EXPECT_DOUBLE_EQ(parse_scalar_expression("7 deg"), 7 * M_PI / 180);
  EXPECT_DOUBLE_EQ(parse_scalar_expression("1.5e-3"), 1.5e-3);
  EXPECT_DOUBLE_EQ(parse_scalar_expression("-pi"), -M_PI);
  EXPECT_THROW(parse_scalar_expression("pi/x"), std::invalid_argument);
  EXPECT_THROW(parse_scalar_expression("3 rad"), std::invalid_argument);
  EXPECT_THROW(parse_scalar_expression(""), std::invalid_argument);
}

TEST(Scenario, DirectionAutoInfersMinusOneForThePaperLayout) {
  std::ifstream f(scenario_path("paper_matlab"));
  std::stringstream ss;
  ss << f.rdbuf();
  std::string text = ss.str();
  text.replace(text.find("direction: -1"), 13, "direction: auto");
  const Model m = parse_scenario(text, "auto.yaml");
  EXPECT_EQ(m.s, -1);
  EXPECT_TRUE(m.s_inferred);
}

TEST(Report, CsvHeaderNamesEveryColumn) {
  const Model m = load_scenario(scenario_path("paper_matlab"));
  std::ostringstream out;
  TrajectoryCsvWriter w(out);
  MetricsRecorder metrics(m);
  ObserverList both;
  both.add(w);
  both.add(metrics);
  Model shortm = m;
  shortm.duration = 1.0;
  IdealMeasurementSource src(shortm);
  simulate(shortm, src, both);
  std::istringstream in(out.str());
  std::string header, line;
  std::getline(in, header);
  EXPECT_EQ(header.rfind("t,x0,y0,x_1,y_1,theta_1,v_1,w_1,vhat_1,phi_1,beta_1,e_beta_1,lo_beta_1,hi_beta_1", 0), 0u);
  EXPECT_NE(header.find(",alpha_5,e_alpha_5,lo_alpha_5,hi_alpha_5"), std::string::npos);
  const auto columns = std::count(header.begin(), header.end(), ',') + 1;
  EXPECT_EQ(columns, 3 + 5 * 11 + 5 * 4);
  int rows = 0;
  while (std::getline(in, line)) {
    EXPECT_EQ(std::count(line.begin(), line.end(), ',') + 1, columns);
    ++rows;
  }
  EXPECT_EQ(rows, 21);  // 0, 0.05, ..., 1.0 at 20 Hz
}

TEST(Report, HeadingLoopAddsItsColumnsAndEvents) {
  Model m = load_scenario(scenario_path("paper_matlab_d0"));
  m.duration = 1.0;
  std::ostringstream out;
  TrajectoryCsvWriter w(out);
  IdealMeasurementSource src(m);
  simulate(m, src, w);
  std::istringstream in(out.str());
  std::string header, row;
  std::getline(in, header);
  std::getline(in, row);
  EXPECT_NE(header.find(",hi_beta_1,theta_des_1,e_theta_1,lo_theta_1,hi_theta_1,x_2"), std::string::npos) << header;
  EXPECT_EQ(std::count(header.begin(), header.end(), ',') + 1, 3 + 5 * 15 + 5 * 4);
  EXPECT_EQ(std::count(row.begin(), row.end(), ','), std::count(header.begin(), header.end(), ','));
}

}  // namespace
}  // namespace enclose::sim
