#pragma once
/// @file
/// From one camera frame to the target's bearing phi and half subtended angle
/// beta (the controllers' inputs): AprilTag identification of the target, the
/// predicted silhouette, the two tangent edges, and the bearing geometry.
///
/// Bearing geometry: a fitted edge line l (undistorted pixels) back-projects to
/// the plane through the camera centre with normal K^T l. Rotated into the world
/// by the pan-tilt pose, the plane of a vertical tangent generator is vertical;
/// its horizontal direction has azimuth g_TL (left edge) or g_TR (right edge).
/// Then phi = (g_TL + g_TR) / 2 and beta = (g_TL - g_TR) / 2 (paper, Sec. II).

#include <cstddef>
#include <cstdint>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "enclose/perception/camera.hpp"
#include "enclose/perception/edges.hpp"
#include "enclose/perception/tags.hpp"

namespace enclose::perception {

/// What perception knows of the target: its shape and which tags it carries.
struct TargetSpec {
  double radius = 1.0;  ///< r0 [m]
  double height = 1.2;  ///< [m], standing on the ground
  std::set<int> tag_ids{0, 1, 2, 3, 4, 5};
  double tag_size = 0.3;           ///< black-square edge, as arc length on the side [m]
  double tag_center_height = 0.6;  ///< [m] above the ground
  /// Its side's finish: the fraction of the environment's radiance, beyond the body's, a
  /// clear coat mirrors at grazing incidence (CoatedRim, edges.hpp): 0 matte, 1 a smooth
  /// coat. The edges are then located in the profile a matte side would give.
  double rim_reflectance = 0.0;
  /// The coat's reflectance at normal incidence (CoatedRim::f0): with the Fresnel
  /// equations it fixes the rim's shape. 0.04: a dielectric of index 1.5.
  double coat_f0 = 0.04;
};
/// Throws std::invalid_argument "field = value: rule".
void validate(const TargetSpec& spec);
/// Whether `tags` hold one of the target's (TargetSpec::tag_ids).
bool reads_a_tag_of(const TargetSpec& target, const std::vector<TagDetection>& tags);

/// The camera's orientation when a frame was taken: optical axis azimuth in the
/// world (robot heading + pan, CCW from +x) and tilt (positive down). When it is
/// not known, bearings come out in the camera's own level frame (yaw 0).
struct CameraPose {
  double yaw = 0.0;  ///< heading + pan: what the bearings use
  double tilt = 0.0;
  bool known = false;
  /// The parts of yaw where the source knows them (telemetry, simulation).
  double pan = 0.0, heading = 0.0;
  /// The optical centre's height above the ground [m] where the source knows it (a robot's
  /// mount, a labelled image); < 0: unknown. With it, a target too far for its tags to be
  /// read is acquired from its silhouette alone (PerceptionOptions::acquire_from_silhouette).
  double height = -1.0;
  static CameraPose of(double heading, double pan, double tilt, double height = -1.0) {
    return {heading + pan, tilt, true, pan, heading, height};
  }
};

/// One image with its time and camera orientation (rendered, or recorded footage).
struct Frame {
  cv::Mat image;  ///< 8-bit grey or BGR
  double time = 0.0;
  CameraPose pose;
  /// Where the image holds pixels (region-of-interest readout); empty: everywhere.
  std::vector<cv::Rect> drawn;
  /// It was coded lossily (a video codec, JPEG): ringing beside strong edges, and colour
  /// stored at a lower resolution than brightness (4:2:0 nearly always), brought up by the
  /// decoder up to half a pixel off where it sites the samples. The edge refinements that
  /// rest on exact pixels then stand down (EdgeOptions::lossy; a colour plane only where
  /// grey finds no edge).
  bool lossy = false;
  /// The frame's place in its footage (0, 1, 2, ...), or -1 for one that stands alone
  /// (PerceptionOptions::acquisition_full_read_every, acquisition_first_look_every).
  std::int64_t index = -1;
  /// Acquiring, take at least the first look whatever the index (a replay perceiving a
  /// frame again after a coarse look missed a tag the next first look found).
  bool no_coarse_look = false;
};

/// Which tag search a frame got: acquiring footage takes the cheaper ones on most frames
/// (PerceptionOptions::acquisition_first_look_every, acquisition_full_read_every).
enum class TagLook : std::uint8_t {
  none,    ///< no tag search this frame (tracking between tag_interval reads)
  coarse,  ///< TagDetector::coarse_look: not complete
  first,   ///< TagDetector::first_look: every tag of 20 px or more that a full read finds
  full,    ///< TagDetector::detect
  fine,    ///< TagDetector::fine_look, after a full read that found no target tag
};

enum class MeasurementStatus : std::uint8_t {
  ok,
  no_target_tag,   ///< never acquired: no target tag readable and no track to follow
  target_lost,     ///< the track was followed but its edges were not found
  cut_by_border,   ///< a silhouette edge lies at or beyond the image border
  too_occluded,    ///< too few rows of an edge agree with a line
  too_small,       ///< the target covers too few pixels
  wrong_identity,  ///< tags of another object sit where the target was tracked
  // Lines found where the tags put the target that do not behave as its silhouette would
  // (TargetPerception's check stage): not reported as the target.
  width_mismatch,  ///< their separation does not fit the range the tags give
  not_vertical,    ///< a line is not vertical in the world, given the camera's tilt
  tags_outside,    ///< a target tag read this frame lies outside the lines
  edges_run_on,    ///< the lines go on past the target's top or bottom (a door, a curtain, a wall)
  // Acquiring from the outline (no target tag read): a pair of lines as wide as the target
  // where its height puts it, refused as a look-alike. The strongest refused pair's reason
  // is the view's status (with edges_run_on, not_vertical, width_mismatch, and
  // wrong_identity where another object's tag lies between the lines); no_target_tag
  // where no pair of lines was found at all.
  ends_missing,  ///< the lines do not run the target's whole height (a nearer, shorter object)
  rims_missing,  ///< the target's top and bottom rims do not show between the lines (texture)
};
/// How many MeasurementStatus values there are (tables indexed by status are this long).
inline constexpr std::size_t kMeasurementStatusCount = static_cast<std::size_t>(MeasurementStatus::rims_missing) + 1;
const char* to_string(MeasurementStatus status);

struct Measurement {
  double time = 0.0;
  bool valid = false;
  MeasurementStatus status = MeasurementStatus::no_target_tag;
  bool tracked = false;  ///< no target tag this frame: edges followed from the last frame
  /// Acquired from the silhouette alone (no target tag readable, no track): a cylinder of
  /// the target's radius and height standing on the ground, nothing else.
  bool from_silhouette = false;
  double phi = 0.0;   ///< bearing of the target centre [rad], world frame (or camera level frame)
  double beta = 0.0;  ///< half the subtended angle [rad]
  double sigma_phi = 0.0, sigma_beta = 0.0;  ///< 1-sigma, from the line fits
  double g_left = 0.0, g_right = 0.0;        ///< g_TL, g_TR azimuths [rad]
  double quality = 0.0;                      ///< in [0, 1]: inlier fraction x residual and contrast terms
  EdgeLine left, right;
  /// The model method's PSF both edges were read with (EdgeOptions::model_psf), which the
  /// track carries to the tracked frames that follow; -1 for the other methods, or where
  /// no edge lay inside the image and the drawn regions to choose one from.
  int model_psf = -1;
  std::vector<TagDetection> tags;    ///< every tag detected this frame (target's and others)
  bool tags_searched = false;        ///< the tag detector ran on this frame
  TagLook tag_look = TagLook::none;  ///< and how
  /// The frame's drawn regions miss pixels this measurement needs: nothing was
  /// measured, the perceiver is as it was before the call; process the whole image.
  bool needs_full_frame = false;
};

struct PerceptionOptions {
  EdgeOptions edges;
  TagDetectorOptions tags;
  /// While the track holds, the detector runs on the target's region every this
  /// many frames (1: every frame); without a track it runs on the full frame.
  int tag_interval = 10;
  /// While tracking, the target's region is read for tags at half resolution (libapriltag's
  /// quad_decimate 2, corners still refined on the full image) when its nearest tag is
  /// predicted at least this many pixels across: twice the smallest side decimation 2
  /// read in every view of this project's renders (14 px; 10 px at full resolution; with 2%
  /// noise and a 1 px defocus 20 px), about a third of the detector's time there. Other
  /// objects' smaller tags in the region may then be missed on that frame, their rows left
  /// to the line fit's outlier rejection as on frames without tags. 0: always at the
  /// detector's own resolution.
  double decimated_tags_min_side_px = 28.0;
  /// Acquiring (no track), the tag search of a frame of footage takes TagDetector::
  /// first_look (cheaper; every tag of 20 px or more that a full read finds, a dim small
  /// one not always) except on every this many frames (Frame::index a multiple of it),
  /// which are read in full, so such a tag is still found within this many frames (a
  /// second at 30 fps). Frames that stand alone (index -1), the image sets' and the
  /// simulations', are always read in full. 1: always.
  int acquisition_full_read_every = 30;
  /// Acquiring through footage, the frames between first looks (index not a multiple of
  /// this) take TagDetector::coarse_look, a quarter of the first look's cost, which misses
  /// narrow and small tags; one that reads a target tag takes the first look after all.
  /// replay_footage holds each frame whose coarse look read no target tag until the next
  /// first look: where that one reads one (or starts a track), the frames before it are
  /// perceived again with a first look. So where the next first look reads the target's
  /// tags, every frame is measured as a first look on every frame would measure it
  /// (ReplayThreads.CoarseLooksTheNextFirstLookOverturnsAreLookedAgain); a tag seen on
  /// fewer frames than this, and missed by the coarse look, is lost. Outside replay such a
  /// tag is found up to this many frames late. Frames the silhouette acquisition may read
  /// (acquire_from_silhouette, a camera height known) take no coarse look. 1: none.
  int acquisition_first_look_every = 3;
  /// Rows dropped at each end of a generator: the end row is part side, part cap or
  /// background. A far target has few rows (15 at 26 m) and needs the rest.
  double rim_margin_px = 1.5;
  double min_edge_rows = 5.0;        ///< a shorter visible edge: too small (EdgeOptions::min_points)
  double min_inlier_fraction = 0.3;  ///< of the searched rows: below, too occluded
  double border_margin_px = 2.0;     ///< an edge this close to the border is cut
  /// Without a track and without a readable target tag, look for the target's silhouette
  /// (needs the frame's CameraPose::height): a pair of vertical edges whose separation fits
  /// the known radius at a range where the known height, standing on the ground, fills
  /// exactly the rows they span. Tags confirm or refute the identity once readable.
  bool acquire_from_silhouette = true;
  /// ... only where the target's side spans at least this many rows (12: 30 m for the
  /// project's 90 degree 640 x 480 camera).
  double silhouette_min_rows = 12.0;
  /// Acquiring (no track) with the camera's height and tilt known, the tag detector reads
  /// only the rows where the target's tags can appear: its tag band, seen from this
  /// horizontal distance [m] out to the horizon, anywhere across the view. On a level
  /// camera below the tags that is the image above the horizon, so the ground's texture
  /// (most of the detector's work) is not read.
  double tag_search_min_distance = 0.5;
  /// Acquiring (no track), where a full read finds none of the target's tags, its search
  /// region is read again at TagDetector's fine_look_upsample (2x): tags of 0.9-2.5 px a
  /// cell across, too small for libapriltag at their own size, are read (see
  /// perception/README.md). Costs a few ms on such frames only; never while tracking.
  bool acquisition_fine_look = true;
  /// The check stage, where the tags placed the target: the range its measured width gives,
  /// r / sin(beta), may differ from the tags' by this fraction of it (a tag's pose places
  /// the axis to a few percent; see perception/README.md for what was measured).
  double max_width_range_mismatch = 0.15;
  /// ... and each line may lean from the world's vertical through its middle by this many
  /// pixels at its ends, or by this fraction of its length where that is more.
  double max_lean_px = 2.0;
  double max_lean_fraction = 0.015;
};
/// Throws std::invalid_argument "field = value: rule".
void validate(const PerceptionOptions& options);

/// The target's place relative to the camera, in the level frame (world axes,
/// origin at the optical centre): enough to predict its silhouette in any frame.
struct TargetGeometry {
  Eigen::Vector2d axis_xy = Eigen::Vector2d::Zero();  ///< axis position [m]
  double z_bottom = -0.35, z_top = 0.85;              ///< the side's ends [m]
};

/// The silhouette of a vertical cylinder seen from the origin, as two edge searches.
/// Each generator's rows stop `rim_margin_px` (or 2% of its length) short of its ends.
/// Returns false when the camera is inside the cylinder or it is behind the camera.
bool predict_silhouette(const CameraModel& camera, const Eigen::Matrix3d& R_WC, const TargetGeometry& geometry,
                        double radius, double rim_margin_px, EdgeSearch* left, EdgeSearch* right);

/// The azimuth of the vertical plane through the camera centre and an edge line.
double edge_azimuth(const CameraModel& camera, const Eigen::Matrix3d& R_WC, const EdgeLine& line);

/// The camera's rotation (optical frame to world) for a pose.
Eigen::Matrix3d camera_rotation(const CameraPose& pose);

/// What a TargetPerception carries from one frame to the next: all of its dynamic state,
/// so that a simulation can snapshot a camera loop and continue from the copy.
struct TrackState {
  std::optional<TargetGeometry> track;  ///< the target as last measured (none: acquiring)
  std::int64_t frames_since_tags = 0;
  int lost_frames = 0;
  Eigen::Vector2d track_velocity = Eigen::Vector2d::Zero();  ///< of the axis, level frame [m/s]
  double track_time = 0.0;                                   ///< when `track` was measured
  bool has_velocity = false;
  bool retry_full_frame = false;  ///< the last tracked frame failed: tags on the whole image next
  /// The model method's PSF (Measurement::model_psf) as last chosen, on a frame that read
  /// the target's tags or acquired it, or a tracked frame that found no target with the
  /// PSF it was given: the tracked frames between read with it, as the
  /// target's depth, and so its blur, changes little over tag_interval frames (a tracked
  /// frame then costs no PSF choice, most of the model method's time). -1: none yet.
  int model_psf = -1;
};

/// Field by field: a frame perceived from `a` gives what it gives from `b` (a replay that
/// perceives frames ahead checks this before it keeps their measurements).
bool operator==(const TrackState& a, const TrackState& b);
inline bool operator!=(const TrackState& a, const TrackState& b) { return !(a == b); }

/// Stateful: holds the track between frames (TrackState). One instance per camera.
class TargetPerception {
 public:
  TargetPerception(const CameraModel& camera, TargetSpec target, PerceptionOptions options = {});

