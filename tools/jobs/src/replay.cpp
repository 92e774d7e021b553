#include "enclose/jobs/replay.hpp"

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "enclose/jobs/draw_measurement.hpp"
#include "enclose/jobs/figures.hpp"
#include "enclose/jobs/h264_writer.hpp"
#include "enclose/jobs/output_files.hpp"
#include "enclose/jobs/report_page.hpp"
#include "enclose/sim/columns.hpp"
#include "enclose/sim/replay_input.hpp"
#include "enclose/sim/report.hpp"

namespace fs = std::filesystem;

namespace enclose::jobs {
namespace {

// A clip's file stem, or an image folder's name ("sample/" as "sample").
std::string footage_name(const std::string& footage) {
  fs::path p = fs::path(footage).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  const std::string stem = p.stem().string();
  return stem.empty() ? "footage" : stem;
}

/// Draws a frame's perception: edges (green if valid), tags, the bearings.
cv::Mat annotate(const cv::Mat& image, const perception::Measurement& m) {
  cv::Mat out;
  if (image.channels() == 1)
    cv::cvtColor(image, out, cv::COLOR_GRAY2BGR);
  else
    out = image.clone();
  draw_measurement(out, m);
  char text[160];
  std::snprintf(text, sizeof text, "t %.3f  %s%s  phi %.4f  beta %.4f  q %.2f", m.time, perception::to_string(m.status),
                m.tracked ? " (tracked)" : "", m.phi, m.beta, m.quality);
  cv::rectangle(out, {0, 0}, {out.cols, 22}, cv::Scalar(0, 0, 0), cv::FILLED);
  cv::putText(out, text, {6, 16}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  return out;
}

/// replay's files: measurements.csv, commands.csv (with a controller), annotated.mp4.
class ReplayFiles final : public sim::ReplaySink {
 public:
  ReplayFiles(const fs::path& out, bool controller, bool video, double video_fps, cv::Size size)
      : measurements_(out / "measurements.csv", 10) {
    measurements_.stream()
        << "time,phi,beta,valid,status,tracked,quality,sigma_phi,sigma_beta,left_u0,left_slope,left_v_ref,right_u0,"
           "right_slope,right_v_ref,tags\n";
    measurements_.flush();
    if (controller) {
      commands_ = std::make_unique<RowFile>(out / "commands.csv", 10);
      commands_->stream() << "time,valid,v,w,vhat,e_beta,e_alpha,phi_next\n";
      commands_->flush();
    }
    if (video) video_ = std::make_unique<H264Writer>(out / "annotated.mp4", video_fps, size);
    video_path_ = out / "annotated.mp4";
  }

  void frame(const perception::Frame& frame, const perception::Measurement& m,
             const sim::OpenLoopCommand* command) override {
    std::string tags;
    for (const perception::TagDetection& t : m.tags) tags += (tags.empty() ? "" : " ") + std::to_string(t.id);
    using sim::csv;
    measurements_.stream() << csv(m.time) << "," << csv(m.phi) << "," << csv(m.beta) << "," << m.valid << ","
                           << perception::to_string(m.status) << "," << m.tracked << "," << csv(m.quality) << ","
                           << csv(m.sigma_phi) << "," << csv(m.sigma_beta) << "," << csv(m.left.u0) << ","
                           << csv(m.left.slope) << "," << csv(m.left.v_ref) << "," << csv(m.right.u0) << ","
                           << csv(m.right.slope) << "," << csv(m.right.v_ref) << "," << tags << "\n";
    if (command) {
      const sim::OpenLoopCommand& c = *command;
      commands_->stream() << csv(m.time) << "," << c.valid << "," << csv(c.v) << "," << csv(c.w) << "," << csv(c.vhat)
                          << "," << csv(c.e_beta) << "," << csv(c.e_alpha) << "," << csv(c.phi_next) << "\n";
    }
    if (video_) video_->write(annotate(frame.image, m));
    if (++frames_ % 30 == 0) flush();
  }

  /// Everything on disk; the video closed and checked (removed when incomplete).
  void finish() {
    if (video_) {
      video_->close();
      check_video_written(video_path_, frames_);
      video_.reset();
    }
    measurements_.close();
    if (commands_) commands_->close();
  }

 private:
  void flush() {
    measurements_.flush();
    if (commands_) commands_->flush();
  }
  RowFile measurements_;
  std::unique_ptr<RowFile> commands_;
  std::unique_ptr<H264Writer> video_;
  fs::path video_path_;
  std::size_t frames_ = 0;
};

/// The target, perception and threads (the camera and controller come later).
sim::ReplayOptions replay_options(const sim::ReplayConfig& c, int threads) {
  sim::ReplayOptions options;
  options.target = c.target;
  try {
    perception::validate(options.target);
  } catch (const std::invalid_argument& e) { throw std::invalid_argument(std::string("target: ") + e.what()); }
  options.perception.edges.method = c.edge_method;
  options.perception.edges.transfer = c.transfer;
  if (c.coding != sim::ReplayConfig::Coding::automatic) options.lossy = c.coding == sim::ReplayConfig::Coding::lossy;
  options.threads = threads;
  options.perception.acquisition_first_look_every = c.first_look_every;
  return options;
}

/// summary.json: the footage, the camera on record, the cost and the warnings (printed too).
void write_replay_summary(const fs::path& out, const sim::ReplayConfig& config, const sim::OpenedFootage& in,
                          const sim::ReplaySummary& result) {
  nlohmann::json summary{{"footage", config.input.footage},
                         {"calibration", in.calibration_name},
                         {"camera", sim::camera_json(in.camera, in.camera_source)}};
  summary.update(result.to_json());
  summary["warnings"] = nlohmann::json::array();
  if (in.bag) {
    summary["image_topic"] = in.bag->image_topic();
    summary["camera_info_topic"] = in.bag->camera_info_topic();
    summary["times"] = "header.stamp [s] (the log time where a stamp is zero)";
    summary["camera_pose_source"] =
        in.bag->pose_source().empty() ? nlohmann::json() : nlohmann::json(in.bag->pose_source());
    for (const std::string& w : in.bag->warnings()) {
      summary["warnings"].push_back(w);
      std::cerr << "enclose: warning: " << w << "\n";
    }
  }
  if (result.truncated()) {
    const std::string w = config.input.footage + ": read " + std::to_string(result.frames) + " of the " +
                          std::to_string(*result.frames_announced) + " frames the file announces: truncated?";
    summary["warnings"].push_back(w);
    std::cerr << "enclose: warning: " << w << "\n";
  }
  write_text(out / "summary.json", sim::json_text(summary));
}

void write_replay_report(const fs::path& out, const sim::ReplayConfig& config, bool video,
                         const sim::ReplaySummary& result) {
  ReportPage page;
  page.title = "enclose replay: " + config.input.footage;
  page.subtitle = "calibration " + config.input.calib + (result.interrupted ? " (interrupted)" : "");
  const double valid = result.frames ? double(result.valid) / double(result.frames) : NAN;
  page.rows = {{"frames", std::to_string(result.frames), "", std::nullopt},
               {"frames with both edges measured", figure_text(100 * valid, "%"), "", std::nullopt},
               {"frame-to-frame jitter of phi", figure_text(result.jitter_phi, "rad"), "", std::nullopt},
               {"frame-to-frame jitter of beta", figure_text(result.jitter_beta, "rad"), "", std::nullopt}};
  if (result.frames_announced)
    page.rows.push_back({"frames the container announces", std::to_string(*result.frames_announced), "all of them read",
                         result.frames >= *result.frames_announced});
  page.figures = {"measurements.png"};
  if (video) page.video = "annotated.mp4";
  page.table_csv = "measurements.csv";
  page.table_title = "Measurements";
  page.texts = {{"summary.json", "summary.json"}, {"replay.yaml", "replay.yaml"}};
  write_report_page(out, page);
}

}  // namespace

ReplayReport replay(const sim::ReplayConfig& config, const ReplayRun& run, const std::atomic<bool>* stop) {
  sim::ReplayOptions options = replay_options(config, run.threads);
  sim::OpenedFootage in = sim::open_replay_input(config.input);
  options.camera = in.camera;
  options.controller = sim::open_loop_controller(config.controller, config.robot, config.neighbour);

  const std::string out_dir = run.out.empty() ? default_out(footage_name(config.input.footage) + "_replay") : run.out;
  make_output_dir(out_dir, "--out");
  const fs::path out = fs::absolute(out_dir);
  // Row files: whole rows on disk after any stop, a write error fails the replay at once.
  // commands.csv of an earlier replay with --controller must not survive one without.
  const FolderLock lock(out, "enclose replay");
  clear_outputs(out, {"measurements.csv", "commands.csv", "summary.json", "annotated.mp4", "columns.json",
                      "measurements.png", "report.html", "replay.yaml"});
  // What this replay measured, as a file `enclose replay --config` runs again.
  write_text(out / "replay.yaml", sim::replay_config_yaml(config));
  ReplayFiles files(out, options.controller.has_value(), run.video, config.input.fps > 0 ? config.input.fps : 30.0,
                    in.source->size());
  sim::write_columns_json(out.string(), {"measurements.csv", "commands.csv"});
  options.stop = stop;
  sim::ReplaySummary result = sim::replay_footage(*in.source, options, files);
  files.finish();
  if (result.frames_with_pose < result.frames) {
    // Not every frame had a camera pose: columns.json must not call phi's frame the world.
    nlohmann::ordered_json columns = sim::columns_json(out.string(), {"measurements.csv", "commands.csv"});
    if (columns.contains("measurements.csv") && columns["measurements.csv"].contains("phi"))
      columns["measurements.csv"]["phi"]["meaning"] = "measured bearing, frame: " + result.phi_frame();
    write_text(out / "columns.json", columns.dump(2) + "\n");
  }
  result.interrupted |= stop && stop->load();  // a signal during the last frame
  write_replay_summary(out, config, in, result);
  if (run.plots && !result.interrupted)
    run_plot_script("plot_replay.py", "ENCLOSE_PLOT_REPLAY", out, "measurements.csv and summary.json");
  write_replay_report(out, config, run.video, result);
  return {out.string(), result, options.controller.has_value()};
}

}  // namespace enclose::jobs
