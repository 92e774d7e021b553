#include "render_target.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace enclose::render {

namespace {

bool same_model(const perception::CameraModel& a, const perception::CameraModel& b) {
  const auto& ka = a.intrinsics;
  const auto& kb = b.intrinsics;
  const auto& da = a.distortion;
  const auto& db = b.distortion;
  return ka.width == kb.width && ka.height == kb.height && ka.fx == kb.fx && ka.fy == kb.fy && ka.cx == kb.cx &&
         ka.cy == kb.cy && da.k1 == db.k1 && da.k2 == db.k2 && da.p1 == db.p1 && da.p2 == db.p2 && da.k3 == db.k3;
}

}  // namespace

RenderTarget RenderTarget::for_camera(const Camera& camera) {
  RenderTarget rt;
  rt.K = camera.model.intrinsics;
  rt.near_m = camera.near_m;
  rt.far_m = camera.far_m;
  rt.distorted = camera.model.distortion.any();
  if (!rt.distorted) return rt;
  const perception::Intrinsics& K = camera.model.intrinsics;
  // The undistorted positions of the camera image's border (one sample per pixel) bound
  // the region the warp reads; plumb_bob within its valid range maps borders to borders.
  double u_min = 0, u_max = K.width - 1.0, v_min = 0, v_max = K.height - 1.0;
  auto visit = [&](double u, double v) {
    const Eigen::Vector2d xd((u - K.cx) / K.fx, (v - K.cy) / K.fy);
    const Eigen::Vector2d xu = camera.model.undistort(xd);
    if ((camera.model.distort(xu) - xd).norm() * K.fx > 1e-6 || !xu.allFinite())
      throw std::invalid_argument("camera.distortion: plumb_bob is not invertible at pixel (" + std::to_string(u) +
                                  ", " + std::to_string(v) + "): the coefficients fold the image");
    u_min = std::min(u_min, K.fx * xu.x() + K.cx);
    u_max = std::max(u_max, K.fx * xu.x() + K.cx);
    v_min = std::min(v_min, K.fy * xu.y() + K.cy);
    v_max = std::max(v_max, K.fy * xu.y() + K.cy);
  };
  for (int u = 0; u < K.width; ++u) visit(u, 0), visit(u, K.height - 1);
  for (int v = 0; v < K.height; ++v) visit(0, v), visit(K.width - 1, v);
  const int left = static_cast<int>(std::ceil(-u_min)) + 2, right = static_cast<int>(std::ceil(u_max - (K.width - 1))) + 2;
  const int top = static_cast<int>(std::ceil(-v_min)) + 2, bottom = static_cast<int>(std::ceil(v_max - (K.height - 1))) + 2;
  if (left + right > 2 * K.width || top + bottom > 2 * K.height)
    throw std::invalid_argument("camera.distortion: the undistorted view is over three times the image size; "
                                "the coefficients are implausible for this image");
  rt.offset_u = left;
  rt.offset_v = top;
  rt.K.width = K.width + left + right;
  rt.K.height = K.height + top + bottom;
  rt.K.cx = K.cx + left;
  rt.K.cy = K.cy + top;
  return rt;
}

Eigen::Matrix4d RenderTarget::clip_from_camera() const {
  Eigen::Matrix4d P = Eigen::Matrix4d::Zero();
  P(0, 0) = 2 * K.fx / K.width;
  P(0, 2) = 2 * (K.cx + 0.5) / K.width - 1;
  P(1, 1) = 2 * K.fy / K.height;
  P(1, 2) = 2 * (K.cy + 0.5) / K.height - 1;
  P(2, 2) = depth_a();
  P(2, 3) = depth_b();
  P(3, 2) = 1;
  return P;
}

bool RenderTarget::circle_bounds(const Eigen::Vector2d& center, double radius, double z,
                                 const Eigen::Isometry3d& T_CW, std::array<double, 4>& bounds) const {
  constexpr int kSides = 64;
  // The circumscribed polygon holds the circle, so its image holds the circle's.
  const double r = radius / std::cos(M_PI / kSides);
  bounds = {1e300, 1e300, -1e300, -1e300};
  for (int i = 0; i < kSides; ++i) {
    const double a = 2 * M_PI * i / kSides;
    const Eigen::Vector3d p = T_CW * Eigen::Vector3d(center.x() + r * std::cos(a), center.y() + r * std::sin(a), z);
    if (p.z() < near_m) return false;
    const double u = K.fx * p.x() / p.z() + K.cx + 0.5, v = K.fy * p.y() / p.z() + K.cy + 0.5;
    bounds = {std::min(bounds[0], u), std::min(bounds[1], v), std::max(bounds[2], u), std::max(bounds[3], v)};
  }
  return true;
}

