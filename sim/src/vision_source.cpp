#include "enclose/sim/vision_source.hpp"
#include "enclose/sim/report.hpp"
#include "enclose/perception/angles.hpp"

#include "enclose/sim/background_worker.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "enclose/render/degrade.hpp"
#include "enclose/render/world.hpp"
#include "enclose/sim/dynamics.hpp"
#include "enclose/sim/simulator.hpp"
#include "enclose/sim/vision_config.hpp"

namespace enclose::sim {
namespace {

using perception::wrap_pi;

perception::TargetSpec target_spec(const Model& model) {
  const render::TargetAppearance& look = model.vision.target;
  perception::TargetSpec t;
  t.radius = model.target_radius;
  t.height = look.height;
  t.tag_ids = {look.tags.ids.begin(), look.tags.ids.end()};
  t.tag_size = look.tags.size;
  t.tag_center_height = look.tags.center_height;
  t.rim_reflectance = perception::coat_rim_reflectance(look.gloss, look.fresnel_f0);
  t.coat_f0 = look.fresnel_f0;
  return t;
}

bool active(const VisionFault& f, VisionFault::Kind kind, int robot, double t) {
  return f.kind == kind && f.robot == robot && t >= f.from && t < f.to;
}

bool any_active(const std::vector<VisionFault>& faults, VisionFault::Kind kind, int robot, double t) {
  return std::any_of(faults.begin(), faults.end(), [&](const VisionFault& f) { return active(f, kind, robot, t); });
}

/// A camera inside the target or another robot's body sees nothing (and the renderer
/// refuses such a scene).
bool camera_inside_a_body(const Model& model, const std::vector<Eigen::Vector3d>& pose, int i,
                          const Eigen::Vector2d& target_W) {
  const Eigen::Vector2d p_s = sensor_point(pose[i], model.sensor_offset);
  bool inside = (p_s - target_W).norm() - model.target_radius <= model.vision.mount.near_m;
  for (int j = 0; j < model.n(); ++j)
    inside |= j != i && (p_s - pose[j].head<2>()).norm() - model.vision.robot.radius <= model.vision.mount.near_m;
  return inside;
}

/// `perception: geometry`: what a perfect perception would report of the frame. The
/// target's bearing relative to the optical axis is exact (the true camera yaw); the
/// camera's reported yaw, with the encoders' noise, turns it into the world frame as
/// perception's own bearings are. Seen only where both tangent edges fall inside the
/// pinhole's horizontal field of view (lens distortion ignored: at most a pixel or two
/// at the border).
perception::Measurement exact_perception(const Model& model, const Eigen::Vector3d& pose, double true_pan,
                                         const perception::CameraPose& reported, const Eigen::Vector2d& target_W,
                                         bool sees_nothing, double t) {
  perception::Measurement m;
  m.time = t;
  if (sees_nothing) return m;  // no_target_tag, as a blank image gives
  const BearingMeasurement truth = true_measurement(model, pose, target_W);
  const perception::Intrinsics& k = model.vision.mount.model.intrinsics;
  const double offset = wrap_pi(truth.phi - (pose.z() + true_pan));
  const double left_limit = std::atan2(k.cx + 0.5, k.fx), right_limit = std::atan2(k.width - 0.5 - k.cx, k.fx);
  if (!truth.valid || offset + truth.beta >= left_limit || offset - truth.beta <= -right_limit) {
    m.status = perception::MeasurementStatus::cut_by_border;
    return m;
  }
  m.valid = true;
  m.status = perception::MeasurementStatus::ok;
  m.phi = wrap_pi(offset + reported.yaw);
  m.beta = truth.beta;
  m.g_left = m.phi + m.beta;
  m.g_right = m.phi - m.beta;
  m.quality = 1.0;
  return m;
}

}  // namespace

const VisionLoopState& vision_state(const State& state) {
  const auto* vs = dynamic_cast<const VisionLoopState*>(state.source.get());
  if (!vs)
    throw std::logic_error("vision_state: the run's State has no vision loop (measurement.source is not vision)");
  return *vs;
}

nlohmann::json vision_summary_json(const State& state, const VisionMeasurementSource& source, double wall_time_s) {
  nlohmann::json robots = nlohmann::json::array();
  const VisionLoopState& vs = vision_state(state);
  const LinkState& link = vs.link;
  for (std::size_t i = 0; i < vs.stats.size(); ++i) {
    const VisionRobotStats& s = vs.stats[i];
    const double n = std::max<std::int64_t>(1, s.error_samples);
    nlohmann::json status;
    for (std::size_t k = 0; k < s.status.size(); ++k)
      status[perception::to_string(static_cast<perception::MeasurementStatus>(k))] = s.status[k];
    robots.push_back(
        {{"frames", s.frames},
         {"used", s.valid},
         {"tracked_without_tags", s.tracked},
         {"held", s.held},
         {"outliers_rejected", s.outliers},
         {"unavailable", s.unavailable},
         {"blind_frames", s.blind_frames},
         {"wrong_detections_injected", s.wrong_detections},
         {"messages_lost", link.lost[i]},
         {"messages_stale", link.stale[i]},
         {"camera_inside_a_body", s.inside_target},
         {"perception_status", status},
         {"phi_error", {{"bias", s.sum_phi / n}, {"rms", std::sqrt(s.sum2_phi / n)}, {"max", s.max_phi}}},
         {"beta_error", {{"bias", s.sum_beta / n}, {"rms", std::sqrt(s.sum2_beta / n)}, {"max", s.max_beta}}}});
  }
  // Rendering runs on the main thread; perception on the worker, overlapping it. The rest
  // of the main thread's time: waiting for the last robot's perception, control, logs.
  const VisionTimings& t = source.timings();
  const double other = std::max(0.0, wall_time_s - t.render_s);
  std::ostringstream share;
  share.precision(3);
  share << "render " << t.render_s << " s (main thread), perception " << t.perception_s
        << " s (worker thread, overlapping), the rest of the main thread " << other << " s";
  return {{"robots", robots},
          {"time_split",
           {{"images", t.images},
            {"render_s", t.render_s},
            {"perception_s", t.perception_s},
            {"main_thread_other_s", other},
            {"images_rendered_in_regions", t.region_images},
            {"images_rendered_by_a_second_process", t.remote_images},
            {"images_rerendered_whole", t.full_rerenders},
            {"estimator_s", t.estimator_s},
            {"outside_the_cameras_s", std::max(0.0, wall_time_s - t.measure_s)},
            {"render_ms_per_image", t.images ? 1e3 * t.render_s / t.images : 0.0},
            {"perception_ms_per_image", t.images ? 1e3 * t.perception_s / t.images : 0.0},
            {"share_text", share.str()}}}};
}

/// Region frames are small: llvmpipe draws them fastest on the calling thread, while the
/// perception worker has the other core (9.3x against 8.5x real time with its threads).
render::RendererOptions loop_renderer_options(const Model& model) {
  render::RendererOptions o = model.vision.renderer;
  if (model.vision.loop.render_regions) o.rasterizer_threads = 0;
  return o;
}

void VisionMeasurementSource::set_frame_renderer(std::unique_ptr<FrameRenderer> frames, int robots) {
  remote_ = std::move(frames);
  remote_robots_ = std::clamp(robots, 0, model_.n());
}

VisionMeasurementSource::VisionMeasurementSource(const Model& model, std::ostream* log)
    : model_(model), renderer_(loop_renderer_options(model)), log_(log), worker_(std::make_unique<BackgroundWorker>()) {
  const int n = model.n();
  perception::PerceptionOptions options;
  options.edges.method = model.vision.loop.edge_method;
  // The renderer's images are linear unless the scenario encodes them with the sRGB curve.
  options.edges.transfer = model.vision.degradations.srgb ? perception::Transfer::srgb : perception::Transfer::linear;
  options.tag_interval = model.vision.loop.tag_interval;
  for (int i = 0; i < n; ++i)
    perception_.push_back(
        std::make_unique<perception::TargetPerception>(model.vision.mount.model, target_spec(model), options));
  received_.assign(n, BearingMeasurement{});
  images_.resize(n);
  perceived_.resize(n);
  whole_.assign(n, 0);
  if (log_)
    *log_ << "t,robot,valid,used,status,tracked,held,outlier,phi_meas,beta_meas,phi_true,beta_true,pan,quality\n";
}

VisionMeasurementSource::~VisionMeasurementSource() = default;

std::unique_ptr<SourceState> VisionMeasurementSource::initial_state(const Model& model) const {
  const int n = model.n();
  auto vs = std::make_unique<VisionLoopState>();
  vs->rng.seed(model.seed * 0x9E3779B97F4A7C15ull + 7);
  // The pan starts on the target (each robot is placed knowing where it is).
  const Eigen::Vector2d target0 = model.target.position(0.0);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d& pose = model.robots[i].initial_pose;
    const Eigen::Vector2d to = target0 - sensor_point(pose, model.sensor_offset);
    vs->pan.push_back(wrap_pi(std::atan2(to.y(), to.x()) - pose.z()));
  }
  vs->tracks.assign(n, perception::TrackState{});
  vs->estimator = EstimatorState(n);
  vs->link = LinkState(n);
  vs->stats.resize(n);
  return vs;
}

