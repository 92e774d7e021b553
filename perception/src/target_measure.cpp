#include "enclose/perception/target.hpp"
#include "enclose/perception/angles.hpp"

#include <algorithm>
#include <cmath>

#include "enclose/perception/shading_free.hpp"
#include "median.hpp"
#include "target_internal.hpp"

// Locating the silhouette's edges where the prediction puts them and measuring the
// bearing and half-angle from them (TargetPerception::measure).
namespace enclose::perception {

using namespace detail;

namespace {

/// An undistorted pixel position, rounded to the distorted image's pixel that shows it.
cv::Point distorted_pixel_at(const CameraModel& camera, double u, double v) {
  const Eigen::Vector2d p = camera.distorted_pixel({u, v});
  return {static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y()))};
}

/// Where the shading-free plane's direction is sampled (shading_free_direction): a grid
/// over the middle of the predicted side, and the background beyond each edge's widest
/// search (`reach_px` outward), where neither a wrong prediction nor the rim reaches.
std::pair<std::vector<cv::Point>, std::vector<cv::Point>> colour_samples(const CameraModel& camera,
                                                                         const EdgeSearch (&search)[2], int reach_px) {
  std::vector<cv::Point> target, background;
  const double v0 = std::max(search[0].v_begin, search[1].v_begin), v1 = std::min(search[0].v_end, search[1].v_end);
  auto edge_u = [&](const EdgeSearch& s, double v) { return s.u0 + s.slope * (v - s.v_ref); };
  constexpr int kRows = 8, kColumns = 8;
  for (int i = 0; i < kRows; ++i) {
    const double v = v0 + (v1 - v0) * (i + 0.5) / kRows;
    const double ul = edge_u(search[0], v), ur = edge_u(search[1], v);
    for (int j = 0; j < kColumns; ++j)
      target.push_back(distorted_pixel_at(camera, ul + (ur - ul) * (0.2 + 0.6 * (j + 0.5) / kColumns), v));
    for (const EdgeSearch& s : search) {
      const double outward = s.side == EdgeSide::left ? -1.0 : 1.0;
      for (int k = 0; k < 3; ++k)
        background.push_back(distorted_pixel_at(camera, edge_u(s, v) + outward * (reach_px + 2 * k), v));
    }
  }
  return {target, background};
}

/// Whether a line's inliers run the whole length of its search: a line that stops short
/// has rows it could not read, or belongs to something shorter than the target.
bool spans_edge(const EdgeLine& line, const EdgeSearch& search) {
  return line.found && reaches_top(line, search) && reaches_bottom(line, search);
}

/// The inlier rows of a line found in grey whose pixel just outside it (one pixel beyond
/// the line, away from the target) has the target's chromaticity, while the background
/// four pixels out does not: rows where grey found the end of a shadow on the side, whose
/// shadowed part matched the background's grey, not the silhouette. Chromaticities (the
/// shading-free value over the pixel's brightness) are compared, so a background's own
/// brightness texture (a checkerboard's dark squares) reads as background. Rows whose
/// background has too little colour contrast give no verdict.
int rows_target_coloured_outside(const cv::Mat& bgr, Transfer transfer, const ShadingFreeDirection& d,
                                 const CameraModel& camera, const EdgeLine& line, EdgeSide side, double min_contrast) {
  const double outward = side == EdgeSide::left ? -1.0 : 1.0;
  auto in_image = [&](cv::Point q) { return q.x >= 0 && q.y >= 0 && q.x < bgr.cols && q.y < bgr.rows; };
  int rows = 0;
  for (const Eigen::Vector2d& p : line.inlier_points_px) {
    const cv::Point near_px = distorted_pixel_at(camera, p.x() + outward, p.y());
    const cv::Point far_px = distorted_pixel_at(camera, p.x() + 4 * outward, p.y());
    if (!in_image(near_px) || !in_image(far_px)) continue;
    const Eigen::Vector3d near = linear_colour(bgr, transfer, near_px), far = linear_colour(bgr, transfer, far_px);
    const double background = d.weights.dot(far);
    if (background < min_contrast || near.norm() < min_contrast) continue;
    rows += d.weights.dot(near) / near.norm() < 0.35 * background / far.norm();
  }
  return rows;
}

