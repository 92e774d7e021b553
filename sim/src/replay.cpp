#include "enclose/sim/replay.hpp"
#include "enclose/perception/angles.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "enclose/config/input_checks.hpp"
#include "enclose/sim/measurement_source.hpp"
#include "enclose/sim/simulator.hpp"

namespace enclose::sim {

bool BearingTrack::at(double time, double* phi_out) const {
  if (t.empty() || time < t.front() - 0.1 || time > t.back() + 0.1) return false;
  const auto hi = std::lower_bound(t.begin(), t.end(), time);
  if (hi == t.begin()) {
    *phi_out = phi.front();
    return true;
  }
  if (hi == t.end()) {
    *phi_out = phi.back();
    return true;
  }
  const std::size_t k = hi - t.begin();
  const double f = (time - t[k - 1]) / (t[k] - t[k - 1]);
  *phi_out = io::interpolate_angle(phi[k - 1], phi[k], f);
  return true;
}

BearingTrack read_bearing_track(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open the neighbour's measurements");
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  std::stringstream hs(line);
  for (std::string c; std::getline(hs, c, ',');) header.push_back(c);
  const auto col = [&](const char* name) {
    const auto it = std::find(header.begin(), header.end(), name);
    if (it == header.end())
      throw std::runtime_error(path + ":1: " + name + ": missing column (a measurements.csv of enclose replay)");
    return static_cast<std::size_t>(it - header.begin());
  };
  const std::size_t ct = col("time"), cp = col("phi"), cv = col("valid");
  BearingTrack track;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    std::vector<std::string> cells;
    std::stringstream ls(line);
    for (std::string c; std::getline(ls, c, ',');) cells.push_back(c);
    if (cells.size() <= std::max({ct, cp, cv}))
      throw std::runtime_error(path + ":" + std::to_string(line_no) + ": too few columns");
    if (cells[cv] != "1") continue;
    auto number = [&](std::size_t column, const char* name) {
      const std::optional<double> v = config::parse_finite_number(cells[column]);
      if (!v)
        throw std::runtime_error(path + ":" + std::to_string(line_no) + ": " + name + " = '" + cells[column] +
                                 "': not a finite number");
      return *v;
    };
    const double t = number(ct, "time");
    if (!track.t.empty() && !(t > track.t.back()))
      throw std::runtime_error(path + ":" + std::to_string(line_no) + ": time: must increase");
    track.t.push_back(t);
    track.phi.push_back(number(cp, "phi"));
  }
  return track;
}

void check_controller(const OpenLoopController& c) {
  if (c.robot < 1 || c.robot > c.scenario.n())
    throw std::runtime_error("--robot = " + std::to_string(c.robot) + ": the scenario has robots 1.." +
                             std::to_string(c.scenario.n()));
}

namespace {

/// The true bearings of every robot over a scenario run with ideal measurements.
struct ScenarioBearings : Observer {
  std::vector<double> t;
  std::vector<std::vector<double>> phi;
  void observe(const Model&, const Snapshot& snap) override {
    if (!snap.is_output) return;
    t.push_back(snap.t);
    std::vector<double> p;
    for (const BearingMeasurement& m : snap.truth) p.push_back(m.phi);
    phi.push_back(p);
  }
  double at(double time, int robot) const {
    const std::size_t k = std::min<std::size_t>(
        t.size() - 1, static_cast<std::size_t>(std::lower_bound(t.begin(), t.end(), time) - t.begin()));
    return phi[k][robot];
  }
};

/// Robot I's law, open loop, with its adaptive estimate integrated over the frame times.
class OpenLoopLaw {
 public:
  explicit OpenLoopLaw(const OpenLoopController& c) : c_(c) {
    check_controller(c);
    vhat_ = c.scenario.robots[c.robot - 1].vhat0;
    if (!c.neighbour) {
      Model ideal = c.scenario;
      ideal.measurement = MeasurementKind::ideal;
      ideal.integrator.output_rate = 100;
      IdealMeasurementSource src(ideal);
      simulate(ideal, src, scenario_bearings_);
    }
  }

