#pragma once
// The cached warp from the undistorted image the GL pipeline draws (render_target.hpp) to
// the distorted camera image: OpenCV maps, so it belongs to the renderer, not to the
// scene description.
#include <vector>
#include <opencv2/core.hpp>

#include "render_target.hpp"

namespace enclose::render {

/// For each camera pixel, where to sample the drawn image: x and y maps (CV_32FC1) for
/// each of 2 x 2 sub-pixel positions (+-1/4 px), in the order x0, y0, x1, y1, ...
struct DistortionWarp {
  std::vector<cv::Mat> maps;
};

/// The render target and warp of a distorted camera, built once and reused while the
/// camera model is unchanged (both take thousands of inverse-distortion solves).
class DistortionWarpCache {
 public:
  /// RenderTarget::for_camera(camera), from the cache when the model is the same.
  RenderTarget render_target(const Camera& camera);
  const DistortionWarp& get(const perception::CameraModel& model, const RenderTarget& rt);

 private:
  perception::CameraModel model_, target_model_;
  bool have_target_ = false;
  RenderTarget target_;
  int offset_u_ = -1, offset_v_ = -1;
  DistortionWarp warp_;
};

/// The warp itself: camera pixel position -> drawn-image pixel through the exact inverse
/// of plumb_bob (CameraModel::undistort). `offsets`: the sub-pixel positions sampled.
DistortionWarp make_distortion_warp(const perception::CameraModel& model, const RenderTarget& rt,
                                    const std::vector<cv::Point2d>& offsets = {
                                        {-0.25, -0.25}, {0.25, -0.25}, {-0.25, 0.25}, {0.25, 0.25}});

}  // namespace enclose::render
