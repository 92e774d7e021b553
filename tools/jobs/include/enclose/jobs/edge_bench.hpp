#pragma once
/// @file
/// `enclose edge-bench DATASET` as a library call: measures a labelled image set with each
/// edge method (sim::run_edge_bench) and writes the bench's folder: results.csv with its
/// columns.json, summary.json, report.md, the figures and report.html.
#include <atomic>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "enclose/config/field_rules.hpp"
#include "enclose/perception/edge_method.hpp"
#include "enclose/perception/edge_search.hpp"
#include "enclose/sim/edge_bench.hpp"

namespace enclose::jobs {

struct EdgeBenchConfig {
  std::string dataset;  ///< the image set's folder (labels.jsonl and the images)
  std::string out;      ///< the bench's folder ("": runs/<set name>_edge_bench; its parent must exist)
  std::vector<perception::EdgeMethod> methods{perception::EdgeMethod::canny, perception::EdgeMethod::gradient,
                                              perception::EdgeMethod::area};
  sim::EdgeBenchSeed predict_from = sim::EdgeBenchSeed::tags;
  /// Over the labels' target, where given (sets from elsewhere): its tags, its radius [m]
  /// (> 0), its clear coat's rim reflectance (>= 0).
  std::set<int> target_tags;
  double target_radius = 0;
  double rim_reflectance = -1;
  std::optional<perception::Transfer> transfer;  ///< over each record's camera.transfer
  bool plots = true;                             ///< the PNG figures (python3 with matplotlib)
};

/// The field list (enclose/sim/archive.hpp walks it): the bench as a file.
template <class A>
void describe(A& a, EdgeBenchConfig& c) {
  a.text("dataset", c.dataset);
  a.optional_text("out", c.out);
  std::vector<std::string> methods;
  for (perception::EdgeMethod m : c.methods) methods.push_back(perception::to_string(m));
  a.words("edge_methods", methods, {"canny", "gradient", "area", "model"}, "must be canny, gradient, area or model");
  c.methods.clear();
  for (const std::string& m : methods) c.methods.push_back(perception::parse_edge_method(m));
  a.choice("predict_from", c.predict_from,
           config::Names<sim::EdgeBenchSeed>{{"tags", sim::EdgeBenchSeed::tags}, {"truth", sim::EdgeBenchSeed::truth}});
  std::vector<int> tags(c.target_tags.begin(), c.target_tags.end());
  a.ids("target_tags", tags, 0, 586, "tag36h11 ids are integers 0..586", "must be a list of tag36h11 ids");
  c.target_tags = {tags.begin(), tags.end()};
  a.number("target_radius", c.target_radius, config::at_least(0, "m").because(" (0: the labels')"));
  a.number("rim_reflectance", c.rim_reflectance,
           config::Rule{config::Rule::Kind::closed, -1, 1}.worded("must be in [-1, 1] (below 0: the labels')"));
  enum class Curve { labels, linear, srgb };
  Curve curve = !c.transfer ? Curve::labels : *c.transfer == perception::Transfer::srgb ? Curve::srgb : Curve::linear;
  a.choice("transfer", curve,
           config::Names<Curve>{{"labels", Curve::labels}, {"linear", Curve::linear}, {"srgb", Curve::srgb}});
  if (curve == Curve::labels)
    c.transfer.reset();
  else
    c.transfer = curve == Curve::srgb ? perception::Transfer::srgb : perception::Transfer::linear;
  a.flag("plots", c.plots);
}

struct EdgeBenchReport {
  std::string out;  ///< the folder written (absolute)
  std::vector<sim::MethodSummary> summaries;
  std::string markdown;  ///< report.md
  bool interrupted = false;
};

/// Runs the bench and writes its folder (an earlier bench's files there removed first; a
/// folder another command holds is refused). An unreadable set or image throws naming the
/// file; a write that fails throws OutputError naming it. `stop`, where set, ends the bench
/// before its next image, and what it measured is written (report.interrupted).
EdgeBenchReport edge_bench(const EdgeBenchConfig& config, const std::atomic<bool>* stop = nullptr);

}  // namespace enclose::jobs
