// TagDetector::first_look, the cheaper tag search acquisition takes on most frames of
// footage, against the full read (TagDetector::detect at full resolution): every tag the
// full read finds with a side of 20 px or more, first_look finds at the same place. On
// the project's rendered image sets, its path-traced set (Blender Cycles) and real
// photographs (Debian's opencv-doc) with tags warped into them as a camera sees them:
// turned, foreshortened, defocused, noisy, JPEG-coded. Smaller tags it may miss (the
// counts are printed); acquisition reads those on its periodic full reads. The coarse
// look (TagDetector::coarse_look) misses more, by design; what it reads, the full read
// reads at the same place.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "enclose/perception/tags.hpp"
#include "opencv_doc_photographs.hpp"

namespace fs = std::filesystem;
using namespace enclose::perception;

namespace {

using enclose::testing::kOpencvDocData;

/// The longest side of a detection's quad [px].
double longest_side(const TagDetection& d) {
  double s = 0;
  for (int k = 0; k < 4; ++k) s = std::max(s, (d.corners_px[(k + 1) % 4] - d.corners_px[k]).norm());
  return s;
}

struct Tally {
  int large = 0, large_missed = 0, small = 0, small_missed = 0;
  std::vector<std::string> missed;
  int coarse_large_missed = 0;        ///< tags of 20 px or more the coarse look missed
  std::vector<std::string> invented;  ///< coarse-look tags the full read has not at that place
};

bool same_place(const TagDetection& a, const TagDetection& b) {
  return a.id == b.id && (a.center_px - b.center_px).norm() < 1.5;
}

void compare(const TagDetector& detector, const cv::Mat& gray, const std::string& name, Tally& tally) {
  const std::vector<TagDetection> full = detector.detect(gray);
  const std::vector<TagDetection> first = detector.first_look(gray);
  const std::vector<TagDetection> coarse = detector.coarse_look(gray);
  for (const TagDetection& c : coarse)
    if (std::none_of(full.begin(), full.end(), [&](const TagDetection& d) { return same_place(c, d); }))
      tally.invented.push_back(name + " tag " + std::to_string(c.id));
  for (const TagDetection& d : full) {
    const bool found = std::any_of(first.begin(), first.end(), [&](const TagDetection& e) { return same_place(e, d); });
    const bool large = longest_side(d) >= 20.0;
    if (large && std::none_of(coarse.begin(), coarse.end(), [&](const TagDetection& c) { return same_place(c, d); }))
      ++tally.coarse_large_missed;
    (large ? tally.large : tally.small) += 1;
    if (!found) {
      (large ? tally.large_missed : tally.small_missed) += 1;
      if (large) tally.missed.push_back(name + " tag " + std::to_string(d.id));
    }
  }
}

/// The coarse look is not complete (replay confirms it by the next first look), but what
/// it reads is there: a tag the full read finds at the same place.
void report_coarse(const Tally& t) {
  std::cout << "[          ] coarse look missed " << t.coarse_large_missed << " of the " << t.large
            << " tags of 20 px or more\n";
  EXPECT_TRUE(t.invented.empty()) << ::testing::PrintToString(t.invented);
}

void compare_set(const std::string& set, Tally& tally) {
  const TagDetector detector;
  const fs::path dir = fs::path(ENCLOSE_SOURCE_DIR) / "datasets/image_sets" / set / "images";
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir)) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  for (const fs::path& f : files) compare(detector, cv::imread(f.string(), cv::IMREAD_GRAYSCALE), f.string(), tally);
}