struct VisionMeasurementSource::Job {
  perception::CameraPose pose;
  cv::Mat gray;
  std::vector<cv::Rect> drawn;
  perception::Measurement measured;
  double render_s = 0, perception_s = 0;
  bool rerendered = false;
};

void VisionMeasurementSource::draw_frame(const Model& model, double t, const render::World& world,
                                         const VisionLoopState& vs, int i, const std::vector<cv::Rect>& regions,
                                         bool blank, Job& job) {
  const auto r0 = std::chrono::steady_clock::now();
  if (any_active(model.vision.loop.faults, VisionFault::Kind::renderer_error, i, t))
    throw RunError("robot " + std::to_string(i + 1) + "'s camera at t = " + std::to_string(t) +
                   " s: the renderer failed (injected fault renderer_error)");
  if (blank) {
    // The lens covered (or the target hidden): a frame with nothing in it.
    job.gray = cv::Mat(model.vision.mount.model.intrinsics.height, model.vision.mount.model.intrinsics.width, CV_8UC1,
                       cv::Scalar(0));
  } else {
    const render::Scene scene = render::camera_view(world, i, model.vision.mount, vs.pan[i]);
    if (model.vision.degradations.any()) {
      const cv::Mat bgr = render::degrade(renderer_.render(scene), model.vision.degradations,
                                          model.seed + 1000003ull * vs.stats[i].frames + i);
      cv::cvtColor(bgr, job.gray, cv::COLOR_BGR2GRAY);
    } else {
      job.gray = renderer_.render_gray(scene, regions);
    }
  }
  job.drawn = regions;
  job.render_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - r0).count();
}