  /// Measures one frame, going on from `track` and leaving it as the next frame needs it:
  /// the caller holds each camera's track (a simulation keeps them in its state). The
  /// stages: read the tags (read_tags), acquire from the outline where none places the
  /// target (acquire_from_outline), predict and locate the edges (locate_edges, measure),
  /// check them (check_silhouette), follow the track (update_track). Throws ImageError
  /// for an image that is not 8-bit grey or colour of the camera's size.
  Measurement process(const Frame& frame, TrackState& track);
  /// One camera whose track this perceiver keeps (reset() forgets it).
  Measurement process(const Frame& frame) { return process(frame, state_); }
  /// As process(), but the silhouette is predicted from `geometry` instead of tags
  /// or the track (the edge benchmark's `--seed truth`).
  Measurement process_with_prior(const Frame& frame, const TargetGeometry& geometry);

  /// The image rectangles the next process() of a frame taken at `time` with `pose`
  /// will read (clipped to the image), or an empty list when it may read anywhere
  /// (acquiring, or after a failed frame). An image right inside the rectangles gives
  /// the same measurement as the whole image, so a renderer may draw only them
  /// (region-of-interest readout; pass them as Frame::drawn). When the tags are due,
  /// where the edges will be is known only from the tags: if they land outside,
  /// process() says so (Measurement::needs_full_frame) instead of measuring.
  std::vector<cv::Rect> planned_reads(const TrackState& track, const CameraPose& pose, double time) const;
  /// The tag search a frame gets while acquiring (no track): a full read where it stands
  /// alone (index -1) or on every acquisition_full_read_every-th frame, else a first look on
  /// every acquisition_first_look_every-th (and where Frame::no_coarse_look or the
  /// silhouette acquisition may run: it needs every other object's tag), else a coarse look.
  TagLook acquisition_look(const Frame& frame) const;
  std::vector<cv::Rect> planned_reads(const CameraPose& pose, double time) const {
    return planned_reads(state_, pose, time);
  }

