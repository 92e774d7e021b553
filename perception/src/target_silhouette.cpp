#include "enclose/perception/target.hpp"
#include "enclose/perception/angles.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "target_internal.hpp"

// Acquiring the target from its silhouette where no target tag is read, and the band of
// rows the target's tags can take (TargetPerception::acquire_by_silhouette,
// ::tag_search_band).
namespace enclose::perception {

using namespace detail;

namespace {

/// Whether an edge that stops short of its search's bottom fades out there: on every row
/// from its last point to the bottom, the pixels either side of the line (3 each, linear
/// light) differ by less than `min_contrast`. The side's foot meets ground as dark as
/// itself there (the ground behind the foot lies in the target's contact shadow); an
/// edge that ends because another object's structure takes its place shows a step.
bool fades_out_at_bottom(const cv::Mat& gray, const CameraModel& camera, const float* linear, const EdgeLine& l,
                         const EdgeSearch& s, double min_contrast) {
  if (!l.found) return false;
  for (double v = std::floor(l.v_max) + 1; v <= s.v_end; v += 1) {
    const Eigen::Vector2d p = camera.distorted_pixel({l.u_at(v), v});
    const int row = static_cast<int>(std::lround(p.y())), u = static_cast<int>(std::lround(p.x()));
    if (row < 0 || row >= gray.rows || u - 3 < 0 || u + 3 >= gray.cols) return false;
    const uint8_t* px = gray.ptr<uint8_t>(row);
    double step = 0;
    for (int k = 1; k <= 3; ++k) step += linear[px[u + k]] - linear[px[u - k]];
    if (std::abs(step) / 3.0 >= min_contrast) return false;
  }
  return true;
}

/// Whether two lines, the silhouette's edges, reach both ends of their searches between
/// them, each over half its search at least: the top by either edge to within two rows (a
/// far target's first row holds the rim's mixed pixels: a 16 m view's edges began 1.8 rows
/// down, past the 1.77 the ends allow elsewhere), the bottom by either edge, or by neither
/// where both fade out below their last points (fades_out_at_bottom) and end near the
/// bottom: within a quarter of the search (far views' edges stop 3-5 rows short of the
/// foot on a dark ground), or at the horizon `horizon_v(u)` (the undistorted row of the
/// ground plane's line at infinity) to within two rows: below it the side is seen against
/// the ground, and a side as dark as the ground shows no edge there (a backlit 9 m view
/// from 0.35 m: the lower 29% of the side). Accepting edges that came three quarters of
/// the way down whatever lay below took a pair of lines in opencv-doc's messi5.jpg for the
/// target.
template <class Fades, class Horizon>
bool reaches_both_ends(const EdgeLine& left, const EdgeLine& right, const EdgeSearch& left_search,
                       const EdgeSearch& right_search, const Fades& fades, const Horizon& horizon_v) {
  auto half = [](const EdgeLine& l, const EdgeSearch& s) {
    return l.found && l.v_max - l.v_min >= 0.5 * (s.v_end - s.v_begin);
  };
  auto near_bottom = [&](const EdgeLine& l, const EdgeSearch& s) {
    return l.v_max >= std::min(s.v_end - 0.25 * (s.v_end - s.v_begin), horizon_v(l.u_at(l.v_max)) - 2.0);
  };
  const bool bottom = reaches_bottom(left, left_search) || reaches_bottom(right, right_search) ||
                      (near_bottom(left, left_search) && near_bottom(right, right_search) && fades(left, left_search) &&
                       fades(right, right_search));
  return half(left, left_search) && half(right, right_search) &&
         (reaches_top(left, left_search, 2.0) || reaches_top(right, right_search, 2.0)) && bottom;
}

}  // namespace

double TargetPerception::silhouette_max_range() const {
  // Where the target is as narrow as the edge windows allow, and no farther than where
  // the side still spans silhouette_min_rows: a shorter pair of edges is matched by chance
  // in a textured scene (a butterfly's spots at 34 m).
  const Intrinsics& K = camera_.intrinsics;
  const double narrowest_px = 2.0 * (options_.edges.transition_half_width_px + options_.edges.flank_px) + 2;
  return std::min(2.0 * K.fx * target_.radius / narrowest_px, K.fy * target_.height / options_.silhouette_min_rows);
}

std::vector<TargetPerception::SilhouetteCandidate> TargetPerception::silhouette_candidates(const cv::Mat& gray,
                                                                                           const Eigen::Matrix3d& R_WC,
                                                                                           double camera_height) const {
  const Intrinsics& K = camera_.intrinsics;
  const int W = gray.cols, H = gray.rows;
  const double r = target_.radius;
  // Column sums of the horizontal gradient, cumulative down the rows: any row band's
  // edge strength per column in O(1).
  cv::Mat cumulative(H + 1, W, CV_32S, cv::Scalar(0));
  for (int v = 0; v < H; ++v) {
    const uint8_t* row = gray.ptr<uint8_t>(v);
    const int* above = cumulative.ptr<int>(v);
    int* below = cumulative.ptr<int>(v + 1);
    below[0] = above[0];
    below[W - 1] = above[W - 1];
    for (int u = 1; u + 1 < W; ++u) below[u] = above[u] + (static_cast<int>(row[u + 1]) - row[u - 1]);
  }
  const Eigen::Matrix3d R_CW = R_WC.transpose();
  const double optical_azimuth = std::atan2(R_WC(1, 2), R_WC(0, 2));
  std::vector<SilhouetteCandidate> candidates;
  // Ranges from just outside the target to silhouette_max_range, 3% apart (a range error
  // the wide first pass absorbs).
  const double rho_max = silhouette_max_range();
  std::vector<double> column_angle(static_cast<std::size_t>(W));
  for (int u = 0; u < W; ++u) column_angle[static_cast<std::size_t>(u)] = std::atan((u - K.cx) / K.fx);
  for (double rho = 1.5 * r; rho <= rho_max; rho *= 1.03) {
    // The rows the side fills at this range (near the optical axis; the band is kept to
    // its middle 60%, which the off-axis change of scale does not move out of).
    const std::optional<std::pair<double, double>> side =
        segment_rows(K, R_CW, rho * Eigen::Vector2d(std::cos(optical_azimuth), std::sin(optical_azimuth)),
                     -camera_height, target_.height - camera_height, 0.1);
    if (!side) continue;
    const double top = side->first, bottom = side->second;
    const int v0 = std::max(0, static_cast<int>(std::ceil(top + 0.2 * (bottom - top))));
    const int v1 = std::min(H, static_cast<int>(std::floor(bottom - 0.2 * (bottom - top))));
    if (v1 - v0 < 3) continue;
    const int* c0 = cumulative.ptr<int>(v0);
    const int* c1 = cumulative.ptr<int>(v1);
    const double beta = std::asin(r / rho);
    const double rows = v1 - v0;
    for (int uc = 0; uc < W; ++uc) {
      const double theta = column_angle[static_cast<std::size_t>(uc)];
      const double ul = K.cx + K.fx * std::tan(theta - beta), ur = K.cx + K.fx * std::tan(theta + beta);
      const int il = static_cast<int>(std::lround(ul)), ir = static_cast<int>(std::lround(ur));
      if (il < 2 || ir > W - 3) continue;
      // Each edge's strength: the stronger of its column and the next (sub-pixel phase).
      auto strength = [&](int u) { return std::max(std::abs(c1[u] - c0[u]), std::abs(c1[u + 1] - c0[u + 1])) / rows; };
      const double score = std::min(strength(il), strength(ir));
      if (score < 0.5 * options_.edges.min_contrast) continue;
      const Eigen::Vector3d ray = R_WC * Eigen::Vector3d((uc - K.cx) / K.fx, ((v0 + v1) * 0.5 - K.cy) / K.fy, 1.0);
      candidates.push_back({score, rho, std::atan2(ray.y(), ray.x())});
    }
  }
  std::sort(candidates.begin(), candidates.end(),
            [](const SilhouetteCandidate& a, const SilhouetteCandidate& b) { return a.score > b.score; });
  return candidates;
}

bool TargetPerception::others_tag_inside(const cv::Mat& gray, const EdgeSearch (&search)[2], cv::Rect tags_in,
                                         Measurement& got) {
  // Another object's tag between the edges, in the silhouette or in the rows just past
  // it: that object (the target's own are not readable, or tags would have placed it).
  // Where the tags were read only in the target's tag band, the candidate's region is
  // read too: another object carries its tags at its own height.
  const double span = search[0].v_end - search[0].v_begin;
  if (tags_in.area() > 0) {
    const double u0 = std::min(got.left.u_at(search[0].v_begin), got.left.u_at(search[0].v_end));
    const double u1 = std::max(got.right.u_at(search[1].v_begin), got.right.u_at(search[1].v_end));
    const cv::Rect region = cv::Rect(cv::Point(static_cast<int>(std::floor(u0)) - 8,
                                               static_cast<int>(std::floor(search[0].v_begin - 2 * span)) - 8),
                                     cv::Point(static_cast<int>(std::ceil(u1)) + 9,
                                               static_cast<int>(std::ceil(search[0].v_end + 3 * span)) + 9)) &
                            cv::Rect(0, 0, gray.cols, gray.rows);
    if ((region & tags_in) != region)
      for (const TagDetection& t : detector_.detect(gray, region))
        if (!target_.tag_ids.count(t.id)) got.tags.push_back(t);
  }
  for (const TagDetection& t : got.tags) {
    if (target_.tag_ids.count(t.id)) continue;
    const double v = t.center_px.y(), u = t.center_px.x();
    if (v > search[0].v_begin - 2 * span && v < search[0].v_end + 3 * span && u > got.left.u_at(v) &&
        u < got.right.u_at(v))
      return true;
  }
  return false;
}

MeasurementStatus TargetPerception::outline_holds(const cv::Mat& gray, const cv::Mat* colour,
                                                  const Eigen::Matrix3d& R_WC, const Eigen::Vector3d& horizon,
                                                  TargetGeometry& g, Measurement& got, cv::Rect tags_in) {
  const double r = target_.radius;
  // The horizon's row at u (+inf where the camera looks straight down or up, so that no
  // row counts as reaching it).
  auto horizon_v = [&](double u) {
    return std::abs(horizon.y()) > 1e-12 ? -(horizon.x() * u + horizon.z()) / horizon.y()
                                         : std::numeric_limits<double>::infinity();
  };
  // Its edges must run the whole height the target has at the range its width gives (a
  // nearer robot of the same apparent width is shorter; a box or a wall runs on past the
  // ends).
  g.axis_xy = r / std::sin(got.beta) * Eigen::Vector2d(std::cos(got.phi), std::sin(got.phi));
  EdgeSearch search[2];
  if (!predict_silhouette(camera_, R_WC, g, r, options_.rim_margin_px, &search[0], &search[1]))
    return MeasurementStatus::ends_missing;
  // Its edges must run the whole height between them, each at least half of it: an
  // edge's rows where the side's grey matches the background's (a dark side against
  // the ground below the horizon) give no points, and the other edge's rows show that
  // the object goes on there. A nearer robot starts below the target's top on both.
  const float* linear = linear_values(options_.edges.transfer);
  auto fades = [&](const EdgeLine& l, const EdgeSearch& s) {
    return fades_out_at_bottom(gray, camera_, linear, l, s, options_.edges.min_contrast);
  };
  if (!reaches_both_ends(got.left, got.right, search[0], search[1], fades, horizon_v))
    return MeasurementStatus::ends_missing;
  // Past either end no straight edge goes on (runs_on_past_end); seen from above, the
  // cap's rim goes on past the top.
  for (int k = 0; k < 2; ++k)
    for (int end = 0; end < 2; ++end)
      if ((end == 1 || g.z_top > 0.05) && runs_on_past_end(gray, k == 0 ? got.left : got.right, search[k], end == 0))
        return MeasurementStatus::edges_run_on;
  if (others_tag_inside(gray, search, tags_in, got)) return MeasurementStatus::wrong_identity;
  // Nothing else tells it from texture that happens to match its width and rows: its
  // lines upright in the world, and its top and bottom rims where its height puts them.
  if (!upright(got, R_WC)) return MeasurementStatus::not_vertical;
  if (!rims_seen(gray, colour, R_WC, g)) return MeasurementStatus::rims_missing;
  return MeasurementStatus::ok;
}

Measurement TargetPerception::acquire_by_silhouette(const cv::Mat& gray, const cv::Mat* colour,
                                                    const Eigen::Matrix3d& R_WC, double camera_height, Measurement m,
                                                    cv::Rect tags_in) {
  const double r = target_.radius;
  const double rho_max = silhouette_max_range();
  const std::vector<SilhouetteCandidate> candidates = silhouette_candidates(gray, R_WC, camera_height);
  // The strongest few distinct candidates are measured, as if the tags had placed them.
  std::vector<SilhouetteCandidate> tried;
  const Eigen::Vector3d horizon = horizon_line(camera_.intrinsics, R_WC);
  // The strongest pair of lines refused as a look-alike, and why: the view's status.
  MeasurementStatus refused = MeasurementStatus::no_target_tag;
  auto refuse = [&](MeasurementStatus why) {
    if (refused == MeasurementStatus::no_target_tag) refused = why;
  };
  for (const SilhouetteCandidate& c : candidates) {
    if (tried.size() >= 8) break;
    bool seen = false;
    for (const SilhouetteCandidate& t : tried)
      seen |= std::abs(wrap_pi(t.azimuth - c.azimuth)) < std::asin(r / c.rho) && std::abs(t.rho - c.rho) < 0.15 * c.rho;
    if (seen) continue;
    tried.push_back(c);
    TargetGeometry g;
    g.axis_xy = c.rho * Eigen::Vector2d(std::cos(c.azimuth), std::sin(c.azimuth));
    g.z_bottom = -camera_height;
    g.z_top = g.z_bottom + target_.height;
    Measurement got = measure(gray, colour, R_WC, g, m);
    if (!got.valid) continue;
    // The width measured must put the target at the range whose rows it fills. Where it
    // does not, the candidate is placed once more at the width's range and measured there:
    // the strongest candidate near the target lay 11% off it on a far view (12 m, found at
    // 13.4 and refused), and its neighbours on the 3% grid are not tried (the same place).
    const double rho = r / std::sin(got.beta);
    if (rho > rho_max) continue;
    if (std::abs(rho - c.rho) > 0.1 * c.rho) {
      if (!(rho > 1.5 * r)) continue;
      g.axis_xy = rho * Eigen::Vector2d(std::cos(got.phi), std::sin(got.phi));
      const Measurement placed = measure(gray, colour, R_WC, g, m);
      const double placed_rho = placed.valid ? r / std::sin(placed.beta) : 0.0;
      if (!placed.valid || std::abs(placed_rho - rho) > 0.1 * rho) {
        if (placed.valid) refuse(MeasurementStatus::width_mismatch);
        continue;
      }
      got = placed;
    }
    // (The check stage's other tests hold here by construction: no target tag was read,
    // the range is the width's.)
    if (const MeasurementStatus why = outline_holds(gray, colour, R_WC, horizon, g, got, tags_in);
        why != MeasurementStatus::ok) {
      refuse(why);
      continue;
    }
    // Measured once more where the first measurement put it: the candidate's range was on
    // a 3% grid, and the rows searched (the rims' margins) follow the range.
    Measurement again = measure(gray, colour, R_WC, g, m);
    if (again.valid) got = again;
    got.from_silhouette = true;
    return got;
  }
  m.status = refused;
  return m;
}

std::vector<TargetGeometry> TargetPerception::outline_places_around_tags(const cv::Mat& gray,
                                                                         const Eigen::Matrix3d& R_WC,
                                                                         const std::vector<TagDetection>& tags,
                                                                         const TargetGeometry& by_tags) const {
  const double r = target_.radius;
  const double rho_tags = by_tags.axis_xy.norm();
  // The target's foot from the tags' centres, each at its elevation and the near side's
  // distance (a range error of 15% moves it by 15% of the tag's height above the camera),
  // not from the tags' pose: its axis lies a radius behind the tag and 0.6 m below it, so
  // a small tag's tilt error of 10 degrees moves the foot by 0.17 m (at 6 m, 9 rows). Not
  // from the camera's height either where it is known: a view is measured the same
  // whether or not it is.
  std::vector<double> tag_azimuths;
  double z_tags = 0;
  for (const TagDetection& t : tags) {
    if (!target_.tag_ids.count(t.id)) continue;
    const Eigen::Vector3d ray = R_WC * camera_.back_project(t.center_px);
    tag_azimuths.push_back(std::atan2(ray.y(), ray.x()));
    z_tags += ray.z() / ray.head<2>().norm() * (rho_tags - r);
  }
  if (tag_azimuths.empty()) return {};
  TargetGeometry placed = by_tags;
  placed.z_bottom = z_tags / static_cast<double>(tag_azimuths.size()) - target_.tag_center_height;
  placed.z_top = placed.z_bottom + target_.height;
  std::vector<TargetGeometry> places;
  for (const SilhouetteCandidate& c : silhouette_candidates(gray, R_WC, -placed.z_bottom)) {
    if (places.size() >= 8) break;
    if (std::abs(c.rho - rho_tags) > options_.max_width_range_mismatch * rho_tags) continue;
    const double beta = std::asin(r / c.rho);
    const bool holds_a_tag = std::any_of(tag_azimuths.begin(), tag_azimuths.end(),
                                         [&](double a) { return std::abs(wrap_pi(a - c.azimuth)) < beta; });
    // Neighbours on the candidates' grid are the same place.
    const bool repeat = std::any_of(places.begin(), places.end(), [&](const TargetGeometry& p) {
      const double rho = p.axis_xy.norm(), azimuth = std::atan2(p.axis_xy.y(), p.axis_xy.x());
      return std::abs(wrap_pi(azimuth - c.azimuth)) < 0.25 * beta && std::abs(rho - c.rho) < 0.05 * c.rho;
    });
    if (!holds_a_tag || repeat) continue;
    placed.axis_xy = c.rho * Eigen::Vector2d(std::cos(c.azimuth), std::sin(c.azimuth));
    places.push_back(placed);
  }
  return places;
}

cv::Rect TargetPerception::tag_search_band(const Eigen::Matrix3d& R_WC, double height) const {
  const Intrinsics& K = camera_.intrinsics;
  // The tag band with its white quiet zone (one cell of eight each side) and a margin for
  // a ground not quite level.
  const double half = 0.5 * target_.tag_size * 10.0 / 8.0 + 0.05;
  const double dz[2] = {target_.tag_center_height - half - height, target_.tag_center_height + half - height};
  const Eigen::Matrix3d R_CW = R_WC.transpose();
  double v_min = 1e300, v_max = -1e300;
  // The band's rows are extreme at the nearest distance and at the horizon; in between, a
  // tilted or distorted view bends them, so distances double out to where they have met
  // the horizon to a fraction of a pixel.
  constexpr int kAzimuths = 72;
  for (int a = 0; a < kAzimuths; ++a) {
    const double azimuth = 2 * M_PI * a / kAzimuths;
    const Eigen::Vector2d dir(std::cos(azimuth), std::sin(azimuth));
    for (double d = options_.tag_search_min_distance; d < 2e4; d *= 2)
      for (double z : dz) {
        const Eigen::Vector3d p_C = R_CW * Eigen::Vector3d(d * dir.x(), d * dir.y(), z);
        if (p_C.z() < 0.05 * p_C.norm()) continue;  // behind or beside the camera
        const Eigen::Vector2d px = camera_.project(p_C);
        if (!std::isfinite(px.y()) || px.x() < -0.5 || px.x() > K.width - 0.5) continue;
        v_min = std::min(v_min, px.y());
        v_max = std::max(v_max, px.y());
      }
  }
  if (v_min > v_max) return {};
  // A detector needs a tag's surroundings: past the band each way by its threshold's
  // reach (libapriltag thresholds by the min and max over 3 x 3 tiles of 4 px).
  constexpr int kPadPx = 16;
  const int y0 = std::max(0, static_cast<int>(std::floor(v_min)) - kPadPx);
  const int y1 = std::min(K.height, static_cast<int>(std::ceil(v_max)) + kPadPx + 1);
  if (y0 == 0 && y1 == K.height) return {};
  if (y1 - y0 < 16) return {};  // the detector's minimum: read it all rather than nothing
  return {0, y0, K.width, y1 - y0};
}

}  // namespace enclose::perception