std::array<double, 4> RenderTarget::proxy_rectangle(const Cylinder& c, const Eigen::Isometry3d& T_CW) const {
  std::array<double, 4> bottom, top;
  if (!circle_bounds(c.center_W, c.radius, 0.0, T_CW, bottom) || !circle_bounds(c.center_W, c.radius, c.height, T_CW, top))
    return {0, 0, static_cast<double>(K.width), static_cast<double>(K.height)};
  const double margin = 2.0;  // the anti-aliased fringe
  return {std::max(0.0, std::floor(std::min(bottom[0], top[0]) - margin)),
          std::max(0.0, std::floor(std::min(bottom[1], top[1]) - margin)),
          std::min<double>(K.width, std::ceil(std::max(bottom[2], top[2]) + margin)),
          std::min<double>(K.height, std::ceil(std::max(bottom[3], top[3]) + margin))};
}

std::vector<RowBand> row_bands(const RenderTarget& rt, const Cylinder& c, const Eigen::Isometry3d& T_CW,
                               const std::array<double, 4>& proxy) {
  const int y0 = static_cast<int>(proxy[1]), y1 = static_cast<int>(proxy[3]);
  // Row intervals [a, b) that need the rim or the tag variant.
  std::vector<std::array<int, 2>> rim_rows, tag_rows;
  auto rows_of = [&](double z, double margin, std::vector<std::array<int, 2>>& out) {
    std::array<double, 4> b;
    if (!rt.circle_bounds(c.center_W, c.radius, z, T_CW, b)) return false;
    out.push_back({static_cast<int>(std::floor(b[1] - margin)), static_cast<int>(std::ceil(b[3] + margin))});
    return true;
  };
  bool ok = rows_of(0.0, 2.0, rim_rows) && rows_of(c.height, 2.0, rim_rows);
  if (!c.tags.ids.empty()) {
    const double half = 0.5 * c.tags.size * kTagCells / kTagBlackCells;
    std::vector<std::array<int, 2>> edges;
    ok = ok && rows_of(c.tags.center_height - half, 1.0, edges) && rows_of(c.tags.center_height + half, 1.0, edges);
    if (ok) tag_rows.push_back({std::min(edges[0][0], edges[1][0]), std::max(edges[0][1], edges[1][1])});
  }
  if (!ok) return {{y0, y1, true, !c.tags.ids.empty()}};
  std::vector<int> cuts{y0, y1};
  for (const auto* list : {&rim_rows, &tag_rows})
    for (const auto& r : *list)
      for (int y : r)
        if (y > y0 && y < y1) cuts.push_back(y);
  std::sort(cuts.begin(), cuts.end());
  cuts.erase(std::unique(cuts.begin(), cuts.end()), cuts.end());
  auto meets = [](const std::vector<std::array<int, 2>>& list, int a, int b) {
    for (const auto& r : list)
      if (r[0] < b && r[1] > a) return true;
    return false;
  };
  std::vector<RowBand> bands;
  for (std::size_t i = 0; i + 1 < cuts.size(); ++i) {
    RowBand band{cuts[i], cuts[i + 1], meets(rim_rows, cuts[i], cuts[i + 1]), meets(tag_rows, cuts[i], cuts[i + 1])};
    if (!bands.empty() && bands.back().rims == band.rims && bands.back().tags == band.tags)
      bands.back().y1 = band.y1;  // merge neighbours that need the same variant
    else
      bands.push_back(band);
  }
  return bands;
}

DistortionWarp make_distortion_warp(const perception::CameraModel& model, const RenderTarget& rt,
                                    const std::vector<cv::Point2d>& offsets) {
  const perception::Intrinsics& K = model.intrinsics;
  DistortionWarp w;
  for (const cv::Point2d& o : offsets) {
    cv::Mat mx(K.height, K.width, CV_32FC1), my(K.height, K.width, CV_32FC1);
    for (int v = 0; v < K.height; ++v)
      for (int u = 0; u < K.width; ++u) {
        const Eigen::Vector2d xu =
            model.undistort(Eigen::Vector2d((u + o.x - K.cx) / K.fx, (v + o.y - K.cy) / K.fy));
        mx.at<float>(v, u) = static_cast<float>(rt.K.fx * xu.x() + rt.K.cx);
        my.at<float>(v, u) = static_cast<float>(rt.K.fy * xu.y() + rt.K.cy);
      }
    w.maps.push_back(mx);
    w.maps.push_back(my);
  }
  return w;
}

RenderTarget DistortionWarpCache::render_target(const Camera& camera) {
  if (!camera.model.distortion.any()) return RenderTarget::for_camera(camera);
  if (!have_target_ || !same_model(camera.model, target_model_)) {
    target_ = RenderTarget::for_camera(camera);
    target_model_ = camera.model;
    have_target_ = true;
  }
  RenderTarget rt = target_;
  rt.near_m = camera.near_m;
  rt.far_m = camera.far_m;
  return rt;
}

const DistortionWarp& DistortionWarpCache::get(const perception::CameraModel& model, const RenderTarget& rt) {
  if (warp_.maps.empty() || !same_model(model, model_) || rt.offset_u != offset_u_ || rt.offset_v != offset_v_) {
    warp_ = make_distortion_warp(model, rt);
    model_ = model;
    offset_u_ = rt.offset_u;
    offset_v_ = rt.offset_v;
  }
  return warp_;
}

}  // namespace enclose::render
