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