void VisionMeasurementSource::perceive_frame(double t, VisionLoopState& vs, int i, Job& job) {
  // Each camera goes on from its own track in the run's state (a snapshot copies them).
  const auto p0 = std::chrono::steady_clock::now();
  perception::Frame frame;
  frame.image = job.gray;
  frame.time = t;
  frame.pose = job.pose;
  frame.drawn = job.drawn;
  job.measured = perception_[i]->process(frame, vs.tracks[i]);
  job.perception_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - p0).count();
}

void VisionMeasurementSource::render_and_perceive(const Model& model, double t,
                                                  const std::vector<Eigen::Vector3d>& pose, VisionLoopState& vs,
                                                  std::vector<Job>& jobs) {
  const VisionLoopSpec& loop = model.vision.loop;
  const int n = model.n();
  const Eigen::Vector2d target_W = model.target.position(t);
  const render::World world = world_at(model, model.vision, pose, target_W, 0.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  view_.t = t;
  view_.pose = pose;
  view_.pan = vs.pan;
  view_.reported.resize(n);

  // Per robot: the frame is rendered here, and perceived on the worker thread while the
  // next robot's frame renders. Robots are independent within a frame: each has its own
  // perceiver, and robot i + 1's view does not depend on robot i's measurement (the pans
  // move after all are measured). The random draws stay in robot order.
  // (Two workers each rendering and perceiving whole robots, with a renderer each, was
  // tried: slower, 8.0-8.5x against 9.3x. llvmpipe rasterizes one process's contexts under
  // one lock; a FrameRenderer in another process draws in parallel.)
  auto render_frame = [&](int i, const std::vector<cv::Rect>& regions, bool blank) {
    draw_frame(model, t, world, vs, i, regions, blank, jobs[i]);
  };
  auto perceive = [&jobs, &vs, t, this](int i) { perceive_frame(t, vs, i, jobs[i]); };
  // Robot i is perceived on the worker while robot i + 1 renders here: if that throws,
  // the worker must be done with `jobs` and `perceive` before they go.
  const BackgroundWorker::DrainOnExit drain_on_exit(*worker_);
  // Region frames of the first robots are asked of the remote renderer before the loop
  // draws the others, and taken after them: both draw at once. (Perceivers are per robot:
  // the order in which frames reach the worker changes nothing.)
  std::vector<int> remote;
  std::vector<std::vector<cv::Rect>> remote_regions(n);
  auto take_remote = [&](int i) {
    const auto r0 = std::chrono::steady_clock::now();
    cv::Mat gray = remote_->receive();
    jobs[i].render_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - r0).count();
    if (gray.empty()) {
      render_frame(i, remote_regions[i], false);  // the remote renderer failed: drawn here
    } else {
      jobs[i].gray = gray;
      jobs[i].drawn = remote_regions[i];
      ++timings_.remote_images;
    }
    worker_->submit([&perceive, i] { perceive(i); });
  };
  for (int i = 0; i < n; ++i) {
    VisionRobotStats& st = vs.stats[i];
    ++st.frames;
    const bool blind = any_active(loop.faults, VisionFault::Kind::blind, i, t);
    // What the robot's compass and pan encoder report: the truth plus their noise.
    const double heading = pose[i].z() + loop.heading_noise * gauss(vs.rng);
    const double pan = vs.pan[i] + loop.pan_noise * gauss(vs.rng);
    jobs[i].pose = perception::CameraPose::of(heading, pan, model.vision.mount.tilt, model.vision.mount.height);
    view_.reported[i] = jobs[i].pose;
    const bool inside = camera_inside_a_body(model, pose, i, target_W);  // a blank frame, counted
    if (inside) ++st.inside_target;
    st.blind_frames += blind;
    if (loop.geometric_perception) {
      jobs[i].measured = exact_perception(model, pose[i], vs.pan[i], jobs[i].pose, target_W, blind || inside, t);
      continue;
    }
    // Degradations (noise, blur) spread pixels across the regions' borders: whole frames.
    std::vector<cv::Rect> regions;
    if (!blind && !inside && loop.render_regions && !model.vision.degradations.any())
      regions = perception_[i]->planned_reads(vs.tracks[i], jobs[i].pose, t);
    timings_.region_images += !regions.empty();
    // (A renderer fault is raised by render_frame(), here.)
    if (remote_ && i < remote_robots_ && !regions.empty() &&
        !any_active(loop.faults, VisionFault::Kind::renderer_error, i, t) &&
        remote_->request(t, pose, i, vs.pan[i], regions)) {
      remote.push_back(i);
      remote_regions[i] = regions;
      continue;
    }
    render_frame(i, regions, blind || inside);
    worker_->submit([&perceive, i] { perceive(i); });
  }
  // Taken after the loop's own frames: taking each as soon as one of those is drawn (for
  // its perception to overlap) waited on the process more than it saved (3.8-3.9 s against
  // 3.5-3.7 s for 40 s of the Gazebo run).
  for (int i : remote) take_remote(i);
  worker_->wait();
  // The tags put an edge outside the drawn regions: the whole image after all.
  for (int i = 0; i < n; ++i)
    if (jobs[i].measured.needs_full_frame) {
      jobs[i].rerendered = true;
      render_frame(i, {}, false);
      perceive(i);
    }
}

