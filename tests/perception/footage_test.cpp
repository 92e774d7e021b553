// Frame sources and telemetry for recorded footage: image folders in name order with
// their times, telemetry interpolation across the angle wrap, and the one-line errors
// for bad footage and telemetry.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <opencv2/imgcodecs.hpp>

#include "enclose/io/frame_source.hpp"
#include "enclose/io/image_files.hpp"
#include "enclose/perception/image.hpp"

namespace fs = std::filesystem;
using namespace enclose::perception;
using namespace enclose::io;

namespace {

fs::path temp_dir(const std::string& name) {
  fs::path d = fs::temp_directory_path() / ("enclose_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) { return e.what(); }
  return "";
}

}  // namespace

TEST(ImageFolder, FramesInNameOrderWithRateOrTimes) {
  const fs::path d = temp_dir("folder");
  for (int k : {2, 0, 1})
    cv::imwrite((d / ("f" + std::to_string(k) + ".png")).string(), cv::Mat(4, 6, CV_8UC1, cv::Scalar(k * 10)));
  ImageFolderSource by_rate(d.string(), 10.0);
  EXPECT_EQ(by_rate.size(), cv::Size(6, 4));
  Frame f;
  for (int k = 0; k < 3; ++k) {
    ASSERT_TRUE(by_rate.next(f));
    EXPECT_EQ(f.image.at<uint8_t>(0, 0), k * 10);
    EXPECT_DOUBLE_EQ(f.time, k / 10.0);
  }
  EXPECT_FALSE(by_rate.next(f));
  std::ofstream(d / "times.txt") << "0.5\n0.75\n1.25\n";
  ImageFolderSource by_times(d.string(), 0.0, (d / "times.txt").string());
  ASSERT_TRUE(by_times.next(f));
  ASSERT_TRUE(by_times.next(f));
  EXPECT_DOUBLE_EQ(f.time, 0.75);
  std::ofstream(d / "short.txt") << "0.5\n0.75\n";
  EXPECT_EQ(error_of([&] { ImageFolderSource(d.string(), 0.0, (d / "short.txt").string()); }),
            (d / "short.txt").string() + ": 2 times for 3 images in " + d.string() + ": must be one per image");
  fs::remove_all(d);
}

TEST(ImageFolder, MixedSizesAreRefused) {
  const fs::path d = temp_dir("mixed");
  cv::imwrite((d / "a.png").string(), cv::Mat(4, 6, CV_8UC1, cv::Scalar(0)));
  cv::imwrite((d / "b.png").string(), cv::Mat(5, 6, CV_8UC1, cv::Scalar(0)));
  ImageFolderSource s(d.string(), 30.0);
  Frame f;
  ASSERT_TRUE(s.next(f));
  EXPECT_EQ(error_of([&] { s.next(f); }), (d / "b.png").string() +
                                              ": size = 6x5: differs from the first image's 6x4 (" +
                                              (d / "a.png").string() + "); a folder of footage must hold one size");
  fs::remove_all(d);
}

TEST(ImageFolder, JpegFramesAreLossyByTheirBytesNotTheirNames) {
  // A JPEG's ringing and half-resolution colour stand the exact-pixel edge refinements
  // down (Frame::lossy); a PNG, even one named .jpg, is not lossy.
  const fs::path d = temp_dir("lossy");
  const cv::Mat image(8, 8, CV_8UC3, cv::Scalar(40, 90, 160));
  std::vector<uchar> png;
  cv::imencode(".png", image, png);
  cv::imwrite((d / "a.jpg").string(), image);
  std::ofstream(d / "b.jpg", std::ios::binary).write(reinterpret_cast<const char*>(png.data()), png.size());
  cv::imwrite((d / "c.png").string(), image);
  ImageFolderSource s(d.string(), 30.0);
  Frame f;
  for (bool lossy : {true, false, false}) {
    ASSERT_TRUE(s.next(f));
    EXPECT_EQ(f.lossy, lossy);
  }
  const std::uint8_t truncated[] = {0xFF, 0xD8};
  EXPECT_FALSE(is_lossy_jpeg(truncated, sizeof truncated));
  // libjpeg's progressive coding (SOF2) is a DCT process too.
  std::vector<uchar> progressive;
  cv::imencode(".jpg", image, progressive, {cv::IMWRITE_JPEG_PROGRESSIVE, 1});
  EXPECT_TRUE(is_lossy_jpeg(progressive.data(), progressive.size()));
  // T.81's lossless process (SOF3), written from the specification: SOI, a fill byte, a
  // COM segment, then the frame header (8 bits, 8 x 8, one component). Not lossy; the same
  // header as baseline (SOF0) is.
  std::vector<std::uint8_t> header = {0xFF, 0xD8, 0xFF, 0xFF, 0xFE, 0x00, 0x04, 'h',  'i',  0xFF, 0xC3,
                                      0x00, 0x0B, 0x08, 0x00, 0x08, 0x00, 0x08, 0x01, 0x01, 0x11, 0x00};
  EXPECT_FALSE(is_lossy_jpeg(header.data(), header.size()));
  header[10] = 0xC0;
  EXPECT_TRUE(is_lossy_jpeg(header.data(), header.size()));
  fs::remove_all(d);
}

TEST(VideoFile, UnreadableAndEmptyVideosAreRefused) {
  const fs::path d = temp_dir("video");
  std::ofstream(d / "empty.mp4").close();
  EXPECT_EQ(error_of([&] { VideoFileSource((d / "empty.mp4").string()); }),
            (d / "empty.mp4").string() + ": video file is empty (0 bytes)");
  std::ofstream(d / "text.mp4") << "this is not a video\n";
  EXPECT_EQ(error_of([&] { VideoFileSource((d / "text.mp4").string()); }),
            (d / "text.mp4").string() + ": cannot open as a video (not a video, or a codec FFmpeg lacks)");
  EXPECT_EQ(error_of([&] { VideoFileSource((d / "missing.mp4").string()); }),
            (d / "missing.mp4").string() + ": no such video file");
  fs::remove_all(d);
}

TEST(Telemetry, InterpolatesAnglesAcrossTheWrap) {
  const Telemetry t = parse_telemetry("time,pan,tilt,heading,x,y\n0,0.1,0,3.1,0,0\n1,0.3,0.2,-3.1,2,4\n", "tel.csv");
  ASSERT_TRUE(t.has_position);
  const TelemetrySample s = t.at(0.5);
  EXPECT_NEAR(s.pan, 0.2, 1e-12);
  EXPECT_NEAR(s.tilt, 0.1, 1e-12);
  EXPECT_NEAR(std::remainder(s.heading - M_PI, 2 * M_PI), 0.0, 1e-9);  // through pi, not through 0
  EXPECT_NEAR(s.x, 1.0, 1e-12);
  bool inside = true;
  EXPECT_DOUBLE_EQ(t.at(5.0, &inside).pan, 0.3);
  EXPECT_FALSE(inside);
}

TEST(Telemetry, BadFilesNameLineColumnAndRule) {
  EXPECT_EQ(error_of([] { parse_telemetry("time,pan,tilt\n0,0,0\n", "tel.csv"); }),
            "tel.csv:1: heading: missing column (the header needs time, pan, heading; optional tilt, x, y)");
  EXPECT_EQ(error_of([] { parse_telemetry("time,pan,heading\n0,0,0\n1,0,0\n0.5,0,0\n", "tel.csv"); }),
            "tel.csv:4: time: time = 0.5 after 1: must increase");
  EXPECT_EQ(error_of([] { parse_telemetry("time,pan,heading\n0,abc,0\n", "tel.csv"); }),
            "tel.csv:2: pan: 'abc' is not a finite number");
  EXPECT_EQ(error_of([] { parse_telemetry("time,pan,heading,x\n0,0,0,1\n", "tel.csv"); }),
            "tel.csv:1: y: missing column (x and y come together)");
  EXPECT_EQ(error_of([] { parse_telemetry("", "tel.csv"); }), "tel.csv: the file is empty (no header)");
  EXPECT_EQ(error_of([] { load_telemetry("/nonexistent/tel.csv"); }),
            "/nonexistent/tel.csv: cannot open the telemetry file");
}

namespace {

// --times stamps: each image's name is its time (nanoseconds when 16+ digits, as ROS
// tools write them, else seconds), and the frames go in time order whatever the names.
TEST(ImageFolder, TimesFromNumericFileNames) {
  const fs::path dir = fs::temp_directory_path() / ("enclose_stamps_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "ns");
  fs::create_directories(dir / "s");
  const cv::Mat img(8, 8, CV_8UC1, cv::Scalar(90));
  for (const char* n : {"1700000000500000000", "1700000000000000000", "1700000000250000000"})
    cv::imwrite((dir / "ns" / (std::string(n) + ".png")).string(), img);
  ImageFolderSource ns((dir / "ns").string(), 0, "stamps");
  Frame f;
  for (double expected : {0.0, 0.25, 0.5}) {
    ASSERT_TRUE(ns.next(f));
    EXPECT_NEAR(f.time, 1.7e9 + expected, 1e-6);
  }
  for (const char* n : {"10", "2.5", "0.75"}) cv::imwrite((dir / "s" / (std::string(n) + ".png")).string(), img);
  ImageFolderSource s((dir / "s").string(), 0, "stamps");
  for (double expected : {0.75, 2.5, 10.0}) {
    ASSERT_TRUE(s.next(f));
    EXPECT_DOUBLE_EQ(f.time, expected);
  }
  cv::imwrite((dir / "s" / "frame.png").string(), img);
  try {
    ImageFolderSource bad((dir / "s").string(), 0, "stamps");
    FAIL();
  } catch (const ImageError& e) {
    EXPECT_NE(std::string(e.what()).find("frame.png: --times stamps: the file name 'frame' is not a time"),
              std::string::npos)
        << e.what();
  }
  fs::remove_all(dir);
}

}  // namespace
