#pragma once
/// @file
/// The edge-detection benchmark behind `enclose edge-bench`: runs perception on
/// every image of a labelled set with each edge method and compares the result
/// with the ground truth (tangent-line position, phi, beta, detections).

#include <atomic>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "enclose/perception/target.hpp"
#include "enclose/sim/image_set_reader.hpp"

namespace enclose::sim {

/// Where the silhouette prediction comes from: the AprilTags in the image (what
/// the vision loop does when acquiring) or the ground truth (edge accuracy alone,
/// also where no tag is readable).
enum class EdgeBenchSeed { tags, truth };

struct EdgeBenchOptions {
  std::vector<perception::EdgeMethod> methods{perception::EdgeMethod::canny, perception::EdgeMethod::gradient,
                                              perception::EdgeMethod::area};
  EdgeBenchSeed seed = EdgeBenchSeed::tags;
  perception::PerceptionOptions perception;
  std::optional<perception::TargetSpec> target;  ///< overrides the labels' target (sets from elsewhere)
  /// Overrides each record's camera.transfer (sets from writers that do not say it).
  std::optional<perception::Transfer> transfer;
  /// An edge counts for the error statistics when this much of it is visible.
  double min_visible_fraction = 0.5;
  /// When set and true, the bench stops before its next image and returns what it has.
  const std::atomic<bool>* stop = nullptr;
};

struct ImageResult {
  std::size_t image = 0;  ///< index into ImageSet::images
  perception::EdgeMethod method = perception::EdgeMethod::area;
  bool target_present = false;
  bool detectable = false;       ///< present, both edges mostly visible
  bool valid = false;            ///< perception returned a measurement
  bool false_detection = false;  ///< valid without a target, or on something else
  perception::MeasurementStatus status = perception::MeasurementStatus::no_target_tag;
  /// Signed tangent-line errors [px], positive outward; NaN where not scored.
  double error_left_px, error_right_px;
  double error_phi = 0, error_beta = 0;  ///< measured - true [rad] (NaN when not scored)
  double sigma_beta = 0;
  double ms = 0;  ///< perception time for this frame
};

struct BenchErrorStats {
  int n = 0;
  double bias = 0, rms = 0, p95 = 0, max = 0;  ///< p95 and max of |error|
};
BenchErrorStats error_stats(const std::vector<double>& errors);

struct BenchRow {
  int images = 0, detectable = 0, detected = 0, false_detections = 0;
  BenchErrorStats line_px, phi, beta;
  double ms_mean = 0;
};

struct MethodSummary {
  perception::EdgeMethod method = perception::EdgeMethod::area;
  BenchRow all;
  int negatives = 0;  ///< images without the target
  /// breakdowns["distance"]["3"] etc.: by distance, noise, blur, occlusion, group.
  std::map<std::string, std::map<std::string, BenchRow>> breakdowns;
  /// Why views were not measured: unmeasured["detectable"]["too_occluded"] counts the
  /// detectable views that ended so, unmeasured["no target"][...] the images without it.
  std::map<std::string, std::map<std::string, int>> unmeasured;
};

/// Runs every method on every image. `progress(done, total)` may be empty.
/// Throws perception::ImageError for an unreadable image (naming the file).
std::vector<ImageResult> run_edge_bench(const ImageSet& set, const EdgeBenchOptions& options,
                                        const std::function<void(std::size_t, std::size_t)>& progress = {});

MethodSummary summarize(const ImageSet& set, const std::vector<ImageResult>& results, perception::EdgeMethod method);

nlohmann::json to_json(const MethodSummary& summary);
/// The results as a Markdown report: one table of methods, then the breakdowns.
std::string markdown_report(const ImageSet& set, const std::vector<MethodSummary>& summaries,
                            const EdgeBenchOptions& options);
/// One CSV line per image and method (header included).
std::string results_csv(const ImageSet& set, const std::vector<ImageResult>& results);

}  // namespace enclose::sim
