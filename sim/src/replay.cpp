#include "enclose/sim/replay.hpp"
#include "enclose/perception/angles.hpp"

#include <algorithm>
#include <chrono>
#include <ctime>
#include <deque>
#include <exception>
#include <future>
#include <memory>
#include <thread>
#include <utility>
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
    return "camera: no camera pose was known (no TF holding the images' frame, no --odom-topic, no --telemetry), so "
           "phi is measured from the optical axis and beta without the camera's tilt";
  return "world on the " + std::to_string(frames_with_pose) + " frames whose camera pose was known, camera on the " +
         std::to_string(frames - frames_with_pose) + " others";
}

nlohmann::json ReplaySummary::to_json() const {
  auto ms_per = [](double s, std::size_t n) { return n ? 1e3 * s / static_cast<double>(n) : 0.0; };
  return {
      {"frames", frames},
      {"frames_with_camera_pose", frames_with_pose},
      {"phi_frame", phi_frame()},
      {"valid", valid},
      {"detection_rate", frames ? static_cast<double>(valid) / frames : 0.0},
      {"tracked_without_tags", tracked},
      {"jitter_phi_rad", jitter_phi},
      {"jitter_beta_rad", jitter_beta},
      {"jitter_definition", "standard deviation of the change between consecutive valid frames"},
      {"ms_per_frame_decode", ms_per(decode_s, frames)},
      {"ms_per_frame_perception", ms_per(perception_s(), frames)},
      {"ms_per_frame_acquisition", ms_per(acquisition_s, frames_acquiring)},
      {"ms_per_frame_tracking", ms_per(tracking_s, frames_tracking)},
      {"frames_acquiring", frames_acquiring},
      {"frames_tracking", frames_tracking},
      {"frames_perceived_again", frames_perceived_again},
      {"coarse_looks_redone", coarse_looks_redone},
      {"tag_looks",
       {{"none", tag_looks[0]}, {"coarse", tag_looks[1]}, {"first", tag_looks[2]}, {"full", tag_looks[3]}}},
      {"perception_threads", threads},
      {"cost_definition",
       "ms of the reading thread's wall time per frame to decode; of the perception threads' CPU time per frame to "
       "perceive, all frames and those perceived with no track (acquisition) and with one (tracking); "
       "frames_perceived_again: perceived ahead on a worker from a state the frame before changed, or with a "
       "coarse tag look a first look after it overturned; coarse_looks_redone: frames whose coarse tag look found "
       "nothing where the next first look found the target, perceived again with a first look; tag_looks: frames by "
       "the tag search they got (none while tracking between tag reads; coarse, first look, full read)"},
      {"wall_s", wall_s},
      {"frames_per_second", wall_s > 0 ? frames / wall_s : 0.0},
      {"interrupted", interrupted},
      {"frames_announced", frames_announced ? nlohmann::json(*frames_announced) : nlohmann::json()}};
}

namespace {

double thread_cpu_s() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

/// One frame perceived: its measurement, the track state it leaves, its CPU time.
struct Perceived {
  perception::Measurement m;
  perception::TrackState after;
  double cpu_s = 0;
};

Perceived perceive_from(perception::TargetPerception& perceiver, const perception::Frame& frame,
                        perception::TrackState from) {
  const double c0 = thread_cpu_s();
  Perceived r;
  r.m = perceiver.process(frame, from);
  r.after = std::move(from);
  r.cpu_s = thread_cpu_s() - c0;
  return r;
}

/// A frame between its decoding and its sink call; perceived ahead, on worker
/// `perceiver`, from the track state `from` when `ahead` is valid, or perceived already
/// (`done`, from `from`) to confirm a coarse look before it.
struct InFlight {
  perception::Frame frame;
  perception::TrackState from;
  std::future<Perceived> ahead;
  std::optional<Perceived> done;
  int perceiver = -1;
  bool no_coarse_look = false;  ///< a first look after it found the target: this one takes one too
};

/// Decodes and perceives frames in their order through the one track state a single
/// perceiver would hold, several at once while that state is acquiring
/// (ReplayOptions::threads): the reading thread decodes ahead and hands each frame to a
/// free worker; a frame's measurement from a worker is kept only where the worker
/// started from the state the frame before left, else it is perceived again.
///
/// Acquiring, most frames take a coarse tag look (PerceptionOptions::
/// acquisition_first_look_every). One that finds nothing is held until the next frame
/// with a first look is perceived: where that one finds the target, the frames up to it
/// are perceived again with a first look. The rule reads only frames and the acquiring
/// state, so every thread count gives the measurements one thread gives.
class OrderedPerception {
 public:
  OrderedPerception(const ReplayOptions& options, int threads, io::FrameSource& source, ReplaySummary& summary)
      : workers_(threads > 1 ? threads : 0),
        first_look_every_(options.perception.acquisition_first_look_every),
        target_(options.target),
        source_(source),
        summary_(summary),
        lossy_(options.lossy) {
    // Perceiver 0 is the reading thread's; 1..workers_ the workers'. A perceiver keeps no
    // track of its own here (each frame's comes in), only its detector's working memory.
    // Each takes libapriltag 80-90 ms to make (its decoding table): the workers' are made
    // in the background, and a worker takes frames once its perceiver is there (a short
    // clip that is tracked from its first frames never waits for them).
    auto make = [camera = options.camera, target = options.target, perception = options.perception] {
      return std::make_unique<perception::TargetPerception>(camera, target, perception);
    };
    perceivers_.resize(workers_ + 1);
    for (int i = 1; i <= workers_; ++i) made_.push_back(std::async(std::launch::async, make));
    perceivers_[0] = make();
    owner_.assign(perceivers_.size(), nullptr);
  }
  ~OrderedPerception() {
    for (InFlight& f : window_)
      if (f.ahead.valid()) f.ahead.wait();
  }
  OrderedPerception(const OrderedPerception&) = delete;
  OrderedPerception& operator=(const OrderedPerception&) = delete;

