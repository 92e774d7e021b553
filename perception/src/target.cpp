#include "enclose/perception/target.hpp"
#include "enclose/perception/angles.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <optional>
#include <sstream>
#include <stdexcept>

#include <opencv2/calib3d.hpp>

#include "enclose/perception/image.hpp"
#include "target_internal.hpp"

namespace enclose::perception {

using namespace detail;

namespace {

/// Frames a track survives without a valid measurement before tags are needed again.
constexpr int kMaxLostFrames = 15;
/// The track's velocity extrapolates at most this far [s].
constexpr double kMaxPredictionS = 0.3;

std::string str(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

void require(bool ok, const std::string& field, double value, const std::string& rule) {
  if (!ok) throw std::invalid_argument(field + " = " + str(value) + ": " + rule);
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
    case MeasurementStatus::width_mismatch:
      return "width_mismatch";
    case MeasurementStatus::not_vertical:
      return "not_vertical";
    case MeasurementStatus::tags_outside:
      return "tags_outside";
    case MeasurementStatus::edges_run_on:
      return "edges_run_on";
    case MeasurementStatus::ends_missing:
      return "ends_missing";
    case MeasurementStatus::rims_missing:
      return "rims_missing";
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
  require(s.coat_f0 >= 0 && s.coat_f0 <= 0.99, "target.coat_f0", s.coat_f0, "must be in [0, 0.99]");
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
  require(o.acquisition_full_read_every >= 1, "acquisition_full_read_every", o.acquisition_full_read_every,
          "must be >= 1");
  require(o.acquisition_first_look_every >= 1, "acquisition_first_look_every", o.acquisition_first_look_every,
          "must be >= 1");
  require(o.rim_margin_px >= 0, "rim_margin_px", o.rim_margin_px, "must be >= 0");
  require(o.min_edge_rows >= 3, "min_edge_rows", o.min_edge_rows, "must be >= 3");
  require(o.min_inlier_fraction > 0 && o.min_inlier_fraction <= 1, "min_inlier_fraction", o.min_inlier_fraction,
          "must be in (0, 1]");
  require(o.border_margin_px >= 0, "border_margin_px", o.border_margin_px, "must be >= 0");
  require(o.tag_search_min_distance > 0 && std::isfinite(o.tag_search_min_distance), "tag_search_min_distance",
          o.tag_search_min_distance, "must be finite and > 0");
  require(o.silhouette_min_rows >= 5 && std::isfinite(o.silhouette_min_rows), "silhouette_min_rows",
          o.silhouette_min_rows, "must be finite and >= 5");
  require(o.max_width_range_mismatch > 0 && o.max_width_range_mismatch < 1, "max_width_range_mismatch",
          o.max_width_range_mismatch, "must be in (0, 1)");
  require(o.max_lean_px > 0 && std::isfinite(o.max_lean_px), "max_lean_px", o.max_lean_px, "must be finite and > 0");
  require(o.max_lean_fraction > 0 && o.max_lean_fraction < 1, "max_lean_fraction", o.max_lean_fraction,
          "must be in (0, 1)");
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
    out->vertical_vanishing = vertical_vanishing(K, R_WC);
    return true;  // an empty row span is the caller's "too small"
  };
  return make(phi + beta, EdgeSide::left, left) && make(phi - beta, EdgeSide::right, right);
}

double edge_azimuth(const CameraModel& camera, const Eigen::Matrix3d& R_WC, const EdgeLine& line) {
  // The plane through the camera centre and the image line has normal K^T l.
  const Eigen::Vector3d n_W = R_WC * (camera.intrinsics.matrix().transpose() * line.homogeneous());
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

bool operator==(const TrackState& a, const TrackState& b) {
  const bool same_track = a.track.has_value() == b.track.has_value() &&
                          (!a.track || (a.track->axis_xy == b.track->axis_xy &&
                                        a.track->z_bottom == b.track->z_bottom && a.track->z_top == b.track->z_top));
  return same_track && a.frames_since_tags == b.frames_since_tags && a.lost_frames == b.lost_frames &&
         a.track_velocity == b.track_velocity && a.track_time == b.track_time && a.has_velocity == b.has_velocity &&
         a.retry_full_frame == b.retry_full_frame && a.model_psf == b.model_psf;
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

/// The frame as process()'s stages share it.
struct TargetPerception::FrameWork {
  const Frame& frame;
  cv::Mat gray;           ///< checked_gray(frame)
  const cv::Mat* colour;  ///< the frame's BGR image, or null
  Eigen::Matrix3d R_WC;
  std::optional<TargetGeometry> predicted;  ///< the track moved on to the frame's time
  /// The track's tag counters before the frame (restored where it needs the whole image).
  std::int64_t frames_since_tags_before;
  bool retry_full_frame_before;
  bool tag_alternative = false;  ///< a tag's other upright IPPE pose places the target elsewhere
  cv::Rect tags_in;              ///< where the tags were searched when acquiring (empty: everywhere)
  int carried_psf = -1;          ///< the track's model PSF (TrackState::model_psf)
};

namespace {

/// The statuses of the check stage (TargetPerception::check_silhouette): the lines found
/// are not the target's silhouette.
bool refused_by_check(MeasurementStatus s) {
  return s == MeasurementStatus::width_mismatch || s == MeasurementStatus::not_vertical ||
         s == MeasurementStatus::tags_outside || s == MeasurementStatus::edges_run_on;
}

/// The frame's colour image, when it has one (8-bit BGR), for edges grey cannot see.
const cv::Mat* colour_of(const Frame& frame) { return frame.image.type() == CV_8UC3 ? &frame.image : nullptr; }

}  // namespace

Measurement TargetPerception::process(const Frame& frame, TrackState& track) {
  FrameWork w{frame,
              checked_gray(frame),
              colour_of(frame),
              camera_rotation(frame.pose),
              predicted_track(track, frame.time),
              track.frames_since_tags,
              track.retry_full_frame,
              false,
              {},
              track.model_psf};
  lossy_ = frame.lossy;
  Measurement m;
  m.time = frame.time;
  std::optional<TargetGeometry> geometry;
  if (std::optional<Measurement> done = read_tags(w, track, m, geometry)) return *done;
  if (!geometry) {
    if (!track.track) return acquire_from_outline(w, track, m);
    geometry = *w.predicted;
    m.tracked = true;
  }
  m = locate_edges(w, m, *geometry);
  if (m.needs_full_frame) return needs_full_frame(w, track);
  update_track(track, m, *geometry, frame.time);
  return m;
}

Measurement TargetPerception::needs_full_frame(const FrameWork& w, TrackState& track) const {
  // What a frame that turns out to need the whole image must leave as it found it.
  track.frames_since_tags = w.frames_since_tags_before;
  track.retry_full_frame = w.retry_full_frame_before;
  Measurement none;
  none.time = w.frame.time;
  none.needs_full_frame = true;
  return none;
}

bool reads_a_tag_of(const TargetSpec& target, const std::vector<TagDetection>& tags) {
  return std::any_of(tags.begin(), tags.end(), [&](const TagDetection& t) { return target.tag_ids.count(t.id) > 0; });
}

TagLook TargetPerception::acquisition_look(const Frame& frame) const {
  const std::int64_t full = options_.acquisition_full_read_every, first = options_.acquisition_first_look_every;
  if (frame.index < 0 || full <= 1 || frame.index % full == 0) return TagLook::full;
  if (frame.no_coarse_look || first <= 1 || frame.index % first == 0) return TagLook::first;
  // The silhouette acquisition, where the frame allows it, tells the target from other
  // objects by their tags: it needs every tag a first look reads.
  if (silhouette_acquisition_possible(frame)) return TagLook::first;
  return TagLook::coarse;
}

std::optional<Measurement> TargetPerception::read_tags(FrameWork& w, TrackState& track, Measurement& m,
                                                       std::optional<TargetGeometry>& geometry) {
  // Tags: on the full frame to acquire (or after a failed tracked frame), on the
  // target's region now and then to confirm.
  const Intrinsics& K = camera_.intrinsics;
  const bool run_tags = tags_due_next(track);
  track.frames_since_tags = run_tags ? 0 : track.frames_since_tags + 1;
  if (!run_tags) return std::nullopt;
  cv::Rect roi = tags_on_whole_frame(track) ? cv::Rect() : predicted_region(w.R_WC, *w.predicted);
  if (!track.track && w.frame.pose.known && w.frame.pose.height > 0) {
    roi = tag_search_band(w.R_WC, w.frame.pose.height);
    w.tags_in = roi;
  }
  if (!drawn_covers(w.frame.drawn, roi.area() > 0 ? roi : cv::Rect(0, 0, K.width, K.height), w.gray.size()))
    return needs_full_frame(w, track);
  track.retry_full_frame = false;
  // Following the target, its tags' size is known: large ones are read at half
  // resolution.
  float decimate = 0.0f;
  if (roi.area() > 0 && w.tags_in.area() == 0 && options_.decimated_tags_min_side_px > 0 &&
      options_.tags.quad_decimate < 2.0f) {
    const double nearest = w.predicted->axis_xy.norm() - target_.radius;
    if (nearest > 0 && K.fy * target_.tag_size / nearest >= options_.decimated_tags_min_side_px) decimate = 2.0f;
  }
  m.tag_look = track.track ? TagLook::full : acquisition_look(w.frame);
  switch (m.tag_look) {
    case TagLook::coarse: {
      m.tags = detector_.coarse_look(w.gray, roi);
      // Found on the decimated image, a tag's corners are less certain: where one is the
      // target's the frame takes the first look after all, and measures as it would.
      if (reads_a_tag_of(target_, m.tags)) {
        m.tag_look = TagLook::first;
        m.tags = detector_.first_look(w.gray, roi);
      }
      break;
    }
    case TagLook::first:
      m.tags = detector_.first_look(w.gray, roi);
      break;
    default:
      m.tags = detector_.detect(w.gray, roi, decimate);
      if (!track.track && options_.acquisition_fine_look && !reads_a_tag_of(target_, m.tags)) {
        std::vector<TagDetection> fine = detector_.fine_look(w.gray, roi);
        if (reads_a_tag_of(target_, fine)) {
          m.tags = std::move(fine);
          m.tag_look = TagLook::fine;
        }
      }
  }
  m.tags_searched = true;
  geometry = geometry_from_tags(m.tags, w.R_WC, 0, &w.tag_alternative);
  if (geometry && w.tags_in.area() > 0) {
    // Other objects carry their tags at their own heights, outside the target's band:
    // where one stands in front of an edge its tag's rows are left out of the edge
    // search, so the target's region is read for them too.
    const cv::Rect region = predicted_region(w.R_WC, *geometry) & cv::Rect(0, 0, K.width, K.height);
    if ((region & w.tags_in) != region && drawn_covers(w.frame.drawn, region, w.gray.size()))
      for (const TagDetection& t : detector_.detect(w.gray, region)) {
        // One straddling the band's border was not found in it: only those read twice are
        // dropped.
        const bool seen = std::any_of(m.tags.begin(), m.tags.end(), [&](const TagDetection& u) {
          return u.id == t.id && (u.center_px - t.center_px).norm() < 2.0;
        });
        if (!seen) m.tags.push_back(t);
      }
  }
  if (!geometry && track.track && look_alike_in_track(w, m)) {
    track.track.reset();
    track.model_psf = -1;
    m.status = MeasurementStatus::wrong_identity;
    return m;
  }
  return std::nullopt;
}

bool TargetPerception::look_alike_in_track(const FrameWork& w, const Measurement& m) const {
  // Another object's tag in the middle of the tracked silhouette at the target's range:
  // the track has slid onto a look-alike robot.
  EdgeSearch l, r;
  if (!predict_silhouette(camera_, w.R_WC, *w.predicted, target_.radius, 0.0, &l, &r)) return false;
  const double rho = w.predicted->axis_xy.norm();
  const double expected_tag_px = camera_.intrinsics.fy * target_.tag_size / rho;
  for (const TagDetection& t : m.tags) {
    const double u = t.center_px.x(), v = t.center_px.y();
    const double ul = l.u0 + l.slope * (v - l.v_ref), ur = r.u0 + r.slope * (v - r.v_ref);
    const double tag_px = (t.corners_px[3] - t.corners_px[0]).norm();
    if (u > ul + 0.2 * (ur - ul) && u < ur - 0.2 * (ur - ul) && tag_px > 0.7 * expected_tag_px) return true;
  }
  return false;
}

Measurement TargetPerception::acquire_from_outline(const FrameWork& w, TrackState& track, Measurement m) {
  const CameraPose& pose = w.frame.pose;
  if (silhouette_acquisition_possible(w.frame)) {
    Measurement s = acquire_by_silhouette(w.gray, w.colour, w.R_WC, pose.height, m, w.tags_in);
    if (s.valid) {
      // Followed from here as if the tags had placed it; they confirm it once readable.
      TargetGeometry found;
      found.axis_xy = target_.radius / std::sin(s.beta) * Eigen::Vector2d(std::cos(s.phi), std::sin(s.phi));
      found.z_bottom = -pose.height;
      found.z_top = found.z_bottom + target_.height;
      track.track = found;
      track.track_time = w.frame.time;
      track.has_velocity = false;
      track.lost_frames = 0;
      return s;
    }
    // Why the strongest look-alike was refused, or no_target_tag where none was seen.
    m.status = s.status;
    return m;
  }
  m.status = MeasurementStatus::no_target_tag;
  return m;
}

Measurement TargetPerception::locate_edges(const FrameWork& w, const Measurement& m, TargetGeometry& geometry) {
  // Following the target, a frame whose tags confirm it is measured where the track
  // predicts, as a tracked frame is: the last frame's edges predict to a pixel, where a
  // small tag's pose may not (seen nearly face-on it fixes its turn about the vertical
  // poorly: at 10 m an 11 px tag put the axis, a metre behind it, 0.3 m to the side, 9 px,
  // past the first pass's 8). Measured from the tags' pose, one tag frame of the Gazebo
  // vision run (t = 121.67 s, quality 0.30) was followed by 359 invalid frames of three
  // robots to the run's end. The tags' own pose places the target only where the track's
  // lines fail or do not hold the target's tags.
  if (!m.tracked && w.predicted) {
    Measurement as_tracked = m;
    as_tracked.tracked = true;  // the track's single narrow pass
    Measurement first = measure(w.gray, w.colour, w.R_WC, *w.predicted, as_tracked, w.frame.drawn);
    if (first.needs_full_frame) return first;
    first.tracked = false;
    // Its height too is the track's: with the tags' own height, refreshed on each tag
    // frame, 873 of 900 frames circling the target at 8-10.5 m were measured, with the
    // track's 887.
    if (first.valid && tags_between(first)) {
      geometry = *w.predicted;
      return first;
    }
  }
  // Followed without tags: the track is the identity, as the tags confirm every
  // tag_interval frames (a look-alike's tag in its silhouette drops it: wrong_identity).
  // The edge model reads with the track's PSF; where that finds no target (the focus or
  // the motion blur changed since it was chosen) the frame chooses its own.
  if (m.tracked) {
    Measurement got = measure(w.gray, w.colour, w.R_WC, geometry, m, w.frame.drawn, w.carried_psf);
    if (!got.valid && !got.needs_full_frame && w.carried_psf >= 0)
      got = measure(w.gray, w.colour, w.R_WC, geometry, m, w.frame.drawn);
    return got;
  }
  return placed_by_tags(w, m, geometry);
}

Measurement TargetPerception::measured_and_checked(const FrameWork& w, const Measurement& m,
                                                   const TargetGeometry& placed) {
  Measurement got = measure(w.gray, w.colour, w.R_WC, placed, m, w.frame.drawn);
  if (got.valid) {
    bool outside_drawn = false;
    const MeasurementStatus why = check_silhouette(w.gray, w.R_WC, placed, got, w.frame.drawn, &outside_drawn);
    if (outside_drawn) {
      got.valid = false;
      got.needs_full_frame = true;
    } else if (why != MeasurementStatus::ok) {
      got.valid = false;
      got.status = why;
    }
  }
  return got;
}

Measurement TargetPerception::placed_by_tags(const FrameWork& w, const Measurement& m, TargetGeometry& geometry) {
  // A measurement where the tags placed the target, kept only if it passes the check stage.
  Measurement first = measured_and_checked(w, m, geometry);
  if (first.needs_full_frame || first.valid) return first;
  if (w.tag_alternative) {
    // The tags' other pose: kept if the silhouette is where it says.
    const std::optional<TargetGeometry> other = geometry_from_tags(m.tags, w.R_WC, 1);
    Measurement second = measured_and_checked(w, m, *other);
    if (second.needs_full_frame || second.valid) {
      if (second.valid) geometry = *other;
      return second;
    }
  }
  // Several tags that disagree: their area-weighted mean places the target between them,
  // where neither may (on two of the conditions set's shadow views, two tags' mean put both
  // edges outside their searches). Each tag on its own, with each of its upright poses, is
  // tried in turn, the lines kept where they pass the check (every target tag between them).
  std::vector<const TagDetection*> own;
  for (const TagDetection& t : m.tags)
    if (target_.tag_ids.count(t.id)) own.push_back(&t);
  for (std::size_t k = 0; own.size() > 1 && k < own.size(); ++k)
    for (int choice = 0; choice < 2; ++choice) {
      bool alternative = false;
      const std::optional<TargetGeometry> single = geometry_from_tags({*own[k]}, w.R_WC, choice, &alternative);
      if (!single || (choice == 1 && !alternative)) continue;
      Measurement alone = measured_and_checked(w, m, *single);
      if (alone.needs_full_frame) return alone;
      if (alone.valid) {
        geometry = *single;
        return alone;
      }
    }
  if (std::optional<Measurement> around = silhouette_around_tags(w, m, geometry)) return *around;
  return first;
}

std::optional<Measurement> TargetPerception::silhouette_around_tags(const FrameWork& w, const Measurement& m,
                                                                    TargetGeometry& geometry) {
  // A small tag seen nearly face-on fixes its range (its height in the image) and its
  // bearing well and its turn about the vertical poorly, and the axis lies a radius behind
  // it along that turn: at 6 m an 18 px tag's pose put the silhouette outside the first
  // pass. The outline acquisition's candidates at the tags' range, with a target tag
  // between their lines, are measured instead: the tag gives identity and range, the
  // silhouette the place. Not placed by the tag's pose, a pair must show what the outline
  // acquisition asks as well as pass the check stage (a wall's marker between two
  // vertical edges of a real photograph passes the check stage alone).
  if (!w.frame.drawn.empty()) return std::nullopt;
  const Eigen::Vector3d horizon = horizon_line(camera_.intrinsics, w.R_WC);
  for (const TargetGeometry& placed : outline_places_around_tags(w.gray, w.R_WC, m.tags, geometry)) {
    Measurement got = measured_and_checked(w, m, placed);
    if (!got.valid) continue;
    TargetGeometry at = placed;
    if (outline_holds(w.gray, w.colour, w.R_WC, horizon, at, got, w.tags_in) != MeasurementStatus::ok) continue;
    geometry = placed;
    return got;
  }
  return std::nullopt;
}

bool TargetPerception::tags_between(const Measurement& found) const {
  // The lines are in undistorted pixels, the tags' centres as detected.
  for (const TagDetection& t : found.tags) {
    if (!target_.tag_ids.count(t.id)) continue;
    const Eigen::Vector2d c = camera_.undistorted_pixel(t.center_px);
    if (c.x() <= found.left.u_at(c.y()) || c.x() >= found.right.u_at(c.y())) return false;
  }
  return true;
}

void TargetPerception::update_track(TrackState& track, const Measurement& m, const TargetGeometry& geometry,
                                    double time) const {
  if (m.valid) {
    TargetGeometry next = geometry;
    const double rho = target_.radius / std::sin(m.beta);
    next.axis_xy = rho * Eigen::Vector2d(std::cos(m.phi), std::sin(m.phi));
    // Relative velocity from consecutive measurements, lightly smoothed.
    const double dt = time - track.track_time;
    if (track.track && track.lost_frames == 0 && dt > 0 && dt <= kMaxPredictionS) {
      const Eigen::Vector2d velocity = (next.axis_xy - track.track->axis_xy) / dt;
      track.track_velocity = track.has_velocity ? 0.5 * (track.track_velocity + velocity) : velocity;
      track.has_velocity = true;
    } else {
      track.has_velocity = false;
    }
    track.track = next;
    track.track_time = time;
    track.lost_frames = 0;
    track.model_psf = m.model_psf;
  } else if (track.track && ++track.lost_frames > kMaxLostFrames) {
    track.track.reset();
    track.has_velocity = false;
    track.model_psf = -1;
  } else if (!track.track && !m.tracked && !refused_by_check(m.status)) {
    // Acquired from tags but not measured: follow the tag-based geometry next time (not
    // where the lines there failed the check stage: that is not the target).
    track.track = geometry;
    track.track_time = time;
    track.has_velocity = false;
    track.lost_frames = 0;
    track.model_psf = -1;
  }
  // A tracked frame that failed: look for the tags on the whole next frame.
  if (!m.valid && m.tracked) track.retry_full_frame = true;
}

std::optional<TargetGeometry> TargetPerception::predicted_track(const TrackState& track, double time) const {
  // A robot driving at 2 m/s past a target 2.5 m away shifts its edges by several
  // pixels a frame.
  std::optional<TargetGeometry> predicted = track.track;
  if (predicted && track.has_velocity && time > track.track_time && time - track.track_time <= kMaxPredictionS)
    predicted->axis_xy += track.track_velocity * (time - track.track_time);
  return predicted;
}

std::vector<cv::Rect> TargetPerception::planned_reads(const TrackState& track, const CameraPose& pose,
                                                      double time) const {
  // The same decisions as process(): without a track, or after a failed frame, the tags
  // are searched on the whole image.
  if (tags_on_whole_frame(track)) return {};
  const Eigen::Matrix3d R_WC = camera_rotation(pose);
  const TargetGeometry predicted = *predicted_track(track, time);
  EdgeSearch search[2];
  if (!predict_silhouette(camera_, R_WC, predicted, target_.radius, options_.rim_margin_px, &search[0], &search[1]))
    return {};
  const cv::Rect image(0, 0, camera_.intrinsics.width, camera_.intrinsics.height);
  std::vector<cv::Rect> reads;
  const bool tags_due = tags_due_next(track);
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
  // The check stage's lean (upright) bounds the line fit's candidates too, so the fit
  // chooses among the lines the check would accept.
  o.max_lean_px = options_.max_lean_px;
  o.max_lean_fraction = options_.max_lean_fraction;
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

namespace detail {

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
bool drawn_covers(const std::vector<cv::Rect>& drawn, cv::Rect r, const cv::Size& image) {
  if (drawn.empty()) return true;
  r &= cv::Rect(cv::Point(0, 0), image);
  if (r.area() <= 0) return true;
  for (const cv::Rect& d : drawn)
    if ((r & d) == r) return true;
  return false;
}

}  // namespace detail

}  // namespace enclose::perception
