#include "distortion_warp.hpp"

namespace enclose::render {

namespace {

bool same_model(const perception::CameraModel& a, const perception::CameraModel& b) {
  const auto& ka = a.intrinsics;
  const auto& kb = b.intrinsics;
  return ka.width == kb.width && ka.height == kb.height && ka.fx == kb.fx && ka.fy == kb.fy && ka.cx == kb.cx &&
         ka.cy == kb.cy && a.distortion == b.distortion;
}

}  // namespace

DistortionWarp make_distortion_warp(const perception::CameraModel& model, const RenderTarget& rt,
                                    const std::vector<cv::Point2d>& offsets) {
  const perception::Intrinsics& K = model.intrinsics;
  DistortionWarp w;
  for (const cv::Point2d& o : offsets) {
    cv::Mat mx(K.height, K.width, CV_32FC1), my(K.height, K.width, CV_32FC1);
    for (int v = 0; v < K.height; ++v)
      for (int u = 0; u < K.width; ++u) {
        const Eigen::Vector2d xu = model.undistort(Eigen::Vector2d((u + o.x - K.cx) / K.fx, (v + o.y - K.cy) / K.fy));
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