  void reset() { state_ = TrackState{}; }
  /// The track as it stands, and a track to go on from (a snapshot's).
  const TrackState& track_state() const { return state_; }
  bool tracking() const { return state_.track.has_value(); }
  const CameraModel& camera() const { return camera_; }
  const TargetSpec& target() const { return target_; }

 private:
  /// The frame as 8-bit grey, checked against the calibration's image size.
  cv::Mat checked_gray(const Frame& frame) const;
  /// `colour`: the frame's BGR image or null; an edge grey cannot find is tried on each
  /// of its channels. `drawn`: Frame::drawn; an edge search reaching outside it sets
  /// needs_full_frame. Each edge's line is chosen among those upright in the world
  /// (EdgeSearch::vertical_vanishing).
  /// `model_psf`: the model method's PSF to read with (the track's), or < 0 to choose one.
  Measurement measure(const cv::Mat& gray, const cv::Mat* colour, const Eigen::Matrix3d& R_WC,
                      const TargetGeometry& geometry, Measurement m, const std::vector<cv::Rect>& drawn = {},
                      int model_psf = -1);
  /// Whether an edge's predicted line lies outside the image over all its rows.
  bool predicted_outside(const EdgeSearch& s) const;
  /// measure()'s PSF for the model method, one for both edges (choose_shared_psf); -1 for
  /// the other methods.
  int shared_psf(const cv::Mat& gray, const std::vector<cv::Rect>& drawn, const EdgeSearch (&search)[2],
                 const EdgeOptions& wide) const;
  /// measure()'s last stage: the bearing and half-angle from its two lines, or why not.
  Measurement bearings_from_lines(const Eigen::Matrix3d& R_WC, Measurement m) const;
  /// The edge options measure() uses for the first pass of an edge.
  EdgeOptions first_pass_options(bool tracked, double width_px) const;
  /// options_.edges for the frame being measured (its EdgeOptions::lossy).
  EdgeOptions frame_edge_options() const;
  /// Options whose footprint holds both passes when the edge lies where predicted.
  EdgeOptions planned_edge_reach(bool tracked, double width_px) const;
  /// The target placed by its readable tags (area-weighted over them). `choice` 1 takes
  /// each tag's second physical pose where it has one (tag_origins); `has_alternative`
  /// says whether any has.
  std::optional<TargetGeometry> geometry_from_tags(const std::vector<TagDetection>& tags, const Eigen::Matrix3d& R_WC,
                                                   int choice = 0, bool* has_alternative = nullptr) const;
  /// The target found by its silhouette (acquire_from_silhouette), measured; invalid when
  /// no candidate passes every check (check_silhouette's among them).
  /// `tags_in`: where m.tags were searched (empty: the whole image); a candidate reaching
  /// outside it has its own region searched for other objects' tags.
  Measurement acquire_by_silhouette(const cv::Mat& gray, const cv::Mat* colour, const Eigen::Matrix3d& R_WC,
                                    double camera_height, Measurement m, cv::Rect tags_in = {});
  /// What tells an outline found without the tags' pose from texture that fits its width:
  /// its edges run the whole height the target has at the range its width gives (`g`'s
  /// ends; its axis is set to the measurement's place; else ends_missing) and no farther
  /// (edges_run_on), no other object's tag lies between them (wrong_identity), both stand
  /// upright (not_vertical), and its top and bottom rims show (rims_missing). ok, or why not.
  /// `horizon`: the frame's detail::horizon_line.
  MeasurementStatus outline_holds(const cv::Mat& gray, const cv::Mat* colour, const Eigen::Matrix3d& R_WC,
                                  const Eigen::Vector3d& horizon, TargetGeometry& g, Measurement& got,
                                  cv::Rect tags_in);
  /// The outline candidates (strongest first, up to 8 places) at the range `by_tags` gives,
  /// within max_width_range_mismatch, whose lines hold one of `tags`' target tags between
  /// them, their foot where the tags' centres put it.
  std::vector<TargetGeometry> outline_places_around_tags(const cv::Mat& gray, const Eigen::Matrix3d& R_WC,
                                                         const std::vector<TagDetection>& tags,
                                                         const TargetGeometry& by_tags) const;
  /// The check stage: whether lines measured where `placed` (from the tags) put the target
  /// behave as its silhouette would: the target's tags between them, their separation
  /// fitting the tags' range, both vertical in the world, neither going on past the
  /// target's top. MeasurementStatus::ok, or why not.
  /// Where the frame holds only `drawn` and the check would read past it, it sets
  /// `outside_drawn` instead (the frame is then measured on the whole image).
  MeasurementStatus check_silhouette(const cv::Mat& gray, const Eigen::Matrix3d& R_WC, const TargetGeometry& placed,
                                     const Measurement& m, const std::vector<cv::Rect>& drawn = {},
                                     bool* outside_drawn = nullptr) const;
  /// Whether the target's top and bottom rims, placed at `g`, show as steps along the
  /// middle of their front arcs, in grey or in any channel of a colour frame (the outline
  /// acquisition's test).
  bool rims_seen(const cv::Mat& gray, const cv::Mat* colour, const Eigen::Matrix3d& R_WC,
                 const TargetGeometry& g) const;
  /// Whether both lines stand vertical in the world, given the camera's tilt, to within
  /// max_lean_px or max_lean_fraction of their length.
  bool upright(const Measurement& m, const Eigen::Matrix3d& R_WC) const;
  /// Whether a line goes on past the end of its search (`top`: above it): the edge of
  /// something taller or longer than the target.
  bool runs_on_past_end(const cv::Mat& gray, const EdgeLine& line, const EdgeSearch& search, bool top,
                        const std::vector<cv::Rect>& drawn = {}, bool* outside_drawn = nullptr) const;
  /// A place the target's silhouette may be (acquire_by_silhouette): the range whose rows
  /// a pair of vertical edges fills and their separation fits, and its edge strength.
  struct SilhouetteCandidate {
    double score, rho, azimuth;
  };
  /// The candidates, strongest first, out to silhouette_max_range().
  std::vector<SilhouetteCandidate> silhouette_candidates(const cv::Mat& gray, const Eigen::Matrix3d& R_WC,
                                                         double camera_height) const;
  /// The farthest range the outline acquisition searches (and accepts) [m].
  double silhouette_max_range() const;
  /// Whether another object's tag lies between a candidate's lines or just past their ends
  /// (reading, where the tags were read only in `tags_in`, the candidate's region too, its
  /// other tags added to got.tags).
  bool others_tag_inside(const cv::Mat& gray, const EdgeSearch (&search)[2], cv::Rect tags_in, Measurement& got);
  cv::Rect predicted_region(const Eigen::Matrix3d& R_WC, const TargetGeometry& geometry) const;
  /// The image rows where the target's tags can be, whole width (tag_search_min_distance),
  /// for a camera `height` above the ground; empty when that is the whole image.
  cv::Rect tag_search_band(const Eigen::Matrix3d& R_WC, double height) const;
  /// The track moved on by its relative velocity to `time`.
  std::optional<TargetGeometry> predicted_track(const TrackState& track, double time) const;
  /// Whether the next frame searches tags on the whole image (no track, or the last
  /// tracked frame failed), and whether it searches them at all.
  static bool tags_on_whole_frame(const TrackState& t) { return !t.track || t.retry_full_frame; }
  /// The silhouette acquisition may run on this frame (acquire_from_outline): it is on, the
  /// camera's height is known and the whole image is drawn.
  bool silhouette_acquisition_possible(const Frame& frame) const {
    return options_.acquire_from_silhouette && frame.pose.known && frame.pose.height > 0 && frame.drawn.empty();
  }
  bool tags_due_next(const TrackState& t) const {
    return tags_on_whole_frame(t) || t.frames_since_tags + 1 >= options_.tag_interval;
  }