/// `photo` with tag36h11 `id` drawn in as a camera would image a printed tag: `side_px`
/// across, turned by `roll`, foreshortened to `squeeze` of its width, then the whole
/// image defocused, noisy and JPEG-coded.
void warp_tag_in(cv::Mat& gray, int id, double side_px, double roll, double squeeze, cv::Point2d centre, double black,
                 double white) {
  apriltag_family_t* family = tag36h11_create();
  image_u8_t* tag = apriltag_to_image(family, id);  // 10 x 10 cells with the white border
  const int cell = 16;
  cv::Mat pattern(tag->height * cell, tag->width * cell, CV_8UC1);
  for (int y = 0; y < pattern.rows; ++y)
    for (int x = 0; x < pattern.cols; ++x)
      pattern.at<uint8_t>(y, x) = tag->buf[(y / cell) * tag->stride + x / cell] > 127 ? 255 : 0;
  image_u8_destroy(tag);
  tag36h11_destroy(family);
  // The black square spans the middle 8 of 10 cells: side_px is its side.
  const double s = side_px / (8.0 * cell);
  const double c = std::cos(roll), n = std::sin(roll);
  const double half = pattern.cols / 2.0;
  std::vector<cv::Point2f> from, to;
  for (const cv::Point2d p : {cv::Point2d(0, 0), cv::Point2d(pattern.cols, 0), cv::Point2d(pattern.cols, pattern.rows),
                              cv::Point2d(0, pattern.rows)}) {
    // Foreshortened about the vertical axis: the far side a little shorter too.
    const double x = (p.x - half) * s * squeeze, y = (p.y - half) * s * (1.0 - 0.08 * (1.0 - squeeze) * (p.x > half));
    from.emplace_back(static_cast<float>(p.x), static_cast<float>(p.y));
    to.emplace_back(static_cast<float>(centre.x + c * x - n * y), static_cast<float>(centre.y + n * x + c * y));
  }
  const cv::Mat H = cv::getPerspectiveTransform(from, to);
  cv::Mat warped, mask;
  cv::warpPerspective(pattern, warped, H, gray.size(), cv::INTER_AREA, cv::BORDER_CONSTANT, 0);
  cv::warpPerspective(cv::Mat(pattern.size(), CV_8UC1, cv::Scalar(255)), mask, H, gray.size(), cv::INTER_AREA,
                      cv::BORDER_CONSTANT, 0);
  for (int y = 0; y < gray.rows; ++y)
    for (int x = 0; x < gray.cols; ++x) {
      const double a = mask.at<uint8_t>(y, x) / 255.0;
      if (a <= 0) continue;
      const double v = black + (white - black) * warped.at<uint8_t>(y, x) / 255.0;
      gray.at<uint8_t>(y, x) = cv::saturate_cast<uint8_t>(a * v + (1 - a) * gray.at<uint8_t>(y, x));
    }
}

}  // namespace

TEST(Tags, FirstLookFindsEveryTagOf20PxThatTheFullReadFindsInTheRenderedSets) {
  Tally t;
  for (const char* set : {"edges_small", "edges_conditions", "cycles_physical"}) compare_set(set, t);
  std::cout << "[          ] full read: " << t.large << " tags of 20 px or more, " << t.small
            << " smaller; first look missed " << t.large_missed << " and " << t.small_missed << "\n";
  // Measured: 126 and 64; missed 0 and 0 (at first_look_min_contrast 35: 1 of the 126).
  EXPECT_GE(t.large, 120);
  EXPECT_EQ(t.large_missed, 0) << ::testing::PrintToString(t.missed);
  report_coarse(t);
}

