// enclose edge-bench DATASET: tangent-edge accuracy of each edge method on a
// labelled image set (datasets/README.md), as CSV, JSON, Markdown and PNG plots.
#include <algorithm>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <optional>
#include <sstream>

#include "commands.hpp"
#include "report_page.hpp"
#include "output_files.hpp"
#include "enclose/sim/columns.hpp"
#include "enclose/sim/edge_bench.hpp"
#include "enclose/sim/report.hpp"

namespace fs = std::filesystem;

namespace enclose::tools {
std::set<int> parse_tag_ids(const std::string& text, const std::string& option) {
  std::set<int> ids;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      std::size_t used = 0;
      const int id = std::stoi(item, &used);
      if (used != item.size() || id < 0) throw std::invalid_argument(item);
      ids.insert(id);
    } catch (const std::exception&) {
      throw std::runtime_error(option + " = '" + text + "': must be a comma-separated list of tag ids >= 0");
    }
  }
  if (ids.empty()) throw std::runtime_error(option + " = '" + text + "': must name at least one tag id");
  return ids;
}

namespace {

struct EdgeBenchFlags {
  std::string dataset;
  std::vector<std::string> methods{"canny", "gradient", "area"};
  std::string out;
  std::string seed = "tags";
  std::string target_tags;
  double target_radius = 0;
  double rim_reflectance = -1;
  std::string transfer;
  bool no_plots = false;
};

void add_edge_bench_flags(CLI::App* cmd, EdgeBenchFlags& opt) {
  cmd->add_option("dataset", opt.dataset, "Image-set folder (labels.jsonl + images)")->required();
  cmd->add_option(
         "--edge-method", opt.methods,
         "Edge methods to compare, comma-separated: canny, gradient, area, model (measurement.edge_method in a "
         "scenario, --edge-method in replay)")
      ->delimiter(',');
  cmd->add_option("--out", opt.out,
                  "Output folder (default: runs/<image set name>_edge_bench; its parent must exist). The files an "
                  "earlier bench wrote there are removed first; a folder in use by another command is refused");
  cmd->add_option("--predict-from", opt.seed,
                  "Where each image's silhouette prediction comes from: tags (as the loop acquires) or truth (the "
                  "labels)")
      ->check(CLI::IsMember({"tags", "truth"}));
  cmd->add_option("--target-tags", opt.target_tags, "Target tag ids (comma-separated), overriding the labels");
  cmd->add_option("--target-radius", opt.target_radius, "Target radius [m], overriding the labels")
      ->check(finite_in(0, 1000, true, "m"));
  cmd->add_option("--transfer", opt.transfer,
                  "The images' transfer curve, linear or srgb, overriding each record's camera.transfer");
  cmd->add_option("--rim-reflectance", opt.rim_reflectance,
                  "The target's clear coat: the fraction of the environment it mirrors at grazing incidence, 0 "
                  "(matte) to 1 (a smooth coat), overriding the labels' objects[target].rim_reflectance")
      ->check(finite_in(0, 1));
  cmd->add_flag("--no-plots", opt.no_plots, "skip the PNG plots");
}

sim::EdgeBenchOptions bench_options(const EdgeBenchFlags& opt) {
  sim::EdgeBenchOptions options;
  options.methods.clear();
  for (const std::string& m : opt.methods) {
    options.methods.push_back(parse_for("--edge-method", [&] { return perception::parse_edge_method(m); }));
  }
  if (!opt.transfer.empty())
    options.transfer = parse_for("--transfer", [&] { return perception::parse_transfer(opt.transfer); });
  if (opt.seed == "tags")
    options.seed = sim::EdgeBenchSeed::tags;
  else if (opt.seed == "truth")
    options.seed = sim::EdgeBenchSeed::truth;
  else
    throw std::runtime_error("--predict-from = '" + opt.seed + "': must be tags or truth");
  return options;
}

/// --target-tags, --target-radius, --rim-reflectance over the labels' target (none given:
/// the labels' own, image by image).
std::optional<perception::TargetSpec> target_override(const EdgeBenchFlags& opt, const sim::ImageSet& set) {
  if (opt.target_tags.empty() && opt.target_radius <= 0 && opt.rim_reflectance < 0) return std::nullopt;
  perception::TargetSpec t;
  for (const sim::LabeledImage& im : set.images)
    if (im.target) {
      t = *im.target;
      break;
    }
  if (!opt.target_tags.empty()) t.tag_ids = parse_tag_ids(opt.target_tags, "--target-tags");
  if (opt.target_radius > 0) t.radius = opt.target_radius;
  if (opt.rim_reflectance >= 0) t.rim_reflectance = opt.rim_reflectance;
  return t;
}

void write_edge_bench_report(const fs::path& out, const EdgeBenchFlags& opt, const sim::ImageSet& set,
                             const std::vector<sim::MethodSummary>& summaries, bool interrupted) {
  ReportPage page;
  page.title = "enclose edge-bench: " + set.name;
  page.subtitle = std::to_string(set.images.size()) + " images of " + fs::absolute(opt.dataset).string() +
                  ", silhouette predicted from " + opt.seed + (interrupted ? " (interrupted)" : "");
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

int run_edge_bench_command(const EdgeBenchFlags& opt) {
  sim::EdgeBenchOptions options = bench_options(opt);
  const sim::ImageSet set = sim::read_image_set(opt.dataset);
  if (set.images.empty())
    throw std::runtime_error((fs::path(opt.dataset) / "labels.jsonl").string() +
                             ": holds no image records (a header only): nothing to measure");
  for (const std::string& w : set.warnings) std::cerr << "enclose: warning: " << w << "\n";
  options.target = target_override(opt, set);
  const std::string out_dir = opt.out.empty() ? default_out(set.name + "_edge_bench") : opt.out;
  make_output_dir(out_dir, "--out");
  const fs::path out = fs::absolute(out_dir);
  const FolderLock lock(out, "enclose edge-bench");
  clear_outputs(out, {"results.csv", "summary.json", "report.md", "columns.json", "report.html",
                      "error_vs_distance.png", "error_vs_noise.png"});

  const StopSignals stop;
  options.stop = stop.flag();
  const std::vector<sim::ImageResult> results = sim::run_edge_bench(set, options);
  std::vector<sim::MethodSummary> summaries;
  nlohmann::json summary{{"dataset", fs::absolute(opt.dataset).string()},
                         {"name", set.name},
                         {"images", set.images.size()},
                         {"predict_from", opt.seed},
                         {"methods", nlohmann::json::array()},
                         {"warnings", set.warnings},
                         {"interrupted", stop.requested()},
                         {"images_measured", results.size() / std::max<std::size_t>(1, options.methods.size())}};
  for (perception::EdgeMethod m : options.methods) {
    summaries.push_back(sim::summarize(set, results, m));
    summary["methods"].push_back(sim::to_json(summaries.back()));
  }
  write_text(out / "results.csv", sim::results_csv(set, results));
  sim::write_columns_json(out.string(), {"results.csv"});
  write_text(out / "summary.json", sim::json_text(summary));
  const std::string md = sim::markdown_report(set, summaries, options);
  write_text(out / "report.md", md);
  if (!opt.no_plots && !stop.requested())
    run_plot_script("plot_edge_bench.py", "ENCLOSE_PLOT_EDGE_BENCH", out, "results.csv and summary.json");
  write_edge_bench_report(out, opt, set, summaries, stop.requested());
  std::cout << md.substr(0, md.find("\n## ")) << "\nwrote " << out.string()
            << "/{results.csv, summary.json, report.md, report.html"
            << (opt.no_plots || stop.requested() ? "" : ", *.png") << "}" << (stop.requested() ? ", interrupted" : "")
            << "\n";
  return stop.requested() ? stop.exit_code() : 0;
}

}  // namespace

Command add_edge_bench_command(CLI::App& app) {
  return flags_command<EdgeBenchFlags>(
      app.add_subcommand("edge-bench", "Tangent-edge accuracy of each edge method on an image set"),
      add_edge_bench_flags, run_edge_bench_command);
}

}  // namespace enclose::tools