  /// One frame on its way through process()'s stages (defined in target.cpp).
  struct FrameWork;
  /// The stages of process(), in order.
  std::optional<Measurement> read_tags(FrameWork& w, TrackState& track, Measurement& m,
                                       std::optional<TargetGeometry>& geometry);
  bool look_alike_in_track(const FrameWork& w, const Measurement& m) const;
  Measurement acquire_from_outline(const FrameWork& w, TrackState& track, Measurement m);
  /// `geometry`: where the target was looked for; set to where it was found.
  Measurement locate_edges(const FrameWork& w, const Measurement& m, TargetGeometry& geometry);
  Measurement placed_by_tags(const FrameWork& w, const Measurement& m, TargetGeometry& geometry);
  /// Measured where `placed` puts the target and kept only if the check stage passes
  /// (check_silhouette); otherwise invalid with its reason, or needs_full_frame.
  Measurement measured_and_checked(const FrameWork& w, const Measurement& m, const TargetGeometry& placed);
  /// Where the tags' pose finds no silhouette: the outline candidates at the tags' range
  /// whose lines hold a target tag between them, each measured and checked; the first that
  /// passes, or nothing.
  std::optional<Measurement> silhouette_around_tags(const FrameWork& w, const Measurement& m, TargetGeometry& geometry);
  void update_track(TrackState& track, const Measurement& m, const TargetGeometry& geometry, double time) const;
  /// The frame needs the whole image after all: the track as it was, nothing measured.
  Measurement needs_full_frame(const FrameWork& w, TrackState& track) const;
  /// Whether every target tag read this frame lies between the measured lines.
  bool tags_between(const Measurement& found) const;

  CameraModel camera_;
  TargetSpec target_;
  PerceptionOptions options_;
  TagDetector detector_;
  TrackState state_;
  /// The frame being measured's Frame::lossy (set by process and process_with_prior for
  /// the measurements they make).
  bool lossy_ = false;
};

}  // namespace enclose::perception