/// The colour difference across a found line, target side minus background, in linear
/// BGR: per component, the median over up to 16 of its inlier rows of the pixels 3 px
/// either side (past the mixed pixel, inside the flanks the edge model reads).
Eigen::Vector3d colour_step(const cv::Mat& bgr, Transfer transfer, const CameraModel& camera, const EdgeLine& line,
                            EdgeSide side) {
  const double outward = side == EdgeSide::left ? -1.0 : 1.0;
  auto in_image = [&](cv::Point q) { return q.x >= 0 && q.y >= 0 && q.x < bgr.cols && q.y < bgr.rows; };
  std::vector<double> step[3];
  const std::size_t n = line.inlier_points_px.size(), stride = std::max<std::size_t>(1, n / 16);
  for (std::size_t i = 0; i < n; i += stride) {
    const Eigen::Vector2d& p = line.inlier_points_px[i];
    const cv::Point target_px = distorted_pixel_at(camera, p.x() - 3 * outward, p.y());
    const cv::Point background_px = distorted_pixel_at(camera, p.x() + 3 * outward, p.y());
    if (!in_image(target_px) || !in_image(background_px)) continue;
    const Eigen::Vector3d d = linear_colour(bgr, transfer, target_px) - linear_colour(bgr, transfer, background_px);
    for (int c = 0; c < 3; ++c) step[c].push_back(d[c]);
  }
  if (step[0].empty()) return Eigen::Vector3d::Zero();
  return {upper_median(step[0]), upper_median(step[1]), upper_median(step[2])};
}

/// Marks on each edge search the rows its line should not be judged by (EdgeSearch's
/// suspect_rows and excluded_rows): the target's tag band at each generator (wherever
/// around the side the tags are, one may stand at the silhouette), a coat's mirror image of
/// the ground, and the rows where a detected tag reaches an edge's window.
void mark_rows(const CameraModel& camera, const TargetSpec& target, const EdgeOptions& edges,
               const Eigen::Matrix3d& R_WC, const TargetGeometry& geometry, const std::vector<TagDetection>& tags,
               EdgeSearch (&search)[2]) {
  const Intrinsics& K = camera.intrinsics;
  const double rho = geometry.axis_xy.norm(), beta = std::asin(target.radius / rho);
  const double phi = std::atan2(geometry.axis_xy.y(), geometry.axis_xy.x());
  const double reach_m = std::sqrt(rho * rho - target.radius * target.radius);
  // The band with the tags' white border and a margin.
  const double band_half = 0.5 * target.tag_size * 10.0 / 8.0 + 0.02;
  const double zc = geometry.z_bottom + target.tag_center_height;
  const Eigen::Matrix3d R_CW = R_WC.transpose();
  for (int k = 0; k < 2; ++k) {
    const double azimuth = k == 0 ? phi + beta : phi - beta;
    const Eigen::Vector2d t = reach_m * Eigen::Vector2d(std::cos(azimuth), std::sin(azimuth));
    const std::optional<std::pair<double, double>> band =
        segment_rows(K, R_CW, t, zc - band_half, zc + band_half, 0.05);
    if (band) {
      // The tag's own square: what a far target's short edge is judged by (SuspectRows).
      const std::optional<std::pair<double, double>> core =
          segment_rows(K, R_CW, t, zc - 0.5 * target.tag_size, zc + 0.5 * target.tag_size, 0.05);
      SuspectRows suspect{band->first - 1.0, band->second + 1.0};
      if (core) suspect.core_first = core->first, suspect.core_second = core->second;
      search[k].suspect_rows.push_back(suspect);
    }
    // A coat mirrors the ground where the view looks down on the side (a vertical
    // cylinder keeps the ray's slope): a textured ground's reflection is not the
    // background beside the rim the coat model assumes (CoatedRim), the sky's is.
    if (target.rim_reflectance > 0 && geometry.z_bottom < 0) {
      const std::optional<std::pair<double, double>> below =
          segment_rows(K, R_CW, t, geometry.z_bottom, std::min(0.0, geometry.z_top), 0.05);
      if (below) search[k].suspect_rows.push_back({below->first, below->second});
    }
  }
  // Rows where a detected tag reaches an edge's window: its texture breaks the flank.
  const int reach = edges.search_half_width_px + edges.transition_half_width_px + edges.flank_px;
  for (EdgeSearch& s : search) s.rim.reflectance = target.rim_reflectance, s.rim.f0 = target.coat_f0;
  for (EdgeSearch& s : search)
    for (const TagDetection& t : tags) {
      double u0 = 1e9, u1 = -1e9, v0 = 1e9, v1 = -1e9;
      for (const auto& c : t.corners_px) {
        u0 = std::min(u0, c.x());
        u1 = std::max(u1, c.x());
        v0 = std::min(v0, c.y());
        v1 = std::max(v1, c.y());
      }
      const double ue = s.u0 + s.slope * (0.5 * (v0 + v1) - s.v_ref);
      // The white quiet zone around the black square: one cell of eight.
      const double pad = 0.125 * (u1 - u0) + 2;
      if (ue > u0 - pad - reach && ue < u1 + pad + reach) s.excluded_rows.emplace_back(v0 - pad, v1 + pad);
    }
}

