// enclose footage make: rendered footage (video, calibration, telemetry, truth) of one
// robot's camera, for enclose replay.
// enclose replay FOOTAGE --calib CAMERA.yaml: perception on recorded footage, and
// optionally the commands one robot's law would issue from it (open loop).
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>

#include "commands.hpp"
#include "output_files.hpp"
#include "draw_measurement.hpp"
#include "enclose/perception/calibration.hpp"
#include "enclose/perception/frame_source.hpp"
#include "enclose/perception/image_io.hpp"
#include "enclose/perception/input_checks.hpp"
#include "enclose/sim/rendered_footage.hpp"
#include "enclose/sim/report.hpp"
#include "enclose/sim/scenario.hpp"
#include "enclose/sim/simulator.hpp"

namespace fs = std::filesystem;

namespace enclose::tools {
namespace {


/// Draws a frame's perception: edges (green if valid), tags, the bearings.
cv::Mat annotate(const cv::Mat& image, const perception::Measurement& m) {
  cv::Mat out;
  if (image.channels() == 1) cv::cvtColor(image, out, cv::COLOR_GRAY2BGR);
  else out = image.clone();
  draw_measurement(out, m);
  char text[160];
  std::snprintf(text, sizeof text, "t %.3f  %s%s  phi %.4f  beta %.4f  q %.2f", m.time, perception::to_string(m.status),
                m.tracked ? " (tracked)" : "", m.phi, m.beta, m.quality);
  cv::rectangle(out, {0, 0}, {out.cols, 22}, cv::Scalar(0, 0, 0), cv::FILLED);
  cv::putText(out, text, {6, 16}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  return out;
}

/// A measurements.csv of another robot (its phi by time), for the neighbour's bearing.
struct BearingTrack {
  std::vector<double> t, phi;
  bool at(double time, double* out) const {
    if (t.empty() || time < t.front() - 0.1 || time > t.back() + 0.1) return false;
    const auto hi = std::lower_bound(t.begin(), t.end(), time);
    if (hi == t.begin()) { *out = phi.front(); return true; }
    if (hi == t.end()) { *out = phi.back(); return true; }
    const std::size_t k = hi - t.begin();
    const double f = (time - t[k - 1]) / (t[k] - t[k - 1]);
    *out = perception::interpolate_angle(phi[k - 1], phi[k], f);
    return true;
  }
};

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
    if (it == header.end()) throw std::runtime_error(path + ":1: " + name + ": missing column (a measurements.csv of enclose replay)");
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
    if (cells.size() <= std::max({ct, cp, cv})) throw std::runtime_error(path + ":" + std::to_string(line_no) + ": too few columns");
    if (cells[cv] != "1") continue;
    auto number = [&](std::size_t column, const char* name) {
      const std::optional<double> v = perception::parse_finite_number(cells[column]);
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

/// The true bearings of every robot over a scenario run with ideal measurements.
struct ScenarioBearings : sim::Observer {
  std::vector<double> t;
  std::vector<std::vector<double>> phi;
  void observe(const sim::Model&, const sim::Snapshot& snap) override {
    if (!snap.is_output) return;
    t.push_back(snap.t);
    std::vector<double> p;
    for (const sim::Measurement& m : snap.truth) p.push_back(m.phi);
    phi.push_back(p);
  }
};

}  // namespace

Command add_footage_command(CLI::App& app) {
  struct Options {
    std::string scenario = data_path("datasets/footage/sample_clip.yaml");
    std::string out;
    int robot = 1;
    double duration = 10;
    double fps = 30;
  };
  auto opt = std::make_shared<Options>();
  CLI::App* footage = app.add_subcommand("footage", "Rendered footage for enclose replay");
  footage->require_subcommand(1);
  CLI::App* make = footage->add_subcommand("make", "Render one robot's camera over a scenario as a video with telemetry");
  make->add_option("scenario", opt->scenario, "Scenario YAML (camera, scene and degradations from it)");
  make->add_option("--out", opt->out,
                   "Output folder (created; its parent must exist; an earlier clip's files there are removed)")
      ->required();
  make->add_option("--robot", opt->robot, "Robot number (1-based)")->check(CLI::Range(1, 1000));
  make->add_option("--duration", opt->duration, "Seconds of footage")->check(finite_in(0, 86400, true, "seconds"));
  make->add_option("--fps", opt->fps, "Frame rate")->check(finite_in(0, 1000, true, "Hz"));
  return [opt]() {
    // The frames' poses are simulated before the first is rendered: bound how many.
    constexpr double kMaxFrames = 1e6;
    if (opt->duration * opt->fps > kMaxFrames) {
      std::ostringstream msg;
      msg << "--duration " << opt->duration << " s at --fps " << opt->fps << " is " << opt->duration * opt->fps
          << " frames: at most " << kMaxFrames << " in one clip";
      throw std::runtime_error(msg.str());
    }
    const sim::Model model = sim::load_scenario(opt->scenario);
    sim::FootageOptions fo;
    fo.robot = opt->robot - 1;
    fo.fps = opt->fps;
    fo.duration = opt->duration;
    sim::RenderedFrameSource source(model, fo);
    make_output_dir(opt->out, "--out");
    const fs::path out = fs::absolute(opt->out);
    const FolderLock lock(out, "enclose footage make");
    clear_outputs(out, {"clip.mp4", "camera.yaml", "telemetry.csv", "truth.csv"});
    write_text(out / "camera.yaml", perception::ros_camera_info_yaml(model.vision.mount.model,
                                                                     model.name + "_robot" + std::to_string(opt->robot)));
    RowFile telemetry(out / "telemetry.csv", 10);
    telemetry.stream() << "time,pan,tilt,heading,x,y\n";
    telemetry.flush();
    RowFile truth(out / "truth.csv", 10);
    truth.stream() << "time,phi,beta,phi_C,rho,visible_fraction\n";
    truth.flush();
    cv::VideoWriter video = open_mp4_writer(out / "clip.mp4", opt->fps, source.size());
    perception::Frame frame;
    std::size_t frames = 0;
    // Ctrl-C or SIGTERM stops at the next frame; the container is closed, so the clip
    // stays playable, and both CSVs end on whole rows.
    const StopSignals stop;
    while (!stop.requested() && source.next(frame)) {
      video.write(frame.image);
      const perception::TelemetrySample s = source.telemetry();
      telemetry.stream() << s.time << "," << s.pan << "," << s.tilt << "," << s.heading << "," << s.x << "," << s.y << "\n";
      const render::GroundTruth& g = source.truth();
      truth.stream() << frame.time << "," << g.phi_W << "," << g.beta << "," << g.phi_C << "," << g.rho << ","
                     << g.visible_fraction << "\n";
      if (++frames % 30 == 0) {
        telemetry.flush();
        truth.flush();
      }
    }
    video.release();
    check_video_written(out / "clip.mp4", frames);
    telemetry.flush();
    truth.flush();
    std::cout << "wrote " << frames << " frames of robot " << opt->robot << " to " << out.string()
              << "/{clip.mp4, camera.yaml, telemetry.csv, truth.csv}" << (stop.requested() ? ", interrupted" : "") << "\n";
    return stop.requested() ? stop.exit_code() : 0;
  };
}

Command add_replay_command(CLI::App& app) {
  struct Options {
    std::string footage, calib, telemetry, times, out = "replay", target_tags, controller, neighbour, method = "area";
    double fps = 0, target_radius = 1.0, target_height = 1.2, tag_size = 0.3, tag_height = 0.6;
    int robot = 0;
    bool no_video = false, strict = false;
  };
  auto opt = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand("replay", "Perception on recorded footage (and the commands a law would issue)");
  cmd->add_option("footage", opt->footage, "A video file or a folder of PNG/JPEG images")->required();
  cmd->add_option("--calib", opt->calib, "Camera calibration (ROS camera_info or OpenCV FileStorage YAML)")->required();
  cmd->add_option("--telemetry", opt->telemetry, "CSV: time, pan, heading [, tilt, x, y] (datasets/README.md)");
  cmd->add_option("--fps", opt->fps, "Frame rate of an image folder (or override a video's)")
      ->check(finite_in(0, 1000, true, "Hz"));
  cmd->add_option("--times", opt->times, "Image folder: one time [s] per image, per line");
  cmd->add_option("--target-tags", opt->target_tags, "Target tag ids, comma-separated (default 0-5)");
  cmd->add_option("--target-radius", opt->target_radius, "r0 [m]")->check(finite_in(0, 1000, true, "m"));
  cmd->add_option("--target-height", opt->target_height, "[m]")->check(finite_in(0, 1000, true, "m"));
  cmd->add_option("--tag-size", opt->tag_size, "Black-square edge of the target's tags [m]")
      ->check(finite_in(0, 100, true, "m"));
  cmd->add_option("--tag-height", opt->tag_height, "Height of the tags' centres [m]")->check(finite_in(0, 1000, false, "m"));
  cmd->add_option("--method", opt->method, "Edge method: canny, gradient, area");
  cmd->add_option("--out", opt->out,
                  "Output folder (default replay/; an earlier replay's files there are removed first)");
  cmd->add_flag("--no-video", opt->no_video, "skip annotated.mp4");
  cmd->add_flag("--strict", opt->strict,
                "exit 3 when the footage ends before the frames its container announces (a truncated video)");
  cmd->add_option("--controller", opt->controller, "Scenario whose law to run open loop on the measurements");
  cmd->add_option("--robot", opt->robot, "With --controller: which robot's law (1-based)")->check(CLI::Range(1, 1000));
  cmd->add_option("--neighbour", opt->neighbour, "With --controller: measurements.csv of robot I+1 (else from the scenario)");
  return [opt]() {
    perception::CameraModel camera = perception::load_calibration(opt->calib);
    perception::TargetSpec target;
    target.radius = opt->target_radius;
    target.height = opt->target_height;
    target.tag_size = opt->tag_size;
    target.tag_center_height = opt->tag_height;
    if (!opt->target_tags.empty()) target.tag_ids = parse_tag_ids(opt->target_tags, "--target-tags");
    parse_for("target", [&] { perception::validate(target); });
    perception::PerceptionOptions po;
    po.edges.method = parse_for("--method", [&] { return perception::parse_edge_method(opt->method); });
    std::unique_ptr<perception::FrameSource> source = perception::open_footage(opt->footage, opt->fps, opt->times);
    const std::optional<std::size_t> announced = source->frame_count();
    const perception::Intrinsics& K = camera.intrinsics;
    if (source->size() != cv::Size(K.width, K.height))
      throw std::runtime_error(opt->calib + ": image size " + std::to_string(K.width) + "x" + std::to_string(K.height) +
                               " differs from the footage's " + std::to_string(source->size().width) + "x" +
                               std::to_string(source->size().height) + " (" + opt->footage + ")");
    perception::Telemetry telemetry;
    if (!opt->telemetry.empty()) {
      telemetry = perception::load_telemetry(opt->telemetry);
      source = std::make_unique<perception::WithTelemetry>(std::move(source), telemetry);
    }
    // The controller, open loop: robot I's law on these measurements.
    std::optional<sim::Model> model;
    BearingTrack neighbour;
    ScenarioBearings scenario_bearings;
    if (!opt->controller.empty()) {
      model = sim::load_scenario(opt->controller);
      if (opt->robot < 1 || opt->robot > model->n())
        throw std::runtime_error("--robot = " + std::to_string(opt->robot) + ": the scenario has robots 1.." +
                                 std::to_string(model->n()));
      if (!opt->neighbour.empty()) {
        neighbour = read_bearing_track(opt->neighbour);
      } else {
        sim::Model ideal = *model;
        ideal.measurement = sim::MeasurementKind::ideal;
        ideal.integrator.output_rate = 100;
        sim::IdealMeasurementSource src(ideal);
        sim::simulate(ideal, src, scenario_bearings);
      }
    } else if (opt->robot != 0 || !opt->neighbour.empty()) {
      throw std::runtime_error("--robot and --neighbour go with --controller");
    }

    make_output_dir(opt->out, "--out");
    const fs::path out = fs::absolute(opt->out);
    // Row files: whole rows on disk after any stop, a write error fails the replay at once.
    // commands.csv of an earlier replay with --controller must not survive one without.
    const FolderLock lock(out, "enclose replay");
    clear_outputs(out, {"measurements.csv", "commands.csv", "summary.json", "annotated.mp4"});
    RowFile measurements(out / "measurements.csv", 10);
    std::ostream& csv = measurements.stream();
    csv << "time,phi,beta,valid,status,tracked,quality,sigma_phi,sigma_beta,left_u0,left_slope,left_v_ref,right_u0,"
           "right_slope,right_v_ref,tags\n";
    measurements.flush();
    std::unique_ptr<RowFile> command_file;
    if (model) {
      command_file = std::make_unique<RowFile>(out / "commands.csv", 10);
      command_file->stream() << "time,valid,v,w,vhat,e_beta,e_alpha,phi_next\n";
      command_file->flush();
    }
    cv::VideoWriter video;
    const double video_fps = opt->fps > 0 ? opt->fps : 30.0;
    if (!opt->no_video) video = open_mp4_writer(out / "annotated.mp4", video_fps, source->size());

    perception::TargetPerception perceive(camera, target, po);
    const StopSignals stop;
    std::size_t frames = 0, valid = 0, tracked = 0;
    double perceive_s = 0, decode_s = 0, vhat = model ? model->robots[opt->robot - 1].vhat0 : 0.0, last_t = 0;
    std::vector<double> dphi, dbeta;
    std::optional<perception::Measurement> last_valid;
    perception::Frame frame;
    for (;;) {
      if (stop.requested()) break;
      const auto t0 = std::chrono::steady_clock::now();
      if (!source->next(frame)) break;
      const auto t1 = std::chrono::steady_clock::now();
      const perception::Measurement m = perceive.process(frame);
      const auto t2 = std::chrono::steady_clock::now();
      decode_s += std::chrono::duration<double>(t1 - t0).count();
      perceive_s += std::chrono::duration<double>(t2 - t1).count();
      ++frames;
      valid += m.valid;
      tracked += m.valid && m.tracked;
      if (m.valid) {
        if (last_valid) {
          dphi.push_back(std::remainder(m.phi - last_valid->phi, 2 * M_PI));
          dbeta.push_back(m.beta - last_valid->beta);
        }
        last_valid = m;
      } else {
        last_valid.reset();
      }
      std::string tags;
      for (const perception::TagDetection& t : m.tags) tags += (tags.empty() ? "" : " ") + std::to_string(t.id);
      csv << m.time << "," << m.phi << "," << m.beta << "," << m.valid << "," << perception::to_string(m.status) << ","
          << m.tracked << "," << m.quality << "," << m.sigma_phi << "," << m.sigma_beta << "," << m.left.u0 << ","
          << m.left.slope << "," << m.left.v_ref << "," << m.right.u0 << "," << m.right.slope << "," << m.right.v_ref
          << "," << tags << "\n";
      if (model) {
        const sim::RobotSpec& r = model->robots[opt->robot - 1];
        control::LawInput in;
        in.t = m.time;
        in.phi = m.phi;
        in.beta = m.beta;
        in.heading = frame.pose.heading;  // from the telemetry (0 without it)
        in.vhat = vhat;
        bool have_next = true;
        if (r.law.role == control::Role::follower) {
          if (!opt->neighbour.empty()) {
            have_next = neighbour.at(m.time, &in.phi_next);
          } else {
            const auto& bt = scenario_bearings.t;
            const std::size_t k = std::min<std::size_t>(
                bt.size() - 1, static_cast<std::size_t>(std::lower_bound(bt.begin(), bt.end(), m.time) - bt.begin()));
            in.phi_next = scenario_bearings.phi[k][opt->robot];
          }
        }
        const bool ok = m.valid && have_next;
        control::LawOutput law;
        if (ok) {
          law = control::enclosing_law(r.law, in);
          vhat += law.vhat_dot * std::max(0.0, m.time - last_t);
        }
        command_file->stream() << m.time << "," << ok << "," << (ok ? law.v : 0.0) << "," << (ok ? law.w : 0.0) << ","
                               << vhat << "," << (ok ? law.e_radial : NAN) << "," << (ok ? law.e_alpha : NAN) << ","
                               << in.phi_next << "\n";
        last_t = m.time;
      }
      if (video.isOpened()) video.write(annotate(frame.image, m));
      if (frames % 30 == 0) {
        measurements.flush();
        if (command_file) command_file->flush();
      }
    }
    if (video.isOpened()) {
      video.release();
      check_video_written(out / "annotated.mp4", frames);
    }
    measurements.flush();
    if (command_file) command_file->flush();
    auto jitter = [](const std::vector<double>& d) {
      if (d.size() < 2) return 0.0;
      double mean = 0, var = 0;
      for (double x : d) mean += x;
      mean /= d.size();
      for (double x : d) var += (x - mean) * (x - mean);
      return std::sqrt(var / (d.size() - 1));
    };
    nlohmann::json summary{
        {"footage", opt->footage},
        {"calibration", opt->calib},
        {"frames", frames},
        {"valid", valid},
        {"detection_rate", frames ? static_cast<double>(valid) / frames : 0.0},
        {"tracked_without_tags", tracked},
        {"jitter_phi_rad", jitter(dphi)},
        {"jitter_beta_rad", jitter(dbeta)},
        {"jitter_definition", "standard deviation of the change between consecutive valid frames"},
        {"ms_per_frame_decode", frames ? 1e3 * decode_s / frames : 0.0},
        {"ms_per_frame_perception", frames ? 1e3 * perceive_s / frames : 0.0},
        {"frames_per_second_decode_and_perceive", decode_s + perceive_s > 0 ? frames / (decode_s + perceive_s) : 0.0},
        {"interrupted", stop.requested()}};
    // A container that announces more frames than it yields was cut short (a copy
    // interrupted, a recorder that died): said in the summary and on stderr.
    const bool truncated = !stop.requested() && announced && frames < *announced;
    summary["frames_announced"] = announced ? nlohmann::json(*announced) : nlohmann::json();
    summary["warnings"] = nlohmann::json::array();
    if (truncated) {
      const std::string w = opt->footage + ": read " + std::to_string(frames) + " of the " + std::to_string(*announced) +
                            " frames the file announces: truncated?";
      summary["warnings"].push_back(w);
      std::cerr << "enclose: warning: " << w << "\n";
    }
    write_text(out / "summary.json", sim::json_text(summary));
    std::cout << "replayed " << frames << " frames: " << valid << " valid (" << std::fixed << std::setprecision(1)
              << 100.0 * valid / std::max<std::size_t>(1, frames) << "%), " << std::setprecision(3)
              << (decode_s + perceive_s > 0 ? frames / (decode_s + perceive_s) : 0.0) << " frames/s decode + perceive\n"
              << "wrote " << out.string() << "/{measurements.csv, summary.json" << (model ? ", commands.csv" : "")
              << (opt->no_video ? "" : ", annotated.mp4") << "}\n";
    if (stop.requested()) return stop.exit_code();
    return truncated && opt->strict ? 3 : 0;
  };
}

}  // namespace enclose::tools
