#include "enclose/jobs/edge_bench.hpp"

#include <algorithm>
#include <filesystem>
#include <iostream>

#include "enclose/jobs/figures.hpp"
#include "enclose/jobs/output_files.hpp"
#include "enclose/jobs/report_page.hpp"
#include "enclose/sim/columns.hpp"
#include "enclose/sim/report.hpp"

namespace fs = std::filesystem;

namespace enclose::jobs {

namespace {

const char* seed_name(sim::EdgeBenchSeed seed) { return seed == sim::EdgeBenchSeed::tags ? "tags" : "truth"; }

/// The config's target over the labels' (none given: the labels' own, image by image).
std::optional<perception::TargetSpec> target_override(const EdgeBenchConfig& c, const sim::ImageSet& set) {
  if (c.target_tags.empty() && c.target_radius <= 0 && c.rim_reflectance < 0) return std::nullopt;
  perception::TargetSpec t;
  for (const sim::LabeledImage& im : set.images)
    if (im.target) {
      t = *im.target;
      break;
    }
  if (!c.target_tags.empty()) t.tag_ids = c.target_tags;
  if (c.target_radius > 0) t.radius = c.target_radius;
  if (c.rim_reflectance >= 0) t.rim_reflectance = c.rim_reflectance;
  return t;
}

void write_report(const fs::path& out, const EdgeBenchConfig& c, const sim::ImageSet& set,
                  const std::vector<sim::MethodSummary>& summaries, bool interrupted) {
  ReportPage page;
  page.title = "enclose edge-bench: " + set.name;
  page.subtitle = std::to_string(set.images.size()) + " images of " + fs::absolute(c.dataset).string() +
                  ", silhouette predicted from " + seed_name(c.predict_from) + (interrupted ? " (interrupted)" : "");
  for (const sim::MethodSummary& m : summaries) {
    const std::string name = perception::to_string(m.method);
    const sim::BenchRow& a = m.all;
    page.rows.push_back({name + ": detected / detectable",
                         std::to_string(a.detected) + " / " + std::to_string(a.detectable), "", std::nullopt});
    page.rows.push_back({name + ": tangent-line error, bias / RMS",
                         figure_text(a.line_px.bias, "px") + " / " + figure_text(a.line_px.rms, "px"), "",
                         std::nullopt});
    page.rows.push_back({name + ": beta error, bias / RMS",
                         figure_text(a.beta.bias, "rad") + " / " + figure_text(a.beta.rms, "rad"), "", std::nullopt});
    page.rows.push_back(
        {name + ": false detections", std::to_string(a.false_detections), "0", a.false_detections == 0});
  }
  page.figures = {"error_vs_distance.png", "error_vs_noise.png"};
  page.texts = {{"report.md", "report.md"}};
  write_report_page(out, page);
}

}  // namespace

EdgeBenchReport edge_bench(const EdgeBenchConfig& config, const std::atomic<bool>* stop) {
  sim::EdgeBenchOptions options;
  options.methods = config.methods;
  options.seed = config.predict_from;
  options.transfer = config.transfer;
  const sim::ImageSet set = sim::read_image_set(config.dataset);
  if (set.images.empty())
    throw std::runtime_error((fs::path(config.dataset) / "labels.jsonl").string() +
                             ": holds no image records (a header only): nothing to measure");
  for (const std::string& w : set.warnings) std::cerr << "enclose: warning: " << w << "\n";
  options.target = target_override(config, set);
  const std::string out_dir = config.out.empty() ? default_out(set.name + "_edge_bench") : config.out;
  make_output_dir(out_dir, "--out");
  EdgeBenchReport report;
  const fs::path out = fs::absolute(out_dir);
  report.out = out.string();
  const FolderLock lock(out, "enclose edge-bench");
  clear_outputs(out, {"results.csv", "summary.json", "report.md", "columns.json", "report.html",
                      "error_vs_distance.png", "error_vs_noise.png"});

  options.stop = stop;
  const std::vector<sim::ImageResult> results = sim::run_edge_bench(set, options);
  report.interrupted = stop && stop->load();
  nlohmann::json summary{{"dataset", fs::absolute(config.dataset).string()},
                         {"name", set.name},
                         {"images", set.images.size()},
                         {"predict_from", seed_name(config.predict_from)},
                         {"methods", nlohmann::json::array()},
                         {"warnings", set.warnings},
                         {"interrupted", report.interrupted},
                         {"images_measured", results.size() / std::max<std::size_t>(1, options.methods.size())}};
  for (perception::EdgeMethod m : options.methods) {
    report.summaries.push_back(sim::summarize(set, results, m));
    summary["methods"].push_back(sim::to_json(report.summaries.back()));
  }
  write_text(out / "results.csv", sim::results_csv(set, results));
  sim::write_columns_json(out.string(), {"results.csv"});
  write_text(out / "summary.json", sim::json_text(summary));
  report.markdown = sim::markdown_report(set, report.summaries, options);
  write_text(out / "report.md", report.markdown);
  if (config.plots && !report.interrupted)
    run_plot_script("plot_edge_bench.py", "ENCLOSE_PLOT_EDGE_BENCH", out, "results.csv and summary.json");
  write_report(out, config, set, report.summaries, report.interrupted);
  return report;
}

}  // namespace enclose::jobs