/// Locating one silhouette edge on the frame's planes: grey first, then the colour image's
/// shading-free plane or one of its channels where grey cannot see the edge or sees a
/// shadow's end instead. The colour planes are made when first needed, once per frame.
class EdgeLocator {
 public:
  EdgeLocator(const CameraModel& camera, const PerceptionOptions& options, const cv::Mat& gray, const cv::Mat* colour,
              const std::vector<cv::Rect>& drawn, const EdgeSearch (&search)[2], EdgeOptions wide, EdgeOptions narrow,
              bool tracked, bool lossy)
      : camera_(camera),
        options_(options),
        gray_(gray),
        colour_(colour),
        drawn_(drawn),
        search_(search),
        wide_(wide),
        narrow_(narrow),
        tracked_(tracked),
        lossy_(lossy) {}

  /// Edge k's line; `outside_drawn` set where a pass would read past the drawn regions.
  EdgeLine locate(int k, bool& outside_drawn) {
    outside_drawn_ = false;
    EdgeLine line = two_passes(gray_, search_[k]);
    outside_drawn = outside_drawn_;
    // No colour plane on a lossy frame (Frame::lossy): its colour is coded at half grey's
    // resolution (JPEG's and H.264's 4:2:0 chroma) and sits up to half a pixel off it. On
    // the sample clip's H.264 frames the strongest plane's lines moved both edges one way
    // (phi's RMS error 2.5e-4 -> 3.2e-4 rad on the 49 frames it took); on a 12 m JPEG view
    // of the path-traced set the shading-free plane's line lay 1.0 px inside the limb.
    if (outside_drawn || !colour_ || lossy_) return line;
    free_line_.reset();
    shading_free_for_grey(k, line);
    strongest_plane(k, line);
    return line;
  }

 private:
  bool enough(const EdgeLine& l) const {
    return l.found && l.inliers >= options_.min_inlier_fraction * l.rows_expected();
  }

  /// One edge on one image plane: a wide pass around the prediction, then (unless a
  /// track predicted it to a few pixels) a narrow one around the line found.
  EdgeLine two_passes(const cv::Mat& plane, const EdgeSearch& s) {
    EdgeLine first = find_edge(plane, camera_, s, wide_);
    if (!first.found || tracked_) return first;
    EdgeSearch refined = s;
    refined.u0 = first.u0;
    refined.slope = first.slope;
    refined.v_ref = first.v_ref;
    if (!drawn_covers(drawn_, find_edge_footprint(camera_, refined, narrow_), gray_.size())) {
      outside_drawn_ = true;
      return first;
    }
    EdgeLine line = find_edge(plane, camera_, refined, narrow_);
    line.touches_border = line.touches_border || first.touches_border;
    return line;
  }

  /// The shading-free plane's direction (shading_free.hpp), found once per frame.
  const std::optional<ShadingFreeDirection>& direction() {
    if (direction_tried_) return direction_;
    direction_tried_ = true;
    auto [target_px, background_px] = colour_samples(camera_, search_, wide_.search_half_width_px + 2);
    // With a region-of-interest readout, only the pixels drawn are samples.
    auto undrawn = [&](const cv::Point& p) {
      return !drawn_.empty() &&
             std::none_of(drawn_.begin(), drawn_.end(), [&](const cv::Rect& r) { return r.contains(p); });
    };
    for (auto* px : {&target_px, &background_px}) px->erase(std::remove_if(px->begin(), px->end(), undrawn), px->end());
    // Canny, the pixel-level baseline, reads 8-bit planes only.
    if (options_.edges.method != EdgeMethod::canny)
      direction_ = shading_free_direction(*colour_, options_.edges.transfer, target_px, background_px,
                                          options_.edges.min_contrast);
    return direction_;
  }