void VisionMeasurementSource::measure(const Model& model, double t, const std::vector<Eigen::Vector3d>& pose,
                                      SourceState* state, std::vector<BearingMeasurement>& out) {
  VisionLoopState& vs = source_state<VisionLoopState>(state, "VisionMeasurementSource");
  const auto m0 = std::chrono::steady_clock::now();
  const VisionLoopSpec& loop = model.vision.loop;
  const int n = model.n();
  const bool first = vs.last_t < 0;
  const double dt = first ? 1.0 / model.integrator.control_rate : t - vs.last_t;
  vs.last_t = t;
  out.assign(n, BearingMeasurement{});
  const Eigen::Vector2d target_W = model.target.position(t);

  std::vector<Job> jobs(n);
  render_and_perceive(model, t, pose, vs, jobs);
  const auto e0 = std::chrono::steady_clock::now();

  // Per robot in order: what the measurements do (deterministic whatever ran where).
  for (int i = 0; i < n; ++i) {
    VisionRobotStats& st = vs.stats[i];
    perception::Measurement& pm = jobs[i].measured;
    timings_.render_s += jobs[i].render_s;
    timings_.perception_s += jobs[i].perception_s;
    ++timings_.images;
    timings_.full_rerenders += jobs[i].rerendered;
    ++st.status[static_cast<std::size_t>(pm.status)];
    for (const VisionFault& f : loop.faults)
      if (pm.valid && active(f, VisionFault::Kind::wrong_detection, i, t)) {
        pm.phi = wrap_pi(pm.phi + f.phi_offset);
        ++st.wrong_detections;
      }

    const BearingMeasurement truth = true_measurement(model, pose[i], target_W);
    const Estimate estimate = estimate_bearing(model, loop, i, pose[i], pm.valid, pm.phi, pm.beta, vs.estimator);
    const BearingMeasurement& m = estimate.m;
    const bool outlier = estimate.outlier;
    st.outliers += outlier;
    if (estimate.used) {
      ++st.valid;
      st.tracked += pm.tracked;
      const double ep = wrap_pi(m.phi - truth.phi), eb = m.beta - truth.beta;
      st.sum_phi += ep;
      st.sum2_phi += ep * ep;
      st.max_phi = std::max(st.max_phi, std::abs(ep));
      st.sum_beta += eb;
      st.sum2_beta += eb * eb;
      st.max_beta = std::max(st.max_beta, std::abs(eb));
      ++st.error_samples;
    } else if (estimate.held) {
      ++st.held;
    } else {
      ++st.unavailable;
    }
    out[i] = m;

    // The pan servo follows the prediction while the measurement is held.
    if (m.valid) vs.pan[i] = servo_pan(loop, vs.pan[i], pose[i].z(), m.phi, dt);
    if (log_)
      *log_ << csv(t) << "," << i + 1 << "," << pm.valid << "," << (pm.valid && !outlier) << ","
            << perception::to_string(pm.status) << "," << pm.tracked << "," << (vs.estimator.held_frames[i] > 0) << ","
            << outlier << "," << csv(m.valid ? m.phi : NAN) << "," << csv(m.valid ? m.beta : NAN) << ","
            << csv(truth.phi) << "," << csv(truth.beta) << "," << csv(vs.pan[i]) << "," << csv(pm.quality) << "\n";
    images_[i] = jobs[i].gray;
    whole_[i] = !loop.geometric_perception && jobs[i].drawn.empty();  // geometry: no image at all
    perceived_[i] = pm;
  }
  // The neighbour link for this frame (a fault may hold a robot's messages back).
  std::vector<char> down;  // empty: no fault, no robot's link down
  if (!loop.faults.empty())
    for (int i = 0; i < n; ++i) down.push_back(any_active(loop.faults, VisionFault::Kind::link_down, i, t));
  transmit_bearings(model.link, t, dt, first, out, down, vs.rng, vs.link);
  const auto m1 = std::chrono::steady_clock::now();
  timings_.estimator_s += std::chrono::duration<double>(m1 - e0).count();
  timings_.measure_s += std::chrono::duration<double>(m1 - m0).count();
}

const std::vector<BearingMeasurement>* VisionMeasurementSource::communicated(double t, const SourceState* state) {
  received_bearings(model_.link, t, source_state<const VisionLoopState>(state, "VisionMeasurementSource").link,
                    received_);
  return &received_;
}

std::unique_ptr<MeasurementSource> make_measurement_source(const Model& model) {
  if (model.measurement == MeasurementKind::vision) return std::make_unique<VisionMeasurementSource>(model);
  return std::make_unique<IdealMeasurementSource>(model);
}

}  // namespace enclose::sim