  OpenLoopCommand command(const perception::Measurement& m, double heading) {
    const RobotSpec& r = c_.scenario.robots[c_.robot - 1];
    control::LawInput in;
    in.t = m.time;
    in.phi = m.phi;
    in.beta = m.beta;
    in.heading = heading;
    in.vhat = vhat_;
    bool have_next = true;
    if (r.law.role == control::Role::follower) {
      if (c_.neighbour)
        have_next = c_.neighbour->at(m.time, &in.phi_next);
      else
        in.phi_next = scenario_bearings_.at(m.time, c_.robot);  // robot I + 1, 0-based
    }
    OpenLoopCommand out;
    out.valid = m.valid && have_next;
    out.e_beta = out.e_alpha = NAN;
    out.phi_next = in.phi_next;
    if (out.valid) {
      const control::LawOutput law = control::enclosing_law(r.law, in);
      vhat_ += law.vhat_dot * std::max(0.0, m.time - last_t_);
      out.v = law.v;
      out.w = law.w;
      out.e_beta = law.e_radial;
      out.e_alpha = law.e_alpha;
    }
    out.vhat = vhat_;
    last_t_ = m.time;
    return out;
  }

 private:
  const OpenLoopController& c_;
  ScenarioBearings scenario_bearings_;
  double vhat_ = 0, last_t_ = 0;
};

double jitter(const std::vector<double>& d) {
  if (d.size() < 2) return 0.0;
  double mean = 0, var = 0;
  for (double x : d) mean += x;
  mean /= d.size();
  for (double x : d) var += (x - mean) * (x - mean);
  return std::sqrt(var / (d.size() - 1));
}

}  // namespace

std::string ReplaySummary::phi_frame() const {
  if (frames_with_pose == frames) return "world";
  if (frames_with_pose == 0)
    return "camera: no camera pose was given (a bag's TF with --tf-frames, its odometry with --odom-topic, or "
           "--telemetry), so phi is measured from the optical axis and beta without the camera's tilt";
  return "world on the " + std::to_string(frames_with_pose) + " frames whose camera pose was known, camera on the " +
         std::to_string(frames - frames_with_pose) + " others";
}

nlohmann::json ReplaySummary::to_json() const {
  const double busy = decode_s + perception_s;
  return {{"frames", frames},
          {"frames_with_camera_pose", frames_with_pose},
          {"phi_frame", phi_frame()},
          {"valid", valid},
          {"detection_rate", frames ? static_cast<double>(valid) / frames : 0.0},
          {"tracked_without_tags", tracked},
          {"jitter_phi_rad", jitter_phi},
          {"jitter_beta_rad", jitter_beta},
          {"jitter_definition", "standard deviation of the change between consecutive valid frames"},
          {"ms_per_frame_decode", frames ? 1e3 * decode_s / frames : 0.0},
          {"ms_per_frame_perception", frames ? 1e3 * perception_s / frames : 0.0},
          {"frames_per_second_decode_and_perceive", busy > 0 ? frames / busy : 0.0},
          {"interrupted", interrupted},
          {"frames_announced", frames_announced ? nlohmann::json(*frames_announced) : nlohmann::json()}};
}

ReplaySummary replay_footage(io::FrameSource& source, const ReplayOptions& options, ReplaySink& sink) {
  std::optional<OpenLoopLaw> law;
  if (options.controller) law.emplace(*options.controller);
  perception::TargetPerception perceive(options.camera, options.target, options.perception);
  ReplaySummary summary;
  summary.frames_announced = source.frame_count();
  std::vector<double> dphi, dbeta;
  std::optional<perception::Measurement> last_valid;
  perception::Frame frame;
  for (;;) {
    if (options.stop && options.stop->load()) {
      summary.interrupted = true;
      break;
    }
    const auto t0 = std::chrono::steady_clock::now();
    if (!source.next(frame)) break;
    if (options.lossy) frame.lossy = *options.lossy;
    const auto t1 = std::chrono::steady_clock::now();
    const perception::Measurement m = perceive.process(frame);
    const auto t2 = std::chrono::steady_clock::now();
    summary.decode_s += std::chrono::duration<double>(t1 - t0).count();
    summary.perception_s += std::chrono::duration<double>(t2 - t1).count();
    ++summary.frames;
    summary.frames_with_pose += frame.pose.known;
    summary.valid += m.valid;
    summary.tracked += m.valid && m.tracked;
    if (m.valid) {
      if (last_valid) {
        dphi.push_back(perception::wrap_pi(m.phi - last_valid->phi));
        dbeta.push_back(m.beta - last_valid->beta);
      }
      last_valid = m;
    } else {
      last_valid.reset();
    }
    if (law) {
      const OpenLoopCommand command = law->command(m, frame.pose.heading);  // heading: telemetry's (0 without)
      sink.frame(frame, m, &command);
    } else {
      sink.frame(frame, m, nullptr);
    }
  }
  summary.jitter_phi = jitter(dphi);
  summary.jitter_beta = jitter(dbeta);
  return summary;
}

}  // namespace enclose::sim