  /// Edge k's line on the shading-free plane, found once when first needed.
  const EdgeLine& shading_free_line(int k) {
    if (free_line_) return *free_line_;
    if (free_plane_.empty()) {
      std::vector<cv::Rect> regions;
      for (const EdgeSearch& e : search_) {
        // The refined pass may reach past the wide one by its own half width.
        const cv::Rect r = find_edge_footprint(camera_, e, wide_);
        regions.emplace_back(r.x - kRefineHalfWidthPx, r.y, r.width + 2 * kRefineHalfWidthPx, r.height);
      }
      free_plane_ = shading_free_plane(*colour_, options_.edges.transfer, direction()->weights, regions);
    }
    free_line_ = two_passes(free_plane_, search_[k]);
    free_line_->channel = kShadingFreeChannel;
    return *free_line_;
  }

  const cv::Mat& channel(int c) {
    if (planes_.empty()) cv::split(*colour_, planes_);
    return planes_[static_cast<std::size_t>(c)];
  }

  /// Where grey's line is not the silhouette's, or is not whole, or is not enough.
  void shading_free_for_grey(int k, EdgeLine& line) {
    const EdgeSearch& s = search_[k];
    const std::optional<ShadingFreeDirection>& free = direction();
    // The shading-free plane where grey may have taken a shadow's end on the side for
    // the silhouette (the pixel beyond the line has the target's colour): its line
    // replaces grey's when it is whole.
    if (free && enough(line) &&
        rows_target_coloured_outside(*colour_, options_.edges.transfer, *free, camera_, line, s.side,
                                     options_.edges.min_contrast) >= std::max(3.0, 0.2 * line.inliers)) {
      const EdgeLine& other = shading_free_line(k);
      if (enough(other)) line = other;
    }
    // Where grey's line stops short of the edge's ends (the ground below the horizon as
    // dark as the side, a sky as bright: no grey contrast on those rows), the
    // shading-free plane may see the whole edge: its line is kept when it has more inliers.
    if (free && enough(line) && line.channel != kShadingFreeChannel && !spans_edge(line, s)) {
      const EdgeLine& other = shading_free_line(k);
      if (enough(other) && other.inliers > line.inliers) line = other;
    }
    // Where grey finds too little (a sky as bright as the target's side, a shadowed band
    // too narrow for a flank), the shading-free plane is taken if it finds enough: the
    // side reads flat in it, with no shading for the edge model to follow, where a single
    // colour channel keeps it. Else each colour channel is tried as well, the line with
    // most inliers kept.
    if (!enough(line) && free) {
      const EdgeLine& other = shading_free_line(k);
      if (enough(other)) line = other;
    }
    if (!enough(line)) {
      std::vector<EdgeLine> candidates;
      if (free) candidates.push_back(shading_free_line(k));
      for (int c = 0; c < colour_->channels(); ++c) {
        candidates.push_back(two_passes(channel(c), s));
        candidates.back().channel = c;
      }
      for (const EdgeLine& l : candidates)
        if (l.found && (!line.found || l.inliers > line.inliers)) line = l;
    }
  }

  /// Where grey's step is small beside the colours' (a sky as bright as the side, of
  /// another hue), the edge is measured where the step is largest: the shading-free plane
  /// (no shading for the edge model to follow) or the strongest colour channel. A row's
  /// error from the model's misfit and from quantisation goes as one over the step; the
  /// other plane is taken where its step is at least twice grey's (grey averages the
  /// channels' noise down by no more than that) and it sees as many rows, or nearly.
  void strongest_plane(int k, EdgeLine& line) {
    if (options_.edges.method == EdgeMethod::canny || !line.found || line.channel != -1) return;
    const EdgeSearch& s = search_[k];
    const Eigen::Vector3d step = colour_step(*colour_, options_.edges.transfer, camera_, line, s.side);
    // The BGR weights of the grey conversion (BT.601, cv::COLOR_BGR2GRAY).
    const double grey_step = std::abs(step.dot(Eigen::Vector3d(0.114, 0.587, 0.299)));
    int best = -1;
    double best_step = 2.0 * std::max(grey_step, 0.5 * options_.edges.min_contrast);
    const std::optional<ShadingFreeDirection>& free = direction();
    if (free) {
      const double free_step = std::abs(free->weights.dot(step));
      if (free_step >= best_step) best = kShadingFreeChannel, best_step = free_step;
    }
    for (int c = 0; c < 3; ++c)
      if (std::abs(step[c]) > best_step) best = c, best_step = std::abs(step[c]);
    if (best < 0) return;
    EdgeLine other;
    if (best == kShadingFreeChannel) {
      other = shading_free_line(k);
    } else {
      other = two_passes(channel(best), s);
      other.channel = best;
    }
    if (enough(other) && other.inliers >= 0.8 * line.inliers) line = other;
  }

