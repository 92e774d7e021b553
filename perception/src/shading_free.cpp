#include "enclose/perception/shading_free.hpp"

#include "median.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>

namespace enclose::perception {
namespace {

bool inside(const cv::Mat& image, cv::Point p) { return p.x >= 0 && p.y >= 0 && p.x < image.cols && p.y < image.rows; }

}  // namespace

std::optional<ShadingFreeDirection> shading_free_direction(const cv::Mat& bgr, Transfer transfer,
                                                           const std::vector<cv::Point>& target_px,
                                                           const std::vector<cv::Point>& background_px,
                                                           double min_contrast, double min_level) {
  CV_Assert(bgr.type() == CV_8UC3);
  std::vector<double> chroma[3];
  for (const cv::Point& p : target_px) {
    if (!inside(bgr, p)) continue;
    const Eigen::Vector3d c = linear_colour(bgr, transfer, p);
    if (c.sum() < min_level) continue;
    const Eigen::Vector3d unit = c.normalized();
    for (int k = 0; k < 3; ++k) chroma[k].push_back(unit[k]);
  }
  if (chroma[0].size() < 16) return std::nullopt;
  ShadingFreeDirection d;
  d.target_bgr =
      Eigen::Vector3d(upper_median(chroma[0]), upper_median(chroma[1]), upper_median(chroma[2])).normalized();

  // The backgrounds' components off the target's colour, and their principal axis.
  std::vector<Eigen::Vector3d> off;
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const cv::Point& p : background_px) {
    if (!inside(bgr, p)) continue;
    const Eigen::Vector3d b = linear_colour(bgr, transfer, p);
    off.push_back(b - b.dot(d.target_bgr) * d.target_bgr);
    scatter += off.back() * off.back().transpose();
  }
  if (off.empty()) return std::nullopt;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(scatter);
  d.weights = eigen.eigenvectors().col(2);  // eigenvalues ascend
  // Exactly orthogonal to the target's colour (the scatter's axes are, up to rounding).
  d.weights = (d.weights - d.weights.dot(d.target_bgr) * d.target_bgr).normalized();
  std::vector<double> reads;
  for (const Eigen::Vector3d& o : off) reads.push_back(d.weights.dot(o));
  if (upper_median(reads) < 0) {
    d.weights = -d.weights;
    for (double& r : reads) r = -r;
  }
  d.background = upper_median(reads);
  if (!(d.background >= min_contrast)) return std::nullopt;
  return d;
}

Eigen::Vector3d linear_colour(const cv::Mat& bgr, Transfer transfer, cv::Point p) {
  const float* value = linear_values(transfer);
  const cv::Vec3b& c = bgr.at<cv::Vec3b>(p);
  return {value[c[0]], value[c[1]], value[c[2]]};
}

double shading_free_value(const cv::Mat& bgr, Transfer transfer, const Eigen::Vector3d& weights, cv::Point p) {
  return weights.dot(linear_colour(bgr, transfer, p));
}

cv::Mat shading_free_plane(const cv::Mat& bgr, Transfer transfer, const Eigen::Vector3d& weights,
                           const std::vector<cv::Rect>& regions) {
  CV_Assert(bgr.type() == CV_8UC3);
  // Per channel, the table of w_k times each code's linear value: three lookups a pixel.
  const float* value = linear_values(transfer);
  float table[3][256];
  for (int k = 0; k < 3; ++k)
    for (int i = 0; i < 256; ++i) table[k][i] = static_cast<float>(weights[k] * value[i]);
  cv::Mat plane = cv::Mat::zeros(bgr.size(), CV_32FC1);
  for (const cv::Rect& region : regions) {
    const cv::Rect r = region & cv::Rect(0, 0, bgr.cols, bgr.rows);
    for (int y = r.y; y < r.y + r.height; ++y) {
      const cv::Vec3b* src = bgr.ptr<cv::Vec3b>(y);
      float* dst = plane.ptr<float>(y);
      for (int x = r.x; x < r.x + r.width; ++x)
        dst[x] = table[0][src[x][0]] + table[1][src[x][1]] + table[2][src[x][2]];
    }
  }
  return plane;
}

}  // namespace enclose::perception