  /// The next frame, perceived: false at the footage's end. The frame stays valid until
  /// the next call.
  bool next(const perception::Frame** frame, Perceived* out) {
    if (!window_.empty()) window_.pop_front();
    fill();
    if (window_.empty()) {
      // A source that failed midway: every frame decoded before it has gone to the sink.
      if (source_error_) std::rethrow_exception(std::exchange(source_error_, nullptr));
      return false;
    }
    InFlight& f = window_.front();
    const bool acquiring = !state_.track;
    std::optional<Perceived> r = take(f);
    if (!r) r = perceive(f);
    if (acquiring && r->m.tag_look == perception::TagLook::coarse && !r->after.track) {
      if (const InFlight* g = next_first_look_finding_the_target()) {
        for (InFlight& h : window_) {
          if (&h == g) break;
          h.no_coarse_look = true;
        }
        ++summary_.coarse_looks_redone;
        r = perceive(f);
      }
    }
    (acquiring ? summary_.acquisition_s : summary_.tracking_s) += r->cpu_s;
    ++(acquiring ? summary_.frames_acquiring : summary_.frames_tracking);
    ++summary_.tag_looks[static_cast<std::size_t>(r->m.tag_look)];
    state_ = r->after;
    *frame = &f.frame;
    *out = std::move(*r);
    return true;
  }

 private:
  bool ahead_possible() const { return workers_ > 0 && !state_.track; }

  /// Decoded frames held: while acquiring, two per worker and enough to reach the next
  /// first look, so a worker that finishes finds one waiting while another is on a full
  /// read (several coarse looks' time; with one per worker vtest.avi's replay took 4.85 s
  /// against 4.06); one while a track chains each frame to the last.
  std::size_t depth() const {
    return ahead_possible() ? static_cast<std::size_t>(2 * workers_ + first_look_every_) : 1;
  }

  /// Decodes up to depth() frames and starts the held frames no worker has on free ones.
  void fill() {
    while (!source_done_ && window_.size() < depth()) decode_one();
    start_ahead();
  }

  /// One more frame into the window: false at the footage's end (or a source error,
  /// thrown once the frames before it are out).
  bool decode_one() {
    if (source_done_) return false;
    const auto t0 = std::chrono::steady_clock::now();
    window_.emplace_back();
    perception::Frame& frame = window_.back().frame;
    bool got = false;
    try {
      got = source_.next(frame);
    } catch (...) { source_error_ = std::current_exception(); }
    if (got) {
      if (lossy_) frame.lossy = *lossy_;
      frame.index = decoded_++;
    } else {
      window_.pop_back();
      source_done_ = true;
    }
    summary_.decode_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    start_ahead();
    return got;
  }

  /// `f`'s measurement perceived ahead (or to confirm a coarse look), where it was
  /// perceived from the state the frame before left and with the look it needs.
  std::optional<Perceived> take(InFlight& f) {
    if (f.ahead.valid()) {
      // While its worker runs, keep the others busy and decode ahead.
      while (f.ahead.wait_for(std::chrono::microseconds(300)) != std::future_status::ready) fill();
      f.done = f.ahead.get();
      if (owner_[f.perceiver] == &f) owner_[f.perceiver] = nullptr;  // (it may have had a frame since)
    }
    std::optional<Perceived> r = std::exchange(f.done, std::nullopt);
    if (r && (f.from != state_ || (f.no_coarse_look && r->m.tag_look == perception::TagLook::coarse))) {
      ++summary_.frames_perceived_again;  // the frame before it started a track, or a coarse look was redone
      r.reset();
    }
    return r;
  }

