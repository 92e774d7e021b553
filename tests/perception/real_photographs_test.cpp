// Real photographs with no cylinder in them (Debian's opencv-doc examples: a building, a
// room, a board, fruit, faces, aerial views, chessboards ...) give no bearing: alone, and
// with the target's tags pasted onto them as markers on a wall or a board are, where the
// photograph's own vertical edges (doors, window frames, curtains, furniture) sit beside
// the tags. tools/setup.sh installs opencv-doc; the test fails without it.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "enclose/perception/target.hpp"
#include "opencv_doc_photographs.hpp"

namespace fs = std::filesystem;
using namespace enclose::perception;

namespace {

using enclose::testing::kOpencvDocData;

/// The photographs: colour or grey JPEGs and PNGs of at least 256 x 256.
std::vector<fs::path> photographs() {
  std::vector<fs::path> out;
  for (const fs::path& file : enclose::testing::opencv_doc_photo_files()) {
    const cv::Mat m = cv::imread(file.string(), cv::IMREAD_COLOR);
    if (m.empty() || m.cols < 256 || m.rows < 256) continue;
    out.push_back(file);
  }
  return out;
}

/// The photograph scaled to cover 640 x 480 and cropped to it: the project's camera.
cv::Mat as_frame(const fs::path& file) {
  const cv::Mat m = cv::imread(file.string(), cv::IMREAD_COLOR);
  const double s = std::max(640.0 / m.cols, 480.0 / m.rows);
  cv::Mat scaled;
  cv::resize(m, scaled, cv::Size(), s, s, s > 1 ? cv::INTER_CUBIC : cv::INTER_AREA);
  return scaled(cv::Rect((scaled.cols - 640) / 2, (scaled.rows - 480) / 2, 640, 480)).clone();
}

/// Pastes tag36h11 `id` (with its white border), `cell_px` pixels a cell, at `corner`.
void paste_tag(cv::Mat& bgr, int id, int cell_px, cv::Point corner) {
  apriltag_family_t* family = tag36h11_create();
  image_u8_t* tag = apriltag_to_image(family, id);
  for (int y = 0; y < tag->height * cell_px; ++y)
    for (int x = 0; x < tag->width * cell_px; ++x) {
      const int u = corner.x + x, v = corner.y + y;
      if (u < 0 || v < 0 || u >= bgr.cols || v >= bgr.rows) continue;
      const uint8_t c = tag->buf[(y / cell_px) * tag->stride + x / cell_px] > 127 ? 235 : 15;
      bgr.at<cv::Vec3b>(v, u) = cv::Vec3b(c, c, c);
    }
  image_u8_destroy(tag);
  tag36h11_destroy(family);
}

CameraModel camera() {
  CameraModel c;
  c.intrinsics = Intrinsics::from_horizontal_fov(640, 480, M_PI / 2);
  return c;
}

/// One frame through a fresh perceiver; the camera's height known (so the silhouette
/// acquisition looks too) or not.
Measurement perceive(const cv::Mat& image, double height) {
  TargetPerception p(camera(), TargetSpec{});
  Frame f;
  f.image = image;
  f.pose = CameraPose::of(0.0, 0.0, 0.0, height);
  return p.process(f);
}

TEST(RealPhotographs, NoTargetTagNoBearing) {
  const std::vector<fs::path> photos = photographs();
  ASSERT_GE(photos.size(), 40u) << kOpencvDocData << ": install Debian's opencv-doc (tools/setup.sh does)";
  for (const fs::path& file : photos) {
    const cv::Mat frame = as_frame(file);
    // A robot's camera at 0.35 m and at 1.2 m: the silhouette search reads other rows.
    for (double height : {0.35, 1.2}) {
      const Measurement m = perceive(frame, height);
      EXPECT_FALSE(m.valid) << file.filename() << " at height " << height << ": phi " << m.phi << " beta " << m.beta
                            << (m.from_silhouette ? " (from the silhouette)" : "");
    }
  }
}

TEST(RealPhotographs, TheTargetsTagsOnAWallGiveNoBearing) {
  const std::vector<fs::path> photos = photographs();
  ASSERT_GE(photos.size(), 40u) << kOpencvDocData << ": install Debian's opencv-doc (tools/setup.sh does)";
  std::mt19937 rng(11);
  int refused_by_check = 0, views = 0, read = 0;
  std::map<std::string, int> statuses;
  for (const fs::path& file : photos) {
    for (int trial = 0; trial < 2; ++trial) {
      cv::Mat frame = as_frame(file);
      // One or two of the target's tags, 30-80 px, side by side as a pair of wall markers.
      const int cell = std::uniform_int_distribution<int>(3, 8)(rng);
      const int size = 10 * cell;
      // In the rows where the target's tags can be seen from 0.35 m (the tag band the
      // acquisition reads when it knows the camera's height), above the horizon.
      const cv::Point at(std::uniform_int_distribution<int>(20, 620 - 2 * size - 40)(rng),
                         std::uniform_int_distribution<int>(60, 230 - size)(rng));
      paste_tag(frame, trial % 6, cell, at);
      if (trial != 0) paste_tag(frame, (trial + 1) % 6, cell, at + cv::Point(size + 40, 0));
      // One tag seen from a known height (the outline acquisition looks as well), a pair
      // with the height unknown (as on a phone's photograph).
      {
        const double height = trial == 0 ? 0.35 : -1.0;
        const Measurement m = perceive(frame, height);
        ++views;
        EXPECT_FALSE(m.valid) << file.filename() << " trial " << trial << " height " << height << ": status "
                              << to_string(m.status) << " phi " << m.phi << " beta " << m.beta;
        refused_by_check += m.status == MeasurementStatus::width_mismatch ||
                            m.status == MeasurementStatus::not_vertical ||
                            m.status == MeasurementStatus::tags_outside || m.status == MeasurementStatus::edges_run_on;
        read += !m.tags.empty();
        ++statuses[to_string(m.status)];
      }
    }
  }
  std::cout << "[ real photographs ] " << views << " views with the target's tags, " << read << " of them read, "
            << refused_by_check << " refused by the check stage; statuses:";
  for (const auto& [status, count] : statuses) std::cout << " " << status << " " << count;
  std::cout << "\n";
  // The case the check stage decides: the pasted tags are read (on most views; a few
  // land on texture that breaks their white border).
  EXPECT_GE(read, views * 3 / 4);
}

}  // namespace
