// enclose edge-bench DATASET: tangent-edge accuracy of each edge method on a
// labelled image set (datasets/README.md), as CSV, JSON, Markdown and PNG plots.
#include <algorithm>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <optional>
#include <sstream>

#include "commands.hpp"
#include "output_files.hpp"
#include "enclose/jobs/edge_bench.hpp"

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

/// The flags as the job's config, each value checked where it names its flag.
jobs::EdgeBenchConfig bench_config(const EdgeBenchFlags& opt) {
  jobs::EdgeBenchConfig config;
  config.dataset = opt.dataset;
  config.out = opt.out;
  config.methods.clear();
  for (const std::string& m : opt.methods) {
    config.methods.push_back(parse_for("--edge-method", [&] { return perception::parse_edge_method(m); }));
  }
  if (!opt.transfer.empty())
    config.transfer = parse_for("--transfer", [&] { return perception::parse_transfer(opt.transfer); });
  if (opt.seed == "tags")
    config.predict_from = sim::EdgeBenchSeed::tags;
  else if (opt.seed == "truth")
    config.predict_from = sim::EdgeBenchSeed::truth;
  else
    throw std::runtime_error("--predict-from = '" + opt.seed + "': must be tags or truth");
  config.target_radius = opt.target_radius;
  config.rim_reflectance = opt.rim_reflectance;
  config.plots = !opt.no_plots;
  return config;
}

int run_edge_bench_command(const EdgeBenchFlags& opt) {
  jobs::EdgeBenchConfig config = bench_config(opt);
  if (!opt.target_tags.empty()) config.target_tags = parse_tag_ids(opt.target_tags, "--target-tags");
  const StopSignals stop;
  const jobs::EdgeBenchReport report = jobs::edge_bench(config, stop.flag());
  const std::string& md = report.markdown;
  std::cout << md.substr(0, md.find("\n## ")) << "\nwrote " << report.out
            << "/{results.csv, summary.json, report.md, report.html"
            << (opt.no_plots || report.interrupted ? "" : ", *.png") << "}"
            << (report.interrupted ? ", interrupted" : "") << "\n";
  return report.interrupted ? stop.exit_code() : 0;
}

}  // namespace

Command add_edge_bench_command(CLI::App& app) {
  return flags_command<EdgeBenchFlags>(
      app.add_subcommand("edge-bench", "Tangent-edge accuracy of each edge method on an image set"),
      add_edge_bench_flags, run_edge_bench_command);
}

}  // namespace enclose::tools
