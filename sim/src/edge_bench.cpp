#include "enclose/sim/edge_bench.hpp"
#include "enclose/sim/report.hpp"
#include "enclose/perception/angles.hpp"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <cmath>
#include <iomanip>
#include <limits>
#include <memory>
#include <sstream>

#include "enclose/io/image_files.hpp"
#include "enclose/perception/image.hpp"

namespace enclose::sim {
namespace {

using perception::EdgeLine;
using perception::EdgeMethod;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// Signed offset of a detected line from the true one at the middle of its
/// inlier span (the mean offset over the span, both being straight), positive
/// outward (away from the target).
double line_error(const EdgeLine& detected, const Eigen::Vector3d& truth) {
  const double v = 0.5 * (detected.v_min + detected.v_max);
  const double u = detected.u_at(v);
  // truth is positive inside the target: outward is -(a u + b v + c).
  return -(truth.x() * u + truth.y() * v + truth.z()) / std::hypot(truth.x(), truth.y());
}

std::string number_key(const nlohmann::json& params, const char* key) {
  if (!params.contains(key) || !params[key].is_number()) return "";
  std::ostringstream os;
  os << params[key].get<double>();
  return os.str();
}

bool same_camera(const perception::CameraModel& a, const perception::CameraModel& b) {
  const perception::Intrinsics &p = a.intrinsics, &q = b.intrinsics;
  const perception::Distortion &d = a.distortion, &e = b.distortion;
  return p.width == q.width && p.height == q.height && p.fx == q.fx && p.fy == q.fy && p.cx == q.cx && p.cy == q.cy &&
         d == e;
}

bool same_target(const perception::TargetSpec& a, const perception::TargetSpec& b) {
  return a.radius == b.radius && a.height == b.height && a.tag_ids == b.tag_ids && a.tag_size == b.tag_size &&
         a.tag_center_height == b.tag_center_height && a.rim_reflectance == b.rim_reflectance && a.coat_f0 == b.coat_f0;
}

/// A measurement's errors against the image's labels; a valid measurement of an image
/// without a target, or one locked onto something else, is a false detection.
void score(const perception::Measurement& m, const LabeledImage& im, double min_visible_fraction, ImageResult& r) {
  r.valid = m.valid;
  r.status = m.status;
  r.error_left_px = r.error_right_px = r.error_phi = r.error_beta = kNaN;
  if (!m.valid) return;
  if (!im.target_present) {
    r.false_detection = true;
    return;
  }
  r.error_phi = perception::wrap_pi(m.phi - im.phi_W);
  r.error_beta = m.beta - im.beta;
  r.sigma_beta = m.sigma_beta;
  // Locked onto something else: off by more than half the target's width.
  if (std::abs(r.error_phi) > 0.5 * im.beta) r.false_detection = true;
  if (im.left.visible_fraction >= min_visible_fraction) r.error_left_px = line_error(m.left, im.left.line_px);
  if (im.right.visible_fraction >= min_visible_fraction) r.error_right_px = line_error(m.right, im.right.line_px);
  if (!r.detectable || r.false_detection) r.error_phi = r.error_beta = kNaN;
  if (r.false_detection) r.error_left_px = r.error_right_px = kNaN;
}

}  // namespace

BenchErrorStats error_stats(const std::vector<double>& errors) {
  BenchErrorStats s;
  std::vector<double> a;
  double sum = 0, sum2 = 0;
  for (double e : errors) {
    if (!std::isfinite(e)) continue;
    sum += e;
    sum2 += e * e;
    a.push_back(std::abs(e));
  }
  s.n = static_cast<int>(a.size());
  if (s.n == 0) return s;
  s.bias = sum / s.n;
  s.rms = std::sqrt(sum2 / s.n);
  std::sort(a.begin(), a.end());
  s.max = a.back();
  // Nearest-rank percentile.
  s.p95 = a[std::min<std::size_t>(a.size() - 1, static_cast<std::size_t>(std::ceil(0.95 * a.size())) - 1)];
  return s;
}

std::vector<ImageResult> run_edge_bench(const ImageSet& set, const EdgeBenchOptions& options,
                                        const std::function<void(std::size_t, std::size_t)>& progress) {
  std::vector<ImageResult> results;
  const std::size_t total = set.images.size() * options.methods.size();
  std::size_t done = 0;
  // The target as the labels describe it (robots-only images carry none).
  std::optional<perception::TargetSpec> set_target = options.target;
  for (const LabeledImage& im : set.images)
    if (!set_target && im.target) set_target = im.target;
  const perception::TargetSpec target = set_target.value_or(perception::TargetSpec{});
  struct Perceiver {
    std::unique_ptr<perception::TargetPerception> perceive;
    perception::CameraModel camera;
    perception::TargetSpec target;
    perception::Transfer transfer = perception::Transfer::linear;
  };
  std::vector<Perceiver> perceivers(options.methods.size());

  const std::string labels = (std::filesystem::path(set.dir) / "labels.jsonl").string();
  for (std::size_t i = 0; i < set.images.size(); ++i) {
    if (options.stop && options.stop->load()) break;
    const LabeledImage& im = set.images[i];
    // Whatever one image's camera or target makes perception refuse is reported at its
    // labels line, so the message says which record to fix.
    try {
      bool lossy = false;
      const cv::Mat image = io::read_image(im.file, &lossy);
      if (image.cols != im.camera.intrinsics.width || image.rows != im.camera.intrinsics.height)
        throw perception::ImageError(
            im.file + ": size = " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
            ": must match the record's camera.width x camera.height (" + std::to_string(im.camera.intrinsics.width) +
            "x" + std::to_string(im.camera.intrinsics.height) + ")");
      perception::Frame frame;
      frame.image = image;
      frame.lossy = lossy;
      frame.pose = im.pose;
      // --target-tags / --target-radius override what the labels say.
      const perception::TargetSpec image_target = options.target ? *options.target : im.target.value_or(target);
      for (std::size_t k = 0; k < options.methods.size(); ++k) {
        const EdgeMethod method = options.methods[k];
        // One perceiver per method, rebuilt only when the camera or target changes:
        // building one builds libapriltag's tag36h11 decoder, megabytes of tables.
        Perceiver& p = perceivers[k];
        const perception::Transfer transfer = options.transfer.value_or(im.transfer);
        if (!p.perceive || !same_camera(p.camera, im.camera) || !same_target(p.target, image_target) ||
            p.transfer != transfer) {
          perception::PerceptionOptions po = options.perception;
          po.edges.method = method;
          po.edges.transfer = transfer;
          p.perceive = std::make_unique<perception::TargetPerception>(im.camera, image_target, po);
          p.camera = im.camera;
          p.target = image_target;
          p.transfer = transfer;
        }
        perception::TargetPerception& perceive = *p.perceive;
        perceive.reset();  // every image stands alone: no track from the previous one
        ImageResult r;
        r.image = i;
        r.method = method;
        r.target_present = im.target_present;
        r.detectable = im.target_present && im.left.visible_fraction >= options.min_visible_fraction &&
                       im.right.visible_fraction >= options.min_visible_fraction;
        const auto t0 = std::chrono::steady_clock::now();
        perception::Measurement m;
        if (options.seed == EdgeBenchSeed::truth && im.target_present) {
          perception::TargetGeometry g;
          g.axis_xy = im.target_center_W - im.position_W.head<2>();
          g.z_bottom = -im.position_W.z();
          g.z_top = im.target->height - im.position_W.z();
          m = perceive.process_with_prior(frame, g);
        } else {
          m = perceive.process(frame);
        }
        r.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        score(m, im, options.min_visible_fraction, r);
        results.push_back(r);
        if (progress) progress(++done, total);
      }
    } catch (const std::exception& e) {
      throw std::runtime_error(labels + ":" + std::to_string(im.line) + ": " + e.what());
    }
  }
  return results;
}

namespace {

BenchRow make_row(const std::vector<const ImageResult*>& rs) {
  BenchRow row;
  std::vector<double> line, phi, beta;
  double ms = 0;
  for (const ImageResult* r : rs) {
    ++row.images;
    row.detectable += r->detectable;
    row.detected += r->detectable && r->valid && !r->false_detection;
    row.false_detections += r->false_detection;
    line.push_back(r->error_left_px);
    line.push_back(r->error_right_px);
    phi.push_back(r->error_phi);
    beta.push_back(r->error_beta);
    ms += r->ms;
  }
  row.line_px = error_stats(line);
  row.phi = error_stats(phi);
  row.beta = error_stats(beta);
  row.ms_mean = rs.empty() ? 0 : ms / rs.size();
  return row;
}

nlohmann::json bench_stats_json(const BenchErrorStats& s) {
  return {{"n", s.n}, {"bias", s.bias}, {"rms", s.rms}, {"p95", s.p95}, {"max", s.max}};
}

nlohmann::json row_json(const BenchRow& r) {
  return {{"images", r.images},
          {"detectable", r.detectable},
          {"detected", r.detected},
          {"detection_rate", r.detectable ? static_cast<double>(r.detected) / r.detectable : 0.0},
          {"false_detections", r.false_detections},
          {"line_error_px", bench_stats_json(r.line_px)},
          {"phi_error_rad", bench_stats_json(r.phi)},
          {"beta_error_rad", bench_stats_json(r.beta)},
          {"ms_per_frame", r.ms_mean}};
}

}  // namespace

MethodSummary summarize(const ImageSet& set, const std::vector<ImageResult>& results, EdgeMethod method) {
  MethodSummary s;
  s.method = method;
  std::vector<const ImageResult*> all;
  std::map<std::string, std::map<std::string, std::vector<const ImageResult*>>> groups;
  for (const ImageResult& r : results) {
    if (r.method != method) continue;
    all.push_back(&r);
    const LabeledImage& im = set.images[r.image];
    s.negatives += !im.target_present;
    if (!r.valid && (r.detectable || !im.target_present))
      ++s.unmeasured[im.target_present ? "detectable" : "no target"][perception::to_string(r.status)];
    if (!im.target_present) continue;  // negatives count in the totals, not in the breakdowns
    for (const char* key : {"distance", "noise", "blur", "camera_height", "jpeg_quality"}) {
      const std::string k = number_key(im.params, key);
      if (!k.empty()) groups[key][k].push_back(&r);
    }
    // Each degradation pair on its own row, so that a bias that only one pair shows (blur
    // outward, noise inward) is not averaged away.
    const std::string noise = number_key(im.params, "noise"), blur = number_key(im.params, "blur");
    if (!noise.empty() && !blur.empty()) groups["condition"]["noise " + noise + ", blur " + blur].push_back(&r);
    // The path-traced sets' looks (tools/cycles/make_cycles_set.py) as well.
    for (const char* key : {"lighting", "shading", "encoding", "material", "ground", "sky", "sensor", "backdrop"})
      if (im.params.contains(key) && im.params[key].is_string())
        groups[key][im.params[key].get<std::string>()].push_back(&r);
    const std::string turns = number_key(im.params, "tag_turns");
    if (!turns.empty()) groups["tag_turns"][turns].push_back(&r);
    const bool occluded =
        !im.occluding_robots.empty() || (im.params.contains("occluders") && im.params["occluders"].is_number() &&
                                         im.params["occluders"].get<double>() > 0);
    groups["occlusion"][occluded ? "occluded" : "clear"].push_back(&r);
    if (!im.group.empty()) groups["group"][im.group].push_back(&r);
  }
  s.all = make_row(all);
  for (const auto& [name, values] : groups)
    for (const auto& [value, rs] : values) s.breakdowns[name][value] = make_row(rs);
  return s;
}

nlohmann::json to_json(const MethodSummary& s) {
  nlohmann::json j{{"method", perception::to_string(s.method)}, {"negatives", s.negatives}, {"all", row_json(s.all)}};
  for (const auto& [name, values] : s.breakdowns)
    for (const auto& [value, row] : values) j["by_" + name][value] = row_json(row);
  j["unmeasured"] = s.unmeasured;
  return j;
}

namespace {
// A breakdown's rows by their value as a number (2.2 before 11), text after numbers.
std::vector<std::pair<std::string, const BenchRow*>> in_number_order(const std::map<std::string, BenchRow>& rows) {
  std::vector<std::pair<std::string, const BenchRow*>> out;
  for (const auto& [value, r] : rows) out.emplace_back(value, &r);
  auto key = [](const std::string& v) {
    char* end = nullptr;
    const double x = std::strtod(v.c_str(), &end);
    return std::pair<bool, double>(end == v.c_str() || *end != '\0', end == v.c_str() ? 0.0 : x);
  };
  std::stable_sort(out.begin(), out.end(), [&](const auto& a, const auto& b) { return key(a.first) < key(b.first); });
  return out;
}
}  // namespace

std::string markdown_report(const ImageSet& set, const std::vector<MethodSummary>& summaries,
                            const EdgeBenchOptions& options) {
  std::ostringstream md;
  md << std::setprecision(3);
  md << "# Edge benchmark: " << (set.name.empty() ? set.dir : set.name) << "\n\n"
     << set.images.size() << " images; prediction seeded from "
     << (options.seed == EdgeBenchSeed::tags ? "AprilTags" : "the ground truth")
     << ". Line error: signed distance of the fitted tangent line from the true one "
        "(undistorted px, + outward), edges at least "
     << options.min_visible_fraction * 100 << "% visible.\n\n";
  auto table_header = [&md](const std::string& first) {
    md << "| " << first
       << " | images | detected | false | line bias px | line RMS px | line p95 px | line max px | beta RMS rad | "
          "beta max rad | phi RMS rad | ms/frame |\n"
       << "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  };
  auto row = [&md](const std::string& first, const BenchRow& r) {
    md << "| " << first << " | " << r.images << " | " << r.detected << "/" << r.detectable << " | "
       << r.false_detections << " | " << r.line_px.bias << " | " << r.line_px.rms << " | " << r.line_px.p95 << " | "
       << r.line_px.max << " | " << r.beta.rms << " | " << r.beta.max << " | " << r.phi.rms << " | " << r.ms_mean
       << " |\n";
  };
  table_header("method");
  for (const MethodSummary& s : summaries) row(perception::to_string(s.method), s.all);
  for (const char* name :
       {"distance", "noise", "blur", "condition", "lighting", "shading", "encoding", "tag_turns", "occlusion", "group",
        "camera_height", "jpeg_quality", "material", "ground", "sky", "sensor", "backdrop"}) {
    if (summaries.empty() || !summaries.front().breakdowns.count(name)) continue;
    md << "\n## By " << name << "\n\n";
    table_header(std::string("method, ") + name);
    for (const MethodSummary& s : summaries) {
      if (!s.breakdowns.count(name)) continue;
      for (const auto& [value, r] : in_number_order(s.breakdowns.at(name)))
        row(std::string(perception::to_string(s.method)) + ", " + value, *r);
    }
  }
  // The statuses say why: a look-alike refused (perception/README.md, item 7), or nothing found.
  md << "\n## Views not measured, by status\n\n| method | views | status | count |\n|---|---|---|---|\n";
  for (const MethodSummary& s : summaries)
    for (const auto& [views, statuses] : s.unmeasured)
      for (const auto& [status, count] : statuses)
        md << "| " << perception::to_string(s.method) << " | " << views << " | " << status << " | " << count << " |\n";
  return md.str();
}

std::string results_csv(const ImageSet& set, const std::vector<ImageResult>& results) {
  std::ostringstream out;
  out << "file,group,method,distance,noise,blur,occluders,target_present,detectable,valid,status,false_detection,"
         "error_left_px,error_right_px,error_phi_rad,error_beta_rad,sigma_beta_rad,ms\n";
  for (const ImageResult& r : results) {
    const LabeledImage& im = set.images[r.image];
    auto param = [&im](const char* key) { return number_key(im.params, key); };
    out << im.file << "," << im.group << "," << perception::to_string(r.method) << "," << param("distance") << ","
        << param("noise") << "," << param("blur") << "," << param("occluders") << "," << r.target_present << ","
        << r.detectable << "," << r.valid << "," << perception::to_string(r.status) << "," << r.false_detection << ","
        << csv(r.error_left_px) << "," << csv(r.error_right_px) << "," << csv(r.error_phi) << "," << csv(r.error_beta)
        << "," << csv(r.sigma_beta) << "," << csv(r.ms) << "\n";
  }
  return out.str();
}

}  // namespace enclose::sim