  const CameraModel& camera_;
  const PerceptionOptions& options_;
  const cv::Mat& gray_;
  const cv::Mat* colour_;
  const std::vector<cv::Rect>& drawn_;
  const EdgeSearch (&search_)[2];
  EdgeOptions wide_, narrow_;
  bool tracked_, lossy_;
  bool outside_drawn_ = false;
  std::vector<cv::Mat> planes_;  // the colour image's channels, split when first needed
  bool direction_tried_ = false;
  std::optional<ShadingFreeDirection> direction_;
  cv::Mat free_plane_;
  std::optional<EdgeLine> free_line_;  // this edge's line on the shading-free plane
};

}  // namespace

/// A predicted edge outside the image over all its rows: cut by the border.
bool TargetPerception::predicted_outside(const EdgeSearch& s) const {
  const double ua = s.u0 + s.slope * (s.v_begin - s.v_ref), ub = s.u0 + s.slope * (s.v_end - s.v_ref);
  const double lo = options_.border_margin_px, hi = camera_.intrinsics.width - 1 - options_.border_margin_px;
  return (ua < lo && ub < lo) || (ua > hi && ub > hi);
}

/// The model method's PSF for both edges (choose_shared_psf), read on the grey plane over
/// the edges inside the image and the drawn regions; the colour planes are read with it too
/// (the lens blurs every plane alike).
int TargetPerception::shared_psf(const cv::Mat& gray, const std::vector<cv::Rect>& drawn, const EdgeSearch (&search)[2],
                                 const EdgeOptions& wide) const {
  if (wide.method != EdgeMethod::model) return -1;
  std::vector<EdgeSearch> inside;
  for (const EdgeSearch& s : search)
    if (!predicted_outside(s) && drawn_covers(drawn, find_edge_footprint(camera_, s, wide), gray.size()))
      inside.push_back(s);
  return choose_shared_psf(gray, camera_, inside, wide);
}

Measurement TargetPerception::measure(const cv::Mat& gray, const cv::Mat* colour, const Eigen::Matrix3d& R_WC,
                                      const TargetGeometry& geometry, Measurement m, const std::vector<cv::Rect>& drawn,
                                      int model_psf) {
  EdgeSearch search[2];
  if (!predict_silhouette(camera_, R_WC, geometry, target_.radius, options_.rim_margin_px, &search[0], &search[1])) {
    m.status = MeasurementStatus::target_lost;
    return m;
  }
  // Too small: the silhouette is narrower than the edge windows or too short.
  const double width_px = std::abs(search[1].u0 - search[0].u0);
  const double rows = std::min(search[0].v_end - search[0].v_begin, search[1].v_end - search[1].v_begin);
  if (width_px < 2.0 * (options_.edges.transition_half_width_px + options_.edges.flank_px) ||
      rows < options_.min_edge_rows) {
    m.status = MeasurementStatus::too_small;
    return m;
  }
  mark_rows(camera_, target_, options_.edges, R_WC, geometry, m.tags, search);
  EdgeOptions wide = first_pass_options(m.tracked, width_px);
  EdgeOptions narrow = frame_edge_options();
  narrow.search_half_width_px = std::min(kRefineHalfWidthPx, options_.edges.search_half_width_px);
  m.model_psf = wide.model_psf = narrow.model_psf = model_psf >= 0 ? model_psf : shared_psf(gray, drawn, search, wide);
  EdgeLocator locator(camera_, options_, gray, colour, drawn, search, wide, narrow, m.tracked, lossy_);
  EdgeLine lines[2];
  bool cut = false;
  for (int k = 0; k < 2; ++k) {
    const EdgeSearch& s = search[k];
    if (predicted_outside(s)) {
      cut = true;
      continue;
    }
    bool outside_drawn = !drawn_covers(drawn, find_edge_footprint(camera_, s, wide), gray.size());
    if (!outside_drawn) lines[k] = locator.locate(k, outside_drawn);
    if (outside_drawn) {
      m.needs_full_frame = true;
      return m;
    }
  }
  m.left = lines[0];
  m.right = lines[1];
  if (cut) {
    m.status = MeasurementStatus::cut_by_border;
    return m;
  }
  return bearings_from_lines(R_WC, m);
}