  /// `f` perceived on the reading thread from the state the frame before left.
  Perceived perceive(InFlight& f) {
    if (!f.no_coarse_look) return perceive_from(*perceivers_[0], f.frame, state_);
    perception::Frame again = f.frame;  // (a worker may be reading f.frame)
    again.no_coarse_look = true;
    return perceive_from(*perceivers_[0], again, state_);
  }

  /// The next frame after the front one whose look is at least a first look, perceived
  /// from the acquiring state (kept there for its turn), where it finds the target or one
  /// of its tags; else none (also at the footage's end).
  const InFlight* next_first_look_finding_the_target() {
    for (std::size_t i = 1;; ++i) {
      if (i == window_.size() && !decode_one()) return nullptr;
      InFlight& g = window_[i];
      if (!g.no_coarse_look && perceivers_[0]->acquisition_look(g.frame) == perception::TagLook::coarse) continue;
      std::optional<Perceived> r = take(g);
      if (!r) r = perceive(g);
      // Found: a track started, or a tag of the target read (the frames before it then
      // read theirs too, and end as a first look would end them, measured or not).
      const bool found = r->after.track.has_value() || perception::reads_a_tag_of(target_, r->m.tags);
      g.done = std::move(r);
      g.from = state_;
      g.perceiver = 0;  // perceived: no worker takes it again
      return found ? &g : nullptr;
    }
  }

  void start_ahead() {
    if (!ahead_possible()) return;
    for (InFlight& f : window_) {
      if (f.ahead.valid() || f.perceiver >= 0) continue;  // started (or perceived) already
      const int k = free_worker();
      if (k < 0) return;
      owner_[k] = &f;
      f.perceiver = k;
      f.from = state_;
      f.ahead = std::async(std::launch::async, perceive_from, std::ref(*perceivers_[k]), std::cref(f.frame), f.from);
    }
  }

  /// A worker whose last frame is perceived (its result waits in the frame's future).
  int free_worker() {
    for (int k = 1; k <= workers_; ++k) {
      if (!perceivers_[k]) {
        std::future<std::unique_ptr<perception::TargetPerception>>& m = made_[k - 1];
        if (m.wait_for(std::chrono::seconds(0)) != std::future_status::ready) continue;
        perceivers_[k] = m.get();
      }
      if (!owner_[k] || owner_[k]->ahead.wait_for(std::chrono::seconds(0)) == std::future_status::ready) return k;
    }
    return -1;
  }

  int workers_;
  int first_look_every_;
  perception::TargetSpec target_;
  io::FrameSource& source_;
  ReplaySummary& summary_;
  std::optional<bool> lossy_;
  std::vector<std::unique_ptr<perception::TargetPerception>> perceivers_;
  std::vector<std::future<std::unique_ptr<perception::TargetPerception>>> made_;  ///< the workers', being made
  std::vector<InFlight*> owner_;  ///< per perceiver: the frame it was last given, until consumed
  std::deque<InFlight> window_;
  perception::TrackState state_;
  std::int64_t decoded_ = 0;
  bool source_done_ = false;
  std::exception_ptr source_error_;
};

int threads_for(const ReplayOptions& options) {
  if (options.threads < 0)
    throw std::runtime_error("replay: threads = " + std::to_string(options.threads) + ": must be >= 0");
  if (options.threads > 0) return options.threads;
  return static_cast<int>(std::clamp(std::thread::hardware_concurrency(), 1u, 8u));
}

}  // namespace

ReplaySummary replay_footage(io::FrameSource& source, const ReplayOptions& options, ReplaySink& sink) {
  const auto start = std::chrono::steady_clock::now();
  std::optional<OpenLoopLaw> law;
  if (options.controller) law.emplace(*options.controller);
  ReplaySummary summary;
  summary.threads = threads_for(options);
  summary.frames_announced = source.frame_count();
  OrderedPerception perceive(options, summary.threads, source, summary);
  std::vector<double> dphi, dbeta;
  std::optional<perception::Measurement> last_valid;
  const perception::Frame* next_frame = nullptr;
  Perceived r;
  for (;;) {
    if (options.stop && options.stop->load()) {
      summary.interrupted = true;
      break;
    }
    if (!perceive.next(&next_frame, &r)) break;
    const perception::Frame& frame = *next_frame;
    const perception::Measurement& m = r.m;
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
  summary.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

}  // namespace enclose::sim
