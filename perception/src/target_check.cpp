#include "enclose/perception/target.hpp"

#include <algorithm>
#include <cmath>

#include "target_internal.hpp"

// The check stage: lines measured where the tags put the target are reported as the
// target only when they behave as its silhouette would (TargetPerception::check_silhouette).
// Edges found beside tags that are not on the target (a pair of curtain edges beside two
// wall tags, a door frame) fail one of these tests; the target's own silhouette passes them
// on every view of the shipped sets (perception/README.md). The outline acquisition
// (target_silhouette.cpp) asks for upright lines and both rims as well.
namespace enclose::perception {

using namespace detail;

namespace {

/// How far a line's ends, as its rows put them, lie from the world-vertical line through
/// its middle [px]: vertical lines in the world meet at the image of the vertical's
/// vanishing point.
double lean_px(const EdgeLine& line, const Eigen::Vector3d& vanishing) {
  // The line as its rows put it (EdgeLine::fitted_slope): the lean they show.
  auto u_at = [&](double v) { return line.u0 + line.fitted_slope * (v - line.v_ref); };
  const double mid_v = 0.5 * (line.v_min + line.v_max);
  Eigen::Vector3d vertical = Eigen::Vector3d(u_at(mid_v), mid_v, 1.0).cross(vanishing);
  const double norm = std::hypot(vertical.x(), vertical.y());
  if (!(norm > 0)) return 0.0;
  vertical /= norm;
  auto distance = [&](double v) { return std::abs(vertical.dot(Eigen::Vector3d(u_at(v), v, 1.0))); };
  return std::max(distance(line.v_min), distance(line.v_max));
}

}  // namespace

bool TargetPerception::runs_on_past_end(const cv::Mat& gray, const EdgeLine& line, const EdgeSearch& search, bool top,
                                        const std::vector<cv::Rect>& drawn, bool* outside_drawn) const {
  // Past either end no straight edge goes on: above the top (seen from below it) the side
  // simply ends, below the bottom the rim's ellipse curves away from the line. Searched as
  // long as the side itself (12 rows at least): a nearer robot of the same apparent width,
  // a door or a curtain runs on for several times the target's height.
  const double length = search.v_end - search.v_begin;
  const double extent = std::max(12.0, 2.0 * length);
  EdgeSearch beyond = search;
  // Followed as its rows put it (EdgeLine::fitted_slope), not as the silhouette would go:
  // what is asked is whether the edge found goes on.
  beyond.u0 = line.u0, beyond.slope = line.fitted_slope, beyond.v_ref = line.v_ref;
  beyond.suspect_rows.clear();
  beyond.excluded_rows.clear();
  // Whatever goes on there, leaning or not, is no silhouette's end: no upright prior.
  beyond.vertical_vanishing.setZero();
  if (top) {
    beyond.v_end = search.v_begin - options_.rim_margin_px - 1.0;
    beyond.v_begin = beyond.v_end - extent;
  } else {
    beyond.v_begin = search.v_end + options_.rim_margin_px + 1.0;
    beyond.v_end = beyond.v_begin + extent;
  }
  // Past the image's border nothing can be told: a search that keeps fewer than a quarter
  // of its rows (6 at least) in the image does not judge (a near target's top beyond the
  // image's top; before, 2 rows there "went on" on two path-traced views at 1.8 m).
  const double inside = std::min<double>(beyond.v_end, gray.rows - 1) - std::max(beyond.v_begin, 0.0);
  if (inside < std::max(6.0, 0.25 * extent)) return false;
  EdgeOptions narrow = frame_edge_options();
  narrow.search_half_width_px = 2;
  // Asked of the area method whatever measured the edge: its flanks must be flat for a
  // row to give a point. The edge model's free shading terms fit a step of three to five
  // noise sigmas into a flat, noisy sky (a dim sensor's, 7 grey levels), and a third of a
  // 2 px search's rows then line up by chance.
  if (narrow.method == EdgeMethod::model) narrow.method = EdgeMethod::area;
  // A few rows on the line are enough to say it goes on: another object's tag or texture
  // just past the end may leave no more than that.
  narrow.min_points = 3;
  if (outside_drawn && !drawn_covers(drawn, find_edge_footprint(camera_, beyond, narrow), gray.size())) {
    *outside_drawn = true;
    return false;
  }
  const EdgeLine on = find_edge(gray, camera_, beyond, narrow);
  return on.found && on.inliers >= 0.3 * std::max(1, on.rows_searched);
}

bool TargetPerception::rims_seen(const cv::Mat& gray, const cv::Mat* colour, const Eigen::Matrix3d& R_WC,
                                 const TargetGeometry& g) const {
  const float* linear = linear_values(options_.edges.transfer);
  const Eigen::Matrix3d R_CW = R_WC.transpose();
  const double r = target_.radius, rho = g.axis_xy.norm();
  if (!(rho > r)) return false;
  const double towards_camera = std::atan2(-g.axis_xy.y(), -g.axis_xy.x());
  const double visible = std::acos(r / rho);  // half the front arc, to the tangent points
  constexpr int kSamples = 24;
  // The planes a rim may show on: grey, and a colour frame's three channels. A sky whose
  // brightness crosses the side's along the rim flips grey's step there (a blue side under
  // a low sun's brown sky: 9 samples brighter, 14 darker), where the blue channel's keeps
  // one sign: the rim is seen where any one plane shows it.
  const int planes = colour && colour->type() == CV_8UC3 ? 4 : 1;
  auto value = [&](int plane, int v, int u) {
    return plane == 0 ? linear[gray.at<uint8_t>(v, u)] : linear[colour->at<cv::Vec3b>(v, u)[plane - 1]];
  };
  for (const bool top : {true, false}) {
    int samples = 0, brighter[4] = {}, darker[4] = {};
    for (int i = 0; i < kSamples; ++i) {
      // The middle 60% of the front arc, where the rim runs across the image's columns.
      const double a = towards_camera + 0.6 * visible * (2.0 * (i + 0.5) / kSamples - 1.0);
      const Eigen::Vector3d p_C = R_CW * Eigen::Vector3d(g.axis_xy.x() + r * std::cos(a),
                                                         g.axis_xy.y() + r * std::sin(a), top ? g.z_top : g.z_bottom);
      if (p_C.z() < 0.05) continue;
      const Eigen::Vector2d px = camera_.project(p_C);
      if (!std::isfinite(px.x()) || !std::isfinite(px.y())) continue;
      const int u = static_cast<int>(std::lround(px.x())), v = static_cast<int>(std::lround(px.y()));
      if (u < 0 || u >= gray.cols || v < 4 || v + 4 >= gray.rows) continue;
      ++samples;
      for (int plane = 0; plane < planes; ++plane) {
        double above = 0, below = 0;
        for (int k = 2; k <= 4; ++k) above += value(plane, v - k, u), below += value(plane, v + k, u);
        const double step = (below - above) / 3.0;
        brighter[plane] += step >= 0.5 * options_.edges.min_contrast;
        darker[plane] += step <= -0.5 * options_.edges.min_contrast;
      }
    }
    // The top rim against one background: one sign along 60% of it. The bottom rim
    // against the ground, whose texture (tiles, gravel) may flip the step's sign: a step
    // of either sign along half of it.
    bool seen = false;
    for (int plane = 0; plane < planes; ++plane)
      seen |= samples >= 4 && (top ? std::max(brighter[plane], darker[plane]) >= 0.6 * samples
                                   : brighter[plane] + darker[plane] >= 0.5 * samples);
    if (!seen) return false;
  }
  return true;
}

bool TargetPerception::upright(const Measurement& m, const Eigen::Matrix3d& R_WC) const {
  const Eigen::Vector3d vanishing = vertical_vanishing(camera_.intrinsics, R_WC);
  for (const EdgeLine* l : {&m.left, &m.right})
    if (lean_px(*l, vanishing) > std::max(options_.max_lean_px, options_.max_lean_fraction * (l->v_max - l->v_min)))
      return false;
  return true;
}

MeasurementStatus TargetPerception::check_silhouette(const cv::Mat& gray, const Eigen::Matrix3d& R_WC,
                                                     const TargetGeometry& placed, const Measurement& m,
                                                     const std::vector<cv::Rect>& drawn, bool* outside_drawn) const {
  // The target's tags read this frame lie between its lines.
  if (!tags_between(m)) return MeasurementStatus::tags_outside;
  // The width gives the range, r / sin(beta): it must be the tags' range.
  const double rho_tags = placed.axis_xy.norm();
  const double rho = target_.radius / std::sin(m.beta);
  if (!(std::abs(rho - rho_tags) <= options_.max_width_range_mismatch * rho_tags))
    return MeasurementStatus::width_mismatch;
  if (!upright(m, R_WC)) return MeasurementStatus::not_vertical;
  // Seen from below its top, nothing goes on above the target's side. (Below its bottom a
  // shadow the sun casts straight towards the camera lies in the plane of the line of
  // sight, and so on the line's continuation: the bottom end is not judged here.)
  TargetGeometry g = placed;
  g.axis_xy = rho * Eigen::Vector2d(std::cos(m.phi), std::sin(m.phi));
  EdgeSearch search[2];
  if (g.z_top > 0.05 &&
      predict_silhouette(camera_, R_WC, g, target_.radius, options_.rim_margin_px, &search[0], &search[1]))
    for (int k = 0; k < 2; ++k)
      if (runs_on_past_end(gray, k == 0 ? m.left : m.right, search[k], true, drawn, outside_drawn))
        return MeasurementStatus::edges_run_on;
  return MeasurementStatus::ok;
}

}  // namespace enclose::perception