Measurement TargetPerception::bearings_from_lines(const Eigen::Matrix3d& R_WC, Measurement m) const {
  const Intrinsics& K = camera_.intrinsics;
  for (const EdgeLine* l : {&m.left, &m.right}) {
    const double needed = options_.min_inlier_fraction * l->rows_expected();
    if (!(l->found && l->inliers >= needed)) {
      if (l->touches_border) m.status = MeasurementStatus::cut_by_border;
      // The rows' line leans where the upright ones take too few: the camera's attitude
      // is not the one reported, or the edge is not a vertical's.
      else if (l->leaning_inliers >= needed)
        m.status = MeasurementStatus::not_vertical;
      // Followed without tags and no line at all where the edge should be: gone.
      else if (m.tracked && !l->found)
        m.status = MeasurementStatus::target_lost;
      else
        m.status = MeasurementStatus::too_occluded;
      return m;
    }
    const double u = l->u_at(0.5 * (l->v_min + l->v_max));
    if (u < options_.border_margin_px || u > K.width - 1 - options_.border_margin_px) {
      m.status = MeasurementStatus::cut_by_border;
      return m;
    }
  }
  // Where the camera's attitude is trusted (the upright prior is on), each line is the
  // world vertical's image through its rows' weighted centroid: a silhouette's generator
  // is vertical, so only its position is measured, not its lean as well (beta's RMS error
  // on the path-traced set from the tags 1.1e-3 -> 5.1e-4 rad, on edges_conditions
  // 1.6e-4 -> 4.6e-5). The rows' own slope stays in EdgeLine::fitted_slope; every test of
  // the rows (the lean, what runs on past an end) reads that one.
  if (options_.max_lean_px > 0 || options_.max_lean_fraction > 0) {
    const Eigen::Vector3d vanishing = vertical_vanishing(K, R_WC);
    for (EdgeLine* l : {&m.left, &m.right}) {
      const double du = vanishing.x() - vanishing.z() * l->u0, dv = vanishing.y() - vanishing.z() * l->v_ref;
      if (std::abs(dv) > 1e-12) l->slope = du / dv;
    }
  }
  m.g_left = edge_azimuth(camera_, R_WC, m.left);
  m.g_right = edge_azimuth(camera_, R_WC, m.right);
  const double half_diff = 0.5 * wrap_pi(m.g_left - m.g_right);
  m.beta = half_diff;
  m.phi = wrap_pi(m.g_right + half_diff);
  if (!(m.beta > 0)) {
    m.status = MeasurementStatus::target_lost;
    return m;
  }
  // Uncertainty: each line's position error at its centre, through the azimuth.
  auto sigma_g = [&](const EdgeLine& l) {
    EdgeLine shifted = l;
    shifted.u0 += 1.0;
    return std::abs(wrap_pi(edge_azimuth(camera_, R_WC, shifted) - edge_azimuth(camera_, R_WC, l))) * l.sigma_u_px;
  };
  const double sl = sigma_g(m.left), sr = sigma_g(m.right);
  m.sigma_phi = m.sigma_beta = 0.5 * std::hypot(sl, sr);
  auto line_quality = [&](const EdgeLine& l) {
    const double fraction = static_cast<double>(l.inliers) / l.rows_expected();
    return std::min(1.0, fraction) * std::exp(-l.rms_residual_px / 0.5) *
           std::min(1.0, l.contrast / (4.0 * options_.edges.min_contrast));
  };
  m.quality = std::min(line_quality(m.left), line_quality(m.right));
  m.valid = true;
  m.status = MeasurementStatus::ok;
  return m;
}

}  // namespace enclose::perception
