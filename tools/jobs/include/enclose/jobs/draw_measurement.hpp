#pragma once
// Draws what perception found on a camera image: the tags' quads and the two fitted
// edge lines (green when the measurement is valid, red when not). Shared by the vision
// run's video and the replay's annotated video.
#include <opencv2/imgproc.hpp>

#include "enclose/perception/target.hpp"

namespace enclose::jobs {

/// `scale`: the image is the camera's scaled by this much (a video tile drawn at its
/// display size); pixel centres map as (u + 1/2) scale - 1/2.
inline void draw_measurement(cv::Mat& bgr, const perception::Measurement& m, double scale = 1.0) {
  auto at = [scale](double u, double v) { return cv::Point2d((u + 0.5) * scale - 0.5, (v + 0.5) * scale - 0.5); };
  const int width = scale < 0.75 ? 1 : 2;
  for (const perception::TagDetection& t : m.tags)
    for (int k = 0; k < 4; ++k)
      cv::line(bgr, at(t.corners_px[k].x(), t.corners_px[k].y()),
               at(t.corners_px[(k + 1) % 4].x(), t.corners_px[(k + 1) % 4].y()), cv::Scalar(0, 200, 255), width,
               cv::LINE_AA);
  // The lines are in undistorted pixels: close enough to draw on the image itself.
  for (const perception::EdgeLine* l : {&m.left, &m.right})
    if (l->found)
      cv::line(bgr, at(l->u_at(l->v_min), l->v_min), at(l->u_at(l->v_max), l->v_max),
               m.valid ? cv::Scalar(0, 255, 0) : cv::Scalar(0, 0, 255), width, cv::LINE_AA);
}

}  // namespace enclose::jobs
