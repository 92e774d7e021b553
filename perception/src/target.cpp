#include "enclose/perception/target.hpp"
#include "enclose/perception/angles.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include <opencv2/calib3d.hpp>

#include "enclose/perception/image.hpp"
#include "enclose/perception/shading_free.hpp"
#include "median.hpp"

namespace enclose::perception {
namespace {

std::string str(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

void require(bool ok, const std::string& field, double value, const std::string& rule) {
  if (!ok) throw std::invalid_argument(field + " = " + str(value) + ": " + rule);
}

/// The first pass searches this wide around a tag-based prediction, whose range
/// error is a few percent; the second pass re-searches around the first line.
constexpr int kRefineHalfWidthPx = 3;
/// Frames a track survives without a valid measurement before tags are needed again.
constexpr int kMaxLostFrames = 15;
/// The track's velocity extrapolates at most this far [s].
constexpr double kMaxPredictionS = 0.3;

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

/// How close to an end of its search a line's inliers must come to reach it: a pixel and
/// a half, or 8% of a long edge.
double end_tolerance(const EdgeSearch& search) { return std::max(1.5, 0.08 * (search.v_end - search.v_begin)); }

/// Whether a line's inliers reach the top or the bottom end of its search.
bool reaches_top(const EdgeLine& l, const EdgeSearch& s) { return l.v_min <= s.v_begin + end_tolerance(s); }
bool reaches_bottom(const EdgeLine& l, const EdgeSearch& s) { return l.v_max >= s.v_end - end_tolerance(s); }

/// Whether a line's inliers run the whole length of its search: a line that stops short
/// has rows it could not read, or belongs to something shorter than the target.
bool spans_edge(const EdgeLine& line, const EdgeSearch& search) {
  return line.found && reaches_top(line, search) && reaches_bottom(line, search);
}

/// Whether two lines, the silhouette's edges, reach both ends of their searches between
/// them, each over half its search at least.
bool reaches_both_ends(const EdgeLine& left, const EdgeLine& right, const EdgeSearch& left_search,
                       const EdgeSearch& right_search) {
  auto half = [](const EdgeLine& l, const EdgeSearch& s) {
    return l.found && l.v_max - l.v_min >= 0.5 * (s.v_end - s.v_begin);
  };
  return half(left, left_search) && half(right, right_search) &&
         (reaches_top(left, left_search) || reaches_top(right, right_search)) &&
         (reaches_bottom(left, left_search) || reaches_bottom(right, right_search));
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

}  // namespace

const char* to_string(MeasurementStatus s) {
  switch (s) {
    case MeasurementStatus::ok:
      return "ok";
    case MeasurementStatus::no_target_tag:
      return "no_target_tag";
    case MeasurementStatus::target_lost:
      return "target_lost";
    case MeasurementStatus::cut_by_border:
      return "cut_by_border";
    case MeasurementStatus::too_occluded:
      return "too_occluded";
    case MeasurementStatus::too_small:
      return "too_small";
    case MeasurementStatus::wrong_identity:
      return "wrong_identity";
  }
  return "?";
}

void validate(const TargetSpec& s) {
  require(s.radius > 0 && std::isfinite(s.radius), "target.radius", s.radius, "must be > 0");
  require(s.height > 0 && std::isfinite(s.height), "target.height", s.height, "must be > 0");
  require(s.tag_size > 0 && s.tag_size < 2 * M_PI * s.radius, "target.tag_size", s.tag_size,
          "must be > 0 and shorter than the target's circumference");
  require(s.tag_center_height - 0.5 * s.tag_size >= 0 && s.tag_center_height + 0.5 * s.tag_size <= s.height,
          "target.tag_center_height", s.tag_center_height, "the tags must lie on the target's side");
  if (s.tag_ids.empty()) throw std::invalid_argument("target.tag_ids = []: the target needs at least one tag id");
  for (int id : s.tag_ids) require(id >= 0 && id < 587, "target.tag_ids", id, "tag36h11 ids are 0..586");
  require(s.rim_reflectance >= 0 && s.rim_reflectance <= 1, "target.rim_reflectance", s.rim_reflectance,
          "must be in [0, 1]");
}

void validate(const PerceptionOptions& o) {
  const EdgeOptions& e = o.edges;
  require(e.search_half_width_px >= 2 && e.search_half_width_px <= 200, "edges.search_half_width_px",
          e.search_half_width_px, "must be in 2..200");
  require(e.transition_half_width_px >= 1 && e.transition_half_width_px <= 20, "edges.transition_half_width_px",
          e.transition_half_width_px, "must be in 1..20");
  require(e.flank_px >= 1 && e.flank_px <= 20, "edges.flank_px", e.flank_px, "must be in 1..20");
  require(e.min_contrast > 0, "edges.min_contrast", e.min_contrast, "must be > 0");
  require(e.max_flank_roughness > 0, "edges.max_flank_roughness", e.max_flank_roughness, "must be > 0");
  require(e.inlier_threshold_px > 0, "edges.inlier_threshold_px", e.inlier_threshold_px, "must be > 0");
  require(e.row_step >= 1, "edges.row_step", e.row_step, "must be >= 1");
  require(e.min_points >= 3, "edges.min_points", e.min_points, "must be >= 3");
  require(o.tag_interval >= 1, "tag_interval", o.tag_interval, "must be >= 1");
  require(o.decimated_tags_min_side_px >= 0 && std::isfinite(o.decimated_tags_min_side_px),
          "decimated_tags_min_side_px", o.decimated_tags_min_side_px, "must be finite and >= 0");
  require(o.rim_margin_px >= 0, "rim_margin_px", o.rim_margin_px, "must be >= 0");
  require(o.min_edge_rows >= 3, "min_edge_rows", o.min_edge_rows, "must be >= 3");
  require(o.min_inlier_fraction > 0 && o.min_inlier_fraction <= 1, "min_inlier_fraction", o.min_inlier_fraction,
          "must be in (0, 1]");
  require(o.border_margin_px >= 0, "border_margin_px", o.border_margin_px, "must be >= 0");
  require(o.tag_search_min_distance > 0 && std::isfinite(o.tag_search_min_distance), "tag_search_min_distance",
          o.tag_search_min_distance, "must be finite and > 0");
}

Eigen::Matrix3d camera_rotation(const CameraPose& pose) {
  return camera_to_world(Eigen::Vector2d::Zero(), 0.0, pose.yaw, pose.tilt).linear();
}

bool predict_silhouette(const CameraModel& camera, const Eigen::Matrix3d& R_WC, const TargetGeometry& g, double radius,
                        double rim_margin_px, EdgeSearch* left, EdgeSearch* right) {
  const double rho = g.axis_xy.norm();
  if (rho <= radius * 1.0001) return false;
  const double beta = std::asin(radius / rho), phi = std::atan2(g.axis_xy.y(), g.axis_xy.x());
  const double reach = std::sqrt(rho * rho - radius * radius);
  const Intrinsics& K = camera.intrinsics;
  const Eigen::Matrix3d R_CW = R_WC.transpose();
  // The limb's curvature in the image (CoatedRim::limb_radius_px), from a surface point
  // a small angle in from the tangent point `t` at the generator's middle, `mid` (camera
  // frame): its distance from the silhouette in pixels and its incidence, 2 x / cos^2 i.
  auto limb_radius_px = [&](const Eigen::Vector2d& t, const Eigen::Vector3d& mid) {
    const double z = (R_WC * mid).z();
    const Eigen::Vector2d normal = (t - g.axis_xy) / radius;
    // Of the two points 0.05 rad either way, the one on the visible side faces the camera.
    Eigen::Vector3d q_W = Eigen::Vector3d::Zero();
    double cos_i = -1;
    for (double turn : {-0.05, 0.05}) {
      const Eigen::Vector2d n(std::cos(turn) * normal.x() - std::sin(turn) * normal.y(),
                              std::sin(turn) * normal.x() + std::cos(turn) * normal.y());
      const Eigen::Vector3d q(g.axis_xy.x() + radius * n.x(), g.axis_xy.y() + radius * n.y(), z);
      const double c = -q.normalized().dot(Eigen::Vector3d(n.x(), n.y(), 0.0));
      if (c > cos_i) cos_i = c, q_W = q;
    }
    const Eigen::Vector3d q = R_CW * q_W;
    if (q.z() <= 0 || mid.z() <= 0 || !(cos_i > 0)) return 0.0;
    const double x = std::abs(K.fx * (q.x() / q.z() - mid.x() / mid.z()));
    return 2.0 * x / (cos_i * cos_i);
  };
  auto make = [&](double azimuth, EdgeSide side, EdgeSearch* out) {
    const Eigen::Vector2d t = reach * Eigen::Vector2d(std::cos(azimuth), std::sin(azimuth));
    Eigen::Vector3d a = R_CW * Eigen::Vector3d(t.x(), t.y(), g.z_bottom);
    Eigen::Vector3d b = R_CW * Eigen::Vector3d(t.x(), t.y(), g.z_top);
    // Clip the generator to the half-space in front of the camera.
    const double near = 0.05;
    if (a.z() < near && b.z() < near) return false;
    if (a.z() < near) a = b + (a - b) * ((b.z() - near) / (b.z() - a.z()));
    if (b.z() < near) b = a + (b - a) * ((a.z() - near) / (a.z() - b.z()));
    const Eigen::Vector2d pa(K.fx * a.x() / a.z() + K.cx, K.fy * a.y() / a.z() + K.cy);
    const Eigen::Vector2d pb(K.fx * b.x() / b.z() + K.cx, K.fy * b.y() / b.z() + K.cy);
    if (std::abs(pa.y() - pb.y()) < 1e-9) return false;
    out->side = side;
    out->v_ref = 0.5 * (pa.y() + pb.y());
    out->u0 = 0.5 * (pa.x() + pb.x());
    out->slope = (pb.x() - pa.x()) / (pb.y() - pa.y());
    const double length = std::abs(pa.y() - pb.y());
    const double margin = std::max(rim_margin_px, 0.02 * length);
    out->v_begin = std::min(pa.y(), pb.y()) + margin;
    out->v_end = std::max(pa.y(), pb.y()) - margin;
    // Rows far outside the image only cost time: keep a generous band around it.
    out->v_begin = std::max(out->v_begin, -0.5 * K.height);
    out->v_end = std::min(out->v_end, 1.5 * K.height);
    out->excluded_rows.clear();
    out->rim.limb_radius_px = limb_radius_px(t, (a + b) / 2);
    return true;  // an empty row span is the caller's "too small"
  };
  return make(phi + beta, EdgeSide::left, left) && make(phi - beta, EdgeSide::right, right);
}

double edge_azimuth(const CameraModel& camera, const Eigen::Matrix3d& R_WC, const EdgeLine& line) {
  const Intrinsics& K = camera.intrinsics;
  Eigen::Matrix3d Km;
  Km << K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1;
  // The plane through the camera centre and the image line has normal K^T l.
  const Eigen::Vector3d n_W = R_WC * (Km.transpose() * line.homogeneous());
  Eigen::Vector3d d = Eigen::Vector3d::UnitZ().cross(n_W);
  if (d.dot(R_WC.col(2)) < 0) d = -d;
  return std::atan2(d.y(), d.x());
}

TargetPerception::TargetPerception(const CameraModel& camera, TargetSpec target, PerceptionOptions options)
    : camera_(camera), target_(std::move(target)), options_(options), detector_(options.tags) {
  validate(target_);
  validate(options_);
}

namespace {

/// The undistorted rows (top, bottom) a vertical segment spans in the image: at level-frame
/// position `xy`, from height z0 to z1 relative to the optical centre. Nothing when an end
/// lies within `near` metres of the camera plane.
std::optional<std::pair<double, double>> segment_rows(const Intrinsics& K, const Eigen::Matrix3d& R_CW,
                                                      const Eigen::Vector2d& xy, double z0, double z1, double near) {
  double v[2];
  for (int e = 0; e < 2; ++e) {
    const Eigen::Vector3d p = R_CW * Eigen::Vector3d(xy.x(), xy.y(), e == 0 ? z0 : z1);
    if (!(p.z() > near)) return std::nullopt;
    v[e] = K.fy * p.y() / p.z() + K.cy;
  }
  return std::make_pair(std::min(v[0], v[1]), std::max(v[0], v[1]));
}

/// A tag on the target's side stands upright on a vertical cylinder: its up axis is the
/// world's, its normal horizontal. Tags more than this far from upright are refused.
constexpr double kMaxTagTiltRad = 0.35;

/// The target's base centre (level frame, optical centre at the origin) from one of its
/// tags: the physical poses, best first. IPPE gives two poses for a planar square, and a
/// tag may be mounted turned, which the decoder reports as a rotation of its corner order.
/// Of the two poses for each of the four corner orders, those whose up axis lies within
/// kMaxTagTiltRad of the world's vertical are physical (the others tip the tag's normal
/// out of the horizontal plane or turn it over), the most vertical first. Seen nearly
/// level, IPPE's two poses of a small tag can both be upright, mirrored in yaw about the
/// line of sight: both are returned (when they put the axis apart), for the silhouette
/// to decide.
std::vector<Eigen::Vector3d> tag_origins(const std::array<Eigen::Vector2d, 4>& corners,
                                         const std::vector<cv::Point3d>& model, const Eigen::Matrix3d& R_WC) {
  const cv::Matx33d identity = cv::Matx33d::eye();
  std::vector<std::pair<double, Eigen::Vector3d>> upright;  // (up . z, origin)
  for (int turn = 0; turn < 4; ++turn) {
    std::vector<cv::Point2d> image;
    for (int q = 0; q < 4; ++q) {
      const Eigen::Vector2d& c = corners[static_cast<std::size_t>((q + turn) % 4)];
      image.emplace_back(c.x(), c.y());
    }
    std::vector<cv::Mat> rvecs, tvecs;
    try {
      cv::solvePnPGeneric(model, image, identity, cv::noArray(), rvecs, tvecs, false, cv::SOLVEPNP_IPPE);
    } catch (const cv::Exception&) {
      continue;  // degenerate corners (collinear): this order gives no pose
    }
    for (std::size_t k = 0; k < rvecs.size(); ++k) {
      cv::Matx33d R;
      cv::Rodrigues(rvecs[k], R);
      const cv::Vec3d tv(tvecs[k]);
      if (!(tv[2] > 0)) continue;
      // The model's up axis (+z) in the level frame.
      const Eigen::Vector3d up_W = R_WC * Eigen::Vector3d(R(0, 2), R(1, 2), R(2, 2));
      if (up_W.z() > std::cos(kMaxTagTiltRad))
        upright.emplace_back(up_W.z(), R_WC * Eigen::Vector3d(tv[0], tv[1], tv[2]));
    }
  }
  std::sort(upright.begin(), upright.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  std::vector<Eigen::Vector3d> origins;
  for (const auto& [cos_up, origin] : upright) {
    bool distinct = true;
    for (const Eigen::Vector3d& o : origins) distinct &= (o - origin).norm() > 0.02 * origin.norm();
    if (distinct && origins.size() < 2) origins.push_back(origin);
  }
  return origins;
}

}  // namespace

std::optional<TargetGeometry> TargetPerception::geometry_from_tags(const std::vector<TagDetection>& tags,
                                                                   const Eigen::Matrix3d& R_WC, int choice,
                                                                   bool* has_alternative) const {
  bool alternatives = false;
  const Intrinsics& K = camera_.intrinsics;
  // The tag's corners on the cylinder, in a frame with the axis at the origin at
  // ground level and the tag facing +x (libapriltag's corner order: BL, BR, TR, TL).
  const double r = target_.radius, half_arc = 0.5 * target_.tag_size / r;
  const double z0 = target_.tag_center_height - 0.5 * target_.tag_size, z1 = z0 + target_.tag_size;
  const std::vector<cv::Point3d> model{{r * std::cos(half_arc), -r * std::sin(half_arc), z0},
                                       {r * std::cos(half_arc), r * std::sin(half_arc), z0},
                                       {r * std::cos(half_arc), r * std::sin(half_arc), z1},
                                       {r * std::cos(half_arc), -r * std::sin(half_arc), z1}};
  Eigen::Vector2d sum_xy = Eigen::Vector2d::Zero();
  double sum_z = 0, sum_w = 0;
  for (const TagDetection& t : tags) {
    if (!target_.tag_ids.count(t.id)) continue;
    // Corners in undistorted normalised coordinates: every lens model the camera has, where
    // solvePnP knows only plumb_bob and rational_polynomial.
    std::array<Eigen::Vector2d, 4> normalised;
    for (std::size_t q = 0; q < 4; ++q)
      normalised[q] = camera_.undistort({(t.corners_px[q].x() - K.cx) / K.fx, (t.corners_px[q].y() - K.cy) / K.fy});
    const std::vector<Eigen::Vector3d> origins = tag_origins(normalised, model, R_WC);
    if (origins.empty()) continue;
    const Eigen::Vector3d* origin_W =
        &origins[std::min<std::size_t>(static_cast<std::size_t>(choice), origins.size() - 1)];
    alternatives |= origins.size() > 1;
    // Weight by the tag's area in the image: big tags give the better pose.
    const double area = std::abs((t.corners_px[2] - t.corners_px[0]).x() * (t.corners_px[2] - t.corners_px[0]).y());
    sum_xy += area * origin_W->head<2>();
    sum_z += area * origin_W->z();
    sum_w += area;
  }
  if (has_alternative) *has_alternative = alternatives;
  if (sum_w <= 0) return std::nullopt;
  TargetGeometry g;
  g.axis_xy = sum_xy / sum_w;
  g.z_bottom = sum_z / sum_w;
  g.z_top = g.z_bottom + target_.height;
  return g;
}

cv::Rect TargetPerception::predicted_region(const Eigen::Matrix3d& R_WC, const TargetGeometry& g) const {
  EdgeSearch l, r;
  if (!predict_silhouette(camera_, R_WC, g, target_.radius, 0.0, &l, &r)) return {};
  double u0 = 1e9, u1 = -1e9, v0 = 1e9, v1 = -1e9;
  for (const EdgeSearch* s : {&l, &r})
    for (double v : {s->v_begin, s->v_end}) {
      u0 = std::min(u0, s->u0 + s->slope * (v - s->v_ref));
      u1 = std::max(u1, s->u0 + s->slope * (v - s->v_ref));
      v0 = std::min(v0, v);
      v1 = std::max(v1, v);
    }
  const double pad_u = 0.15 * (u1 - u0) + 10, pad_v = 0.1 * (v1 - v0) + 10;
  const cv::Rect box(cv::Point(static_cast<int>(u0 - pad_u), static_cast<int>(v0 - pad_v)),
                     cv::Point(static_cast<int>(u1 + pad_u), static_cast<int>(v1 + pad_v)));
  return box & cv::Rect(0, 0, camera_.intrinsics.width, camera_.intrinsics.height);
}

cv::Mat TargetPerception::checked_gray(const Frame& frame) const {
  std::ostringstream what;
  what << "frame at t = " << frame.time;
  cv::Mat gray = as_gray8(frame.image, what.str());
  const Intrinsics& K = camera_.intrinsics;
  if (gray.cols != K.width || gray.rows != K.height)
    throw ImageError(what.str() + ": size = " + std::to_string(gray.cols) + "x" + std::to_string(gray.rows) +
                     ": must match the calibration's " + std::to_string(K.width) + "x" + std::to_string(K.height));
  return gray;
}

namespace {

/// Whether `r` (clipped to the image) lies inside one of the drawn rectangles (none: the
/// whole image is drawn).
/// The frame's colour image, when it has one (8-bit BGR), for edges grey cannot see.
const cv::Mat* colour_of(const Frame& frame) { return frame.image.type() == CV_8UC3 ? &frame.image : nullptr; }

bool drawn_covers(const std::vector<cv::Rect>& drawn, cv::Rect r, const cv::Size& image) {
  if (drawn.empty()) return true;
  r &= cv::Rect(cv::Point(0, 0), image);
  if (r.area() <= 0) return true;
  for (const cv::Rect& d : drawn)
    if ((r & d) == r) return true;
  return false;
}

}  // namespace

Measurement TargetPerception::process(const Frame& frame) {
  const cv::Mat gray = checked_gray(frame);
  lossy_ = frame.lossy;
  const Intrinsics& K = camera_.intrinsics;
  const Eigen::Matrix3d R_WC = camera_rotation(frame.pose);
  Measurement m;
  m.time = frame.time;
  // What a frame that turns out to need the whole image must leave as it found it.
  const std::int64_t frames_since_tags_before = state_.frames_since_tags;
  const bool retry_full_frame_before = state_.retry_full_frame;
  auto needs_full_frame = [&] {
    state_.frames_since_tags = frames_since_tags_before;
    state_.retry_full_frame = retry_full_frame_before;
    Measurement none;
    none.time = frame.time;
    none.needs_full_frame = true;
    return none;
  };

  const std::optional<TargetGeometry> predicted = predicted_track(frame.time);
  bool tag_alternative = false;  // a tag's other upright IPPE pose places the target elsewhere
  cv::Rect tags_in;              // where the tags were searched when acquiring (empty: everywhere)

  // Tags: on the full frame to acquire (or after a failed tracked frame), on the
  // target's region now and then to confirm.
  std::optional<TargetGeometry> geometry;
  const bool run_tags = tags_due_next();
  state_.frames_since_tags = run_tags ? 0 : state_.frames_since_tags + 1;
  if (run_tags) {
    cv::Rect roi = tags_on_whole_frame() ? cv::Rect() : predicted_region(R_WC, *predicted);
    if (!state_.track && frame.pose.known && frame.pose.height > 0) {
      roi = tag_search_band(R_WC, frame.pose.height);
      tags_in = roi;
    }
    if (!drawn_covers(frame.drawn, roi.area() > 0 ? roi : cv::Rect(0, 0, K.width, K.height), gray.size()))
      return needs_full_frame();
    state_.retry_full_frame = false;
    // Following the target, its tags' size is known: large ones are read at half
    // resolution.
    float decimate = 0.0f;
    if (roi.area() > 0 && tags_in.area() == 0 && options_.decimated_tags_min_side_px > 0 &&
        options_.tags.quad_decimate < 2.0f) {
      const double nearest = predicted->axis_xy.norm() - target_.radius;
      if (nearest > 0 && K.fy * target_.tag_size / nearest >= options_.decimated_tags_min_side_px) decimate = 2.0f;
    }
    m.tags = detector_.detect(gray, roi, decimate);
    m.tags_searched = true;
    geometry = geometry_from_tags(m.tags, R_WC, 0, &tag_alternative);
    if (geometry && tags_in.area() > 0) {
      // Other objects carry their tags at their own heights, outside the target's band:
      // where one stands in front of an edge its tag's rows are left out of the edge
      // search, so the target's region is read for them too.
      const cv::Rect region = predicted_region(R_WC, *geometry) & cv::Rect(0, 0, K.width, K.height);
      if ((region & tags_in) != region && drawn_covers(frame.drawn, region, gray.size()))
        for (const TagDetection& t : detector_.detect(gray, region)) {
          // One straddling the band's border was not found in it: only those read twice are
          // dropped.
          const bool seen = std::any_of(m.tags.begin(), m.tags.end(), [&](const TagDetection& u) {
            return u.id == t.id && (u.center_px - t.center_px).norm() < 2.0;
          });
          if (!seen) m.tags.push_back(t);
        }
    }
    if (!geometry && state_.track) {
      // Another object's tag in the middle of the tracked silhouette at the
      // target's range: the track has slid onto a look-alike robot.
      EdgeSearch l, r;
      if (predict_silhouette(camera_, R_WC, *predicted, target_.radius, 0.0, &l, &r)) {
        const double rho = predicted->axis_xy.norm();
        const double expected_tag_px = K.fy * target_.tag_size / rho;
        for (const TagDetection& t : m.tags) {
          const double u = t.center_px.x(), v = t.center_px.y();
          const double ul = l.u0 + l.slope * (v - l.v_ref), ur = r.u0 + r.slope * (v - r.v_ref);
          const double tag_px = (t.corners_px[3] - t.corners_px[0]).norm();
          if (u > ul + 0.2 * (ur - ul) && u < ur - 0.2 * (ur - ul) && tag_px > 0.7 * expected_tag_px) {
            state_.track.reset();
            m.status = MeasurementStatus::wrong_identity;
            return m;
          }
        }
      }
    }
  }
  if (!geometry) {
    if (!state_.track) {
      if (options_.acquire_from_silhouette && frame.pose.known && frame.pose.height > 0 && frame.drawn.empty()) {
        Measurement s = acquire_by_silhouette(gray, colour_of(frame), R_WC, frame.pose.height, m, tags_in);
        if (s.valid) {
          // Followed from here as if the tags had placed it; they confirm it once readable.
          TargetGeometry found;
          found.axis_xy = target_.radius / std::sin(s.beta) * Eigen::Vector2d(std::cos(s.phi), std::sin(s.phi));
          found.z_bottom = -frame.pose.height;
          found.z_top = found.z_bottom + target_.height;
          state_.track = found;
          state_.track_time = frame.time;
          state_.has_velocity = false;
          state_.lost_frames = 0;
          return s;
        }
      }
      m.status = MeasurementStatus::no_target_tag;
      return m;
    }
    geometry = *predicted;
    m.tracked = true;
  }
  // Lines whose silhouette holds the target's tags read this frame (not a look-alike's).
  auto tags_between = [&](const Measurement& found) {
    for (const TagDetection& t : m.tags) {
      if (!target_.tag_ids.count(t.id)) continue;
      // The lines are in undistorted pixels, the tag's centre as detected.
      const Eigen::Vector2d c = camera_.undistorted_pixel(t.center_px);
      if (c.x() <= found.left.u_at(c.y()) || c.x() >= found.right.u_at(c.y())) return false;
    }
    return true;
  };
  // Following the target, a frame whose tags confirm it is measured where the track
  // predicts, as a tracked frame is: the last frame's edges predict to a pixel, where a
  // small tag's pose may not (seen nearly face-on it fixes its turn about the vertical
  // poorly: at 10 m an 11 px tag put the axis, a metre behind it, 0.3 m to the side, 9 px,
  // past the first pass's 8). Measured from the tags' pose, one tag frame of the Gazebo
  // vision run (t = 121.67 s, quality 0.30) was followed by 359 invalid frames of three
  // robots to the run's end. The tags' own pose places the target only where the track's
  // lines fail or do not hold the target's tags.
  Measurement first;
  bool from_track = false;
  if (!m.tracked && predicted) {
    Measurement as_tracked = m;
    as_tracked.tracked = true;  // the track's single narrow pass
    first = measure(gray, colour_of(frame), R_WC, *predicted, as_tracked, frame.drawn);
    if (first.needs_full_frame) return needs_full_frame();
    first.tracked = false;
    from_track = first.valid && tags_between(first);
    // Its height too is the track's: with the tags' own height, refreshed on each tag
    // frame, 873 of 900 frames circling the target at 8-10.5 m were measured, with the
    // track's 887.
    if (from_track) geometry = predicted;
  }
  if (!from_track) {
    first = measure(gray, colour_of(frame), R_WC, *geometry, m, frame.drawn);
    if (first.needs_full_frame) return needs_full_frame();
    if (!first.valid && tag_alternative) {
      // The tags' other pose: kept if the silhouette is where it says.
      const std::optional<TargetGeometry> other = geometry_from_tags(m.tags, R_WC, 1);
      Measurement second = measure(gray, colour_of(frame), R_WC, *other, m, frame.drawn);
      if (second.needs_full_frame) return needs_full_frame();
      if (second.valid) {
        first = second;
        geometry = other;
      }
    }
    // Several tags that disagree: their area-weighted mean places the target between
    // them, where neither may (on two of the conditions set's shadow views, two tags' mean
    // put both edges outside their searches). Each tag on its own, with each of its
    // upright poses, is tried in turn, the lines kept where every target tag lies between
    // them.
    std::vector<const TagDetection*> own;
    for (const TagDetection& t : m.tags)
      if (target_.tag_ids.count(t.id)) own.push_back(&t);
    for (std::size_t k = 0; !first.valid && own.size() > 1 && k < own.size(); ++k)
      for (int choice = 0; choice < 2 && !first.valid; ++choice) {
        bool alternative = false;
        const std::optional<TargetGeometry> single = geometry_from_tags({*own[k]}, R_WC, choice, &alternative);
        if (!single || (choice == 1 && !alternative)) continue;
        Measurement alone = measure(gray, colour_of(frame), R_WC, *single, m, frame.drawn);
        if (alone.needs_full_frame) return needs_full_frame();
        if (alone.valid && tags_between(alone)) {
          first = alone;
          geometry = single;
        }
      }
  }
  m = first;
  if (m.valid) {
    TargetGeometry next = *geometry;
    const double rho = target_.radius / std::sin(m.beta);
    next.axis_xy = rho * Eigen::Vector2d(std::cos(m.phi), std::sin(m.phi));
    // Relative velocity from consecutive measurements, lightly smoothed.
    const double dt = frame.time - state_.track_time;
    if (state_.track && state_.lost_frames == 0 && dt > 0 && dt <= kMaxPredictionS) {
      const Eigen::Vector2d velocity = (next.axis_xy - state_.track->axis_xy) / dt;
      state_.track_velocity = state_.has_velocity ? 0.5 * (state_.track_velocity + velocity) : velocity;
      state_.has_velocity = true;
    } else {
      state_.has_velocity = false;
    }
    state_.track = next;
    state_.track_time = frame.time;
    state_.lost_frames = 0;
  } else if (state_.track && ++state_.lost_frames > kMaxLostFrames) {
    state_.track.reset();
    state_.has_velocity = false;
  } else if (!state_.track && !m.tracked) {
    // Acquired from tags but not measured: follow the tag-based geometry next time.
    state_.track = *geometry;
    state_.track_time = frame.time;
    state_.has_velocity = false;
    state_.lost_frames = 0;
  }
  // A tracked frame that failed: look for the tags on the whole next frame.
  if (!m.valid && m.tracked) state_.retry_full_frame = true;
  return m;
}

std::optional<TargetGeometry> TargetPerception::predicted_track(double time) const {
  // A robot driving at 2 m/s past a target 2.5 m away shifts its edges by several
  // pixels a frame.
  std::optional<TargetGeometry> predicted = state_.track;
  if (predicted && state_.has_velocity && time > state_.track_time && time - state_.track_time <= kMaxPredictionS)
    predicted->axis_xy += state_.track_velocity * (time - state_.track_time);
  return predicted;
}

std::vector<cv::Rect> TargetPerception::planned_reads(const CameraPose& pose, double time) const {
  // The same decisions as process(): without a track, or after a failed frame, the tags
  // are searched on the whole image.
  if (tags_on_whole_frame()) return {};
  const Eigen::Matrix3d R_WC = camera_rotation(pose);
  const TargetGeometry predicted = *predicted_track(time);
  EdgeSearch search[2];
  if (!predict_silhouette(camera_, R_WC, predicted, target_.radius, options_.rim_margin_px, &search[0], &search[1]))
    return {};
  const cv::Rect image(0, 0, camera_.intrinsics.width, camera_.intrinsics.height);
  std::vector<cv::Rect> reads;
  const bool tags_due = tags_due_next();
  if (tags_due) {
    // The tags on the target's region; then the edges where the tags put them (near the
    // prediction, searched wide), or where the track does if no tag is read.
    const cv::Rect region = predicted_region(R_WC, predicted);
    if (region.area() <= 0) return {};  // the detector would take the whole image
    reads.push_back(region);
  }
  const double width_px = std::abs(search[1].u0 - search[0].u0);
  for (const EdgeSearch& s : search) {
    const cv::Rect r = find_edge_footprint(camera_, s, planned_edge_reach(!tags_due, width_px)) & image;
    if (r.area() > 0) reads.push_back(r);
  }
  // Nothing to read (both edges off the image): the frame is measured as cut; any
  // small rectangle serves, but an empty list would mean the whole frame.
  if (reads.empty()) reads.push_back({0, 0, 1, 1});
  return reads;
}

Measurement TargetPerception::acquire_by_silhouette(const cv::Mat& gray, const cv::Mat* colour,
                                                    const Eigen::Matrix3d& R_WC, double camera_height, Measurement m,
                                                    cv::Rect tags_in) {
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
  struct Candidate {
    double score, rho, azimuth;
  };
  std::vector<Candidate> candidates;
  // Ranges from just outside the target to where it is as narrow as the edge windows
  // allow, 3% apart (a range error the wide first pass absorbs).
  const double narrowest_px = 2.0 * (options_.edges.transition_half_width_px + options_.edges.flank_px) + 2;
  const double rho_max = 2.0 * K.fx * r / narrowest_px;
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
            [](const Candidate& a, const Candidate& b) { return a.score > b.score; });
  // The strongest few distinct candidates are measured, as if the tags had placed them.
  std::vector<Candidate> tried;
  for (const Candidate& c : candidates) {
    if (tried.size() >= 8) break;
    bool seen = false;
    for (const Candidate& t : tried)
      seen |= std::abs(wrap_pi(t.azimuth - c.azimuth)) < std::asin(r / c.rho) && std::abs(t.rho - c.rho) < 0.15 * c.rho;
    if (seen) continue;
    tried.push_back(c);
    TargetGeometry g;
    g.axis_xy = c.rho * Eigen::Vector2d(std::cos(c.azimuth), std::sin(c.azimuth));
    g.z_bottom = -camera_height;
    g.z_top = g.z_bottom + target_.height;
    Measurement got = measure(gray, colour, R_WC, g, m);
    if (!got.valid) continue;
    // The width measured must put the target at the range whose rows it fills.
    const double rho = r / std::sin(got.beta);
    if (std::abs(rho - c.rho) > 0.1 * c.rho) continue;
    // Its edges must run the whole height the target has at that range (a nearer robot of
    // the same apparent width is shorter; a box or a wall runs on past the ends).
    g.axis_xy = rho * Eigen::Vector2d(std::cos(got.phi), std::sin(got.phi));
    EdgeSearch search[2];
    if (!predict_silhouette(camera_, R_WC, g, r, options_.rim_margin_px, &search[0], &search[1])) continue;
    // Its edges must run the whole height between them, each at least half of it: an
    // edge's rows where the side's grey matches the background's (a dark side against
    // the ground below the horizon) give no points, and the other edge's rows show that
    // the object goes on there. A nearer robot starts below the target's top on both.
    bool whole = reaches_both_ends(got.left, got.right, search[0], search[1]);
    for (int k = 0; k < 2 && whole; ++k) {
      const EdgeLine& l = k == 0 ? got.left : got.right;
      const double length = search[k].v_end - search[k].v_begin;
      // Past either end no straight edge goes on: above the top (seen from below it) the
      // side simply ends, below the bottom the rim's ellipse curves away from the line.
      // As long as the side itself (5 rows at least, find_edge's minimum): a nearer robot
      // of the same apparent width runs on for several times the target's height.
      const double extent = std::max(12.0, 2.0 * length);
      for (int end = 0; end < 2 && whole; ++end) {
        if (end == 0 && !(g.z_top > 0.05)) continue;  // seen from above: the cap's rim goes on
        EdgeSearch beyond = search[k];
        beyond.u0 = l.u0, beyond.slope = l.slope, beyond.v_ref = l.v_ref;
        if (end == 0) {
          beyond.v_end = search[k].v_begin - options_.rim_margin_px - 1.0;
          beyond.v_begin = beyond.v_end - extent;
        } else {
          beyond.v_begin = search[k].v_end + options_.rim_margin_px + 1.0;
          beyond.v_end = beyond.v_begin + extent;
        }
        EdgeOptions narrow = frame_edge_options();
        narrow.search_half_width_px = 2;
        // A few rows on the line are enough to say it goes on: another object's tag or
        // texture just past the end may leave no more than that (a nearer robot's tags
        // below a far candidate's bottom).
        narrow.min_points = 3;
        const EdgeLine on = find_edge(gray, camera_, beyond, narrow);
        whole &= !(on.found && on.inliers >= 0.3 * std::max(1, on.rows_searched));
      }
    }
    // Another object's tag between the edges, in the silhouette or in the rows just past
    // it: that object (the target's own are not readable, or tags would have placed it).
    // Where the tags were read only in the target's tag band, the candidate's region is
    // read too: another object carries its tags at its own height.
    const double span = search[0].v_end - search[0].v_begin;
    if (whole && tags_in.area() > 0) {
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
      const double v = t.center_px.y(), u = t.center_px.x();
      whole &= !(v > search[0].v_begin - 2 * span && v < search[0].v_end + 3 * span && u > got.left.u_at(v) &&
                 u < got.right.u_at(v));
    }
    if (!whole) continue;
    // Measured once more where the first measurement put it: the candidate's range was on
    // a 3% grid, and the rows searched (the rims' margins) follow the range.
    Measurement again = measure(gray, colour, R_WC, g, m);
    if (again.valid) got = again;
    got.from_silhouette = true;
    return got;
  }
  m.status = MeasurementStatus::no_target_tag;
  return m;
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

Measurement TargetPerception::process_with_prior(const Frame& frame, const TargetGeometry& geometry) {
  const cv::Mat gray = checked_gray(frame);
  lossy_ = frame.lossy;
  Measurement m;
  m.time = frame.time;
  return measure(gray, colour_of(frame), camera_rotation(frame.pose), geometry, m);
}

EdgeOptions TargetPerception::frame_edge_options() const {
  EdgeOptions o = options_.edges;
  o.lossy = lossy_;
  return o;
}

EdgeOptions TargetPerception::first_pass_options(bool tracked, double width_px) const {
  EdgeOptions o = frame_edge_options();
  // From tags the range is known to a few percent: the first search is wider. A track
  // predicts to a few pixels.
  if (!tracked)
    o.search_half_width_px = std::clamp(static_cast<int>(0.12 * 0.5 * width_px), o.search_half_width_px, 40);
  return o;
}

EdgeOptions TargetPerception::planned_edge_reach(bool tracked, double width_px) const {
  EdgeOptions o = first_pass_options(tracked, width_px);
  // The refined pass (after a wide first one) is centred on the line found inside it.
  if (!tracked) o.search_half_width_px += std::min(kRefineHalfWidthPx, options_.edges.search_half_width_px);
  return o;
}

Measurement TargetPerception::measure(const cv::Mat& gray, const cv::Mat* colour, const Eigen::Matrix3d& R_WC,
                                      const TargetGeometry& geometry, Measurement m,
                                      const std::vector<cv::Rect>& drawn) {
  const Intrinsics& K = camera_.intrinsics;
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
  // The band of rows the tags occupy, on each generator (wherever around the side the
  // tags are, one may stand at the silhouette), with its white border and a margin.
  {
    const double rho = geometry.axis_xy.norm(), beta = std::asin(target_.radius / rho);
    const double phi = std::atan2(geometry.axis_xy.y(), geometry.axis_xy.x());
    const double reach_m = std::sqrt(rho * rho - target_.radius * target_.radius);
    const double band_half = 0.5 * target_.tag_size * 10.0 / 8.0 + 0.02;
    const double zc = geometry.z_bottom + target_.tag_center_height;
    const Eigen::Matrix3d R_CW = R_WC.transpose();
    for (int k = 0; k < 2; ++k) {
      const double azimuth = k == 0 ? phi + beta : phi - beta;
      const Eigen::Vector2d t = reach_m * Eigen::Vector2d(std::cos(azimuth), std::sin(azimuth));
      const std::optional<std::pair<double, double>> band =
          segment_rows(K, R_CW, t, zc - band_half, zc + band_half, 0.05);
      if (band) {
        // The tag's own square: what a far target's short edge is judged by (SuspectRows).
        const std::optional<std::pair<double, double>> core =
            segment_rows(K, R_CW, t, zc - 0.5 * target_.tag_size, zc + 0.5 * target_.tag_size, 0.05);
        SuspectRows suspect{band->first - 1.0, band->second + 1.0};
        if (core) suspect.core_first = core->first, suspect.core_second = core->second;
        search[k].suspect_rows.push_back(suspect);
      }
      // A coat mirrors the ground where the view looks down on the side (a vertical
      // cylinder keeps the ray's slope): a textured ground's reflection is not the
      // background beside the rim the coat model assumes (CoatedRim), the sky's is.
      if (target_.rim_reflectance > 0 && geometry.z_bottom < 0) {
        const std::optional<std::pair<double, double>> below =
            segment_rows(K, R_CW, t, geometry.z_bottom, std::min(0.0, geometry.z_top), 0.05);
        if (below) search[k].suspect_rows.push_back({below->first, below->second});
      }
    }
  }
  // Rows where a detected tag reaches an edge's window: its texture breaks the flank.
  const int reach =
      options_.edges.search_half_width_px + options_.edges.transition_half_width_px + options_.edges.flank_px;
  for (EdgeSearch& s : search) s.rim.reflectance = target_.rim_reflectance;
  for (EdgeSearch& s : search)
    for (const TagDetection& t : m.tags) {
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

  EdgeLine lines[2];
  bool cut = false;
  std::vector<cv::Mat> planes;  // the colour image's channels, split when first needed
  // The shading-free plane's direction and the plane, found when first needed.
  bool shading_free_tried = false;
  std::optional<ShadingFreeDirection> shading_free;
  cv::Mat free_plane;
  auto edge_enough = [&](const EdgeLine& l) {
    return l.found && l.inliers >= options_.min_inlier_fraction * l.rows_expected();
  };
  for (int k = 0; k < 2; ++k) {
    const EdgeSearch& s = search[k];
    // A predicted edge outside the image over all its rows: cut by the border.
    const double ua = s.u0 + s.slope * (s.v_begin - s.v_ref), ub = s.u0 + s.slope * (s.v_end - s.v_ref);
    const double lo = options_.border_margin_px, hi = K.width - 1 - options_.border_margin_px;
    if ((ua < lo && ub < lo) || (ua > hi && ub > hi)) {
      cut = true;
      continue;
    }
    const EdgeOptions wide = first_pass_options(m.tracked, width_px);
    if (!drawn_covers(drawn, find_edge_footprint(camera_, s, wide), gray.size())) {
      m.needs_full_frame = true;
      return m;
    }
    EdgeOptions narrow = frame_edge_options();
    narrow.search_half_width_px = std::min(kRefineHalfWidthPx, options_.edges.search_half_width_px);
    // One edge on one image plane: a wide pass around the prediction, then (unless a
    // track predicted it to a few pixels) a narrow one around the line found.
    bool outside_drawn = false;
    auto two_passes = [&](const cv::Mat& plane) {
      EdgeLine first = find_edge(plane, camera_, s, wide);
      if (!first.found || m.tracked) return first;
      EdgeSearch refined = s;
      refined.u0 = first.u0;
      refined.slope = first.slope;
      refined.v_ref = first.v_ref;
      if (!drawn_covers(drawn, find_edge_footprint(camera_, refined, narrow), gray.size())) {
        outside_drawn = true;
        return first;
      }
      EdgeLine line = find_edge(plane, camera_, refined, narrow);
      line.touches_border = line.touches_border || first.touches_border;
      return line;
    };
    lines[k] = two_passes(gray);
    if (outside_drawn) {
      m.needs_full_frame = true;
      return m;
    }
    if (!colour) continue;
    // The shading-free plane (shading_free.hpp) where grey may have taken a shadow's end
    // on the side for the silhouette (the pixel beyond the line has the target's colour):
    // its line replaces grey's when it is whole.
    if (!shading_free_tried) {
      shading_free_tried = true;
      auto [target_px, background_px] = colour_samples(camera_, search, wide.search_half_width_px + 2);
      // With a region-of-interest readout, only the pixels drawn are samples.
      auto undrawn = [&](const cv::Point& p) {
        return !drawn.empty() &&
               std::none_of(drawn.begin(), drawn.end(), [&](const cv::Rect& r) { return r.contains(p); });
      };
      for (auto* px : {&target_px, &background_px})
        px->erase(std::remove_if(px->begin(), px->end(), undrawn), px->end());
      // Canny, the pixel-level baseline, reads 8-bit planes only.
      if (options_.edges.method != EdgeMethod::canny)
        shading_free = shading_free_direction(*colour, options_.edges.transfer, target_px, background_px,
                                              options_.edges.min_contrast);
    }
    // This edge's line on the shading-free plane, found once when first needed.
    std::optional<EdgeLine> free_line;
    auto shading_free_line = [&]() -> const EdgeLine& {
      if (free_line) return *free_line;
      if (free_plane.empty()) {
        std::vector<cv::Rect> regions;
        for (const EdgeSearch& e : search) {
          // The refined pass may reach past the wide one by its own half width.
          const cv::Rect r = find_edge_footprint(camera_, e, wide);
          regions.emplace_back(r.x - kRefineHalfWidthPx, r.y, r.width + 2 * kRefineHalfWidthPx, r.height);
        }
        free_plane = shading_free_plane(*colour, options_.edges.transfer, shading_free->weights, regions);
      }
      free_line = two_passes(free_plane);
      free_line->channel = kShadingFreeChannel;
      return *free_line;
    };
    if (shading_free && edge_enough(lines[k]) &&
        rows_target_coloured_outside(*colour, options_.edges.transfer, *shading_free, camera_, lines[k], s.side,
                                     options_.edges.min_contrast) >= std::max(3.0, 0.2 * lines[k].inliers)) {
      const EdgeLine& line = shading_free_line();
      if (edge_enough(line)) lines[k] = line;
    }
    // Where grey's line stops short of the edge's ends (the ground below the horizon as
    // dark as the side, a sky as bright: no grey contrast on those rows), the
    // shading-free plane may see the whole edge: its line is kept when it has more inliers.
    if (shading_free && edge_enough(lines[k]) && lines[k].channel != kShadingFreeChannel && !spans_edge(lines[k], s)) {
      const EdgeLine& line = shading_free_line();
      if (edge_enough(line) && line.inliers > lines[k].inliers) lines[k] = line;
    }
    // Where grey finds too little (a sky as bright as the target's side, a shadowed band
    // too narrow for a flank), the shading-free plane is taken if it finds enough: the
    // side reads flat in it, with no shading for the edge model to follow, where a single
    // colour channel keeps it. Else each colour channel is tried as well, the line with
    // most inliers kept.
    if (!edge_enough(lines[k]) && shading_free) {
      const EdgeLine& line = shading_free_line();
      if (edge_enough(line)) lines[k] = line;
    }
    if (!edge_enough(lines[k])) {
      std::vector<EdgeLine> candidates;
      if (shading_free) candidates.push_back(shading_free_line());
      if (planes.empty()) cv::split(*colour, planes);
      for (int c = 0; c < static_cast<int>(planes.size()); ++c) {
        candidates.push_back(two_passes(planes[static_cast<std::size_t>(c)]));
        candidates.back().channel = c;
      }
      for (const EdgeLine& line : candidates)
        if (line.found && (!lines[k].found || line.inliers > lines[k].inliers)) lines[k] = line;
    }
    // Where grey's step is small beside the colours' (a sky as bright as the side, of
    // another hue), the edge is measured where the step is largest: the shading-free plane
    // (no shading for the edge model to follow) or the strongest colour channel. A row's
    // error from the model's misfit and from quantisation goes as one over the step; the
    // other plane is taken where its step is at least twice grey's (grey averages the
    // channels' noise down by no more than that) and it sees as many rows, or nearly. Not
    // on a lossy frame (Frame::lossy), whose colour has half grey's resolution: on the
    // sample clip's H.264 frames the colour plane's lines moved both edges one way, phi's
    // RMS error 2.5e-4 -> 3.2e-4 rad on the 49 frames it took, beta's unchanged.
    if (colour && !lossy_ && options_.edges.method != EdgeMethod::canny && lines[k].found && lines[k].channel == -1) {
      const Eigen::Vector3d step = colour_step(*colour, options_.edges.transfer, camera_, lines[k], s.side);
      // The BGR weights of the grey conversion (BT.601, cv::COLOR_BGR2GRAY).
      const double grey_step = std::abs(step.dot(Eigen::Vector3d(0.114, 0.587, 0.299)));
      int best = -1;
      double best_step = 2.0 * std::max(grey_step, 0.5 * options_.edges.min_contrast);
      if (shading_free) {
        const double free_step = std::abs(shading_free->weights.dot(step));
        if (free_step >= best_step) best = kShadingFreeChannel, best_step = free_step;
      }
      for (int c = 0; c < 3; ++c)
        if (std::abs(step[c]) > best_step) best = c, best_step = std::abs(step[c]);
      if (best >= 0) {
        EdgeLine line;
        if (best == kShadingFreeChannel) {
          line = shading_free_line();
        } else {
          if (planes.empty()) cv::split(*colour, planes);
          line = two_passes(planes[static_cast<std::size_t>(best)]);
          line.channel = best;
        }
        if (edge_enough(line) && line.inliers >= 0.8 * lines[k].inliers) lines[k] = line;
      }
    }
  }
  m.left = lines[0];
  m.right = lines[1];
  if (cut) {
    m.status = MeasurementStatus::cut_by_border;
    return m;
  }
  for (const EdgeLine& l : lines) {
    if (!edge_enough(l)) {
      if (l.touches_border) m.status = MeasurementStatus::cut_by_border;
      // Followed without tags and no line at all where the edge should be: gone.
      else if (m.tracked && !l.found)
        m.status = MeasurementStatus::target_lost;
      else
        m.status = MeasurementStatus::too_occluded;
      return m;
    }
    const double u = l.u_at(0.5 * (l.v_min + l.v_max));
    if (u < options_.border_margin_px || u > K.width - 1 - options_.border_margin_px) {
      m.status = MeasurementStatus::cut_by_border;
      return m;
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