TEST(Tags, FirstLookFindsEveryTagOf20PxThatTheFullReadFindsInRealPhotographs) {
  const std::vector<fs::path> photos = enclose::testing::opencv_doc_photo_files();
  ASSERT_GE(photos.size(), 40u) << "opencv-doc's photographs (" << kOpencvDocData
                                << ") are missing: tools/setup.sh installs them";
  const TagDetector detector;
  std::mt19937 rng(7);
  auto uniform = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  Tally t;
  for (const fs::path& file : photos) {
    cv::Mat gray = cv::imread(file.string(), cv::IMREAD_GRAYSCALE);
    if (gray.empty() || gray.cols < 256 || gray.rows < 256) continue;
    if (gray.cols > 1600) cv::resize(gray, gray, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
    for (int k = 0; k < 4; ++k) {
      const double side = uniform(14, 70);
      warp_tag_in(gray, static_cast<int>(uniform(0, 40)), side, uniform(-0.6, 0.6), uniform(0.35, 1.0),
                  {uniform(side, gray.cols - side), uniform(side, gray.rows - side)}, uniform(10, 70),
                  uniform(150, 245));
    }
    cv::GaussianBlur(gray, gray, cv::Size(), uniform(0.4, 1.2));
    cv::Mat noise(gray.size(), CV_16SC1);
    cv::randn(noise, 0, uniform(1, 5));
    cv::Mat noisy;
    gray.convertTo(noisy, CV_16SC1);
    noisy += noise;
    noisy.convertTo(gray, CV_8UC1);
    std::vector<uint8_t> jpeg;
    cv::imencode(".jpg", gray, jpeg, {cv::IMWRITE_JPEG_QUALITY, static_cast<int>(uniform(70, 95))});
    compare(detector, cv::imdecode(jpeg, cv::IMREAD_GRAYSCALE), file.filename().string(), t);
  }
  std::cout << "[          ] full read: " << t.large << " tags of 20 px or more, " << t.small
            << " smaller; first look missed " << t.large_missed << " and " << t.small_missed << "\n";
  // Measured: 248 and 18; missed 0 and 0 (with first_look_decimate 1.5: 25 and 11).
  EXPECT_GE(t.large, 240);
  EXPECT_EQ(t.large_missed, 0) << ::testing::PrintToString(t.missed);
  report_coarse(t);
}

TEST(Tags, FineLookReadsSmallTagsTheFullReadMissesWhatBothReadAtTheSamePlace) {
  // TagDetector::fine_look (the region read at twice its size) against the full read, on
  // the shipped sets: it reads tags the full read cannot (0.9-2.5 px a cell across; 3 of
  // them in the path-traced set, at 5-6 m), and a few the full read finds it does not (their decision margin
  // falls under 20 when enlarged), which is why acquisition takes it only after a full
  // read found none of the target's. What both read lies within 0.5 px, corners within
  // 0.6 px. On opencv-doc's photographs, which hold no tag, it reads none.
  const TagDetector detector;
  int both = 0, full_only = 0, fine_only = 0;
  double worst_corner = 0;
  for (const char* set : {"edges_small", "edges_conditions", "cycles_physical"}) {
    const fs::path dir = fs::path(ENCLOSE_SOURCE_DIR) / "datasets/image_sets" / set / "images";
    for (const auto& e : fs::directory_iterator(dir)) {
      const cv::Mat gray = cv::imread(e.path().string(), cv::IMREAD_GRAYSCALE);
      const std::vector<TagDetection> full = detector.detect(gray), fine = detector.fine_look(gray);
      for (const TagDetection& d : full) {
        const auto f = std::find_if(fine.begin(), fine.end(), [&](const TagDetection& g) {
          return g.id == d.id && (g.center_px - d.center_px).norm() < 0.5;
        });
        if (f == fine.end()) {
          ++full_only;
          continue;
        }
        ++both;
        for (int k = 0; k < 4; ++k) worst_corner = std::max(worst_corner, (f->corners_px[k] - d.corners_px[k]).norm());
      }
      for (const TagDetection& g : fine)
        fine_only += std::none_of(full.begin(), full.end(), [&](const TagDetection& d) { return same_place(d, g); });
    }
  }
  std::cout << "[          ] both " << both << ", full read only " << full_only << ", fine look only " << fine_only
            << "; corners within " << worst_corner << " px\n";
  // Measured: both 191, full read only 4, fine look only 12; corners within 0.50 px.
  EXPECT_GE(both, 180);
  EXPECT_LE(full_only, 6);
  EXPECT_GE(fine_only, 10);
  EXPECT_LT(worst_corner, 0.6);
  int photos = 0;
  for (const fs::path& file : enclose::testing::opencv_doc_photo_files()) {
    const cv::Mat gray = cv::imread(file.string(), cv::IMREAD_GRAYSCALE);
    if (gray.empty()) continue;
    ++photos;
    EXPECT_TRUE(detector.fine_look(gray).empty()) << file;
  }
  EXPECT_GE(photos, 40);
}
