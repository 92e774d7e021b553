// CDR decoding of the ROS 2 messages a camera bag carries: both byte orders, alignment
// counted from the encapsulation header, and every truncation or corrupt length an
// error naming the field, never a read past the message (the ASan suite runs these).
#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "enclose/io/mcap.hpp"
#include "enclose/io/ros_messages.hpp"

namespace {

using namespace enclose::perception;
using namespace enclose::io;

/// A CDR writer for the tests, either byte order (the oracles write little endian only).
class Cdr {
 public:
  explicit Cdr(bool little) : little_(little), bytes_{0, std::uint8_t(little ? 1 : 0), 0, 0} {}
  template <typename T>
  Cdr& put(T v) {
    while ((bytes_.size() - 4) % sizeof(T)) bytes_.push_back(0);
    std::uint8_t raw[sizeof(T)];
    std::memcpy(raw, &v, sizeof(T));
    for (std::size_t i = 0; i < sizeof(T); ++i) bytes_.push_back(raw[little_ ? i : sizeof(T) - 1 - i]);
    return *this;
  }
  Cdr& str(const std::string& s) {
    put<std::uint32_t>(static_cast<std::uint32_t>(s.size() + 1));
    bytes_.insert(bytes_.end(), s.begin(), s.end());
    bytes_.push_back(0);
    return *this;
  }
  const std::vector<std::uint8_t>& bytes() const { return bytes_; }

 private:
  bool little_;
  std::vector<std::uint8_t> bytes_;
};

Cdr camera_info(bool little) {
  Cdr c(little);
  c.put<std::int32_t>(1700000000).put<std::uint32_t>(500).str("camera_optical");
  c.put<std::uint32_t>(480).put<std::uint32_t>(640).str("plumb_bob");
  c.put<std::uint32_t>(5);
  for (double d : {-0.1, 0.01, 0.001, -0.002, 0.0}) c.put<double>(d);
  for (double k : {320.0, 0.0, 319.5, 0.0, 321.0, 239.5, 0.0, 0.0, 1.0}) c.put<double>(k);
  for (int i = 0; i < 9; ++i) c.put<double>(i % 4 == 0 ? 1.0 : 0.0);
  for (int i = 0; i < 12; ++i) c.put<double>(0.0);
  for (int i = 0; i < 6; ++i) c.put<std::uint32_t>(0);
  c.put<std::uint8_t>(0);
  return c;
}

TEST(Cdr, CameraInfoReadsTheSameInBothByteOrders) {
  for (bool little : {true, false}) {
    const std::vector<std::uint8_t> b = camera_info(little).bytes();
    const RosCameraInfo info = decode_camera_info(b.data(), b.size());
    EXPECT_EQ(info.header.stamp.sec, 1700000000);
    EXPECT_EQ(info.header.stamp.nanosec, 500u);
    EXPECT_EQ(info.header.frame_id, "camera_optical");
    EXPECT_EQ(info.width, 640u);
    EXPECT_EQ(info.distortion_model, "plumb_bob");
    ASSERT_EQ(info.d.size(), 5u);
    EXPECT_DOUBLE_EQ(info.d[3], -0.002);
    EXPECT_DOUBLE_EQ(info.k[4], 321.0);
    const CameraModel m = camera_model_of(info);
    EXPECT_DOUBLE_EQ(m.intrinsics.fy, 321.0);
    EXPECT_DOUBLE_EQ(m.distortion.k1, -0.1);
  }
}

TEST(Cdr, EveryTruncationIsAnErrorNamingTheField) {
  const std::vector<std::uint8_t> b = camera_info(true).bytes();
  for (std::size_t n = 0; n < b.size(); ++n) {
    // A copy of exactly n bytes: a read past it is a heap overflow under ASan.
    const std::vector<std::uint8_t> cut(b.begin(), b.begin() + static_cast<long>(n));
    try {
      decode_camera_info(cut.data(), cut.size());
      ADD_FAILURE() << n << " bytes decoded";
    } catch (const RosMessageError& e) { EXPECT_NE(std::string(e.what()).find("CDR"), std::string::npos) << e.what(); }
  }
}

TEST(Cdr, AHugeSequenceCountIsRefusedBeforeAnyAllocation) {
  Cdr c(true);
  c.put<std::int32_t>(0).put<std::uint32_t>(0).str("f").str("jpeg").put<std::uint32_t>(0xFFFFFFF0u);
  const std::vector<std::uint8_t> b = c.bytes();
  EXPECT_THROW(decode_compressed_image(b.data(), b.size()), RosMessageError);
  Cdr tf(true);
  tf.put<std::uint32_t>(0x7FFFFFFFu);
  const std::vector<std::uint8_t> t = tf.bytes();
  EXPECT_THROW(decode_tf_message(t.data(), t.size()), RosMessageError);
}

TEST(Cdr, ImagesOfEachEncodingAndTheirRules) {
  auto image = [](const std::string& encoding, std::uint32_t step, std::vector<std::uint8_t> data) {
    Cdr c(true);
    c.put<std::int32_t>(0).put<std::uint32_t>(0).str("cam").put<std::uint32_t>(2).put<std::uint32_t>(2).str(encoding);
    c.put<std::uint8_t>(0).put<std::uint32_t>(step).put<std::uint32_t>(static_cast<std::uint32_t>(data.size()));
    std::vector<std::uint8_t> b = c.bytes();
    b.insert(b.end(), data.begin(), data.end());
    return b;
  };
  const std::vector<std::uint8_t> rgb = image("rgb8", 6, {10, 20, 30, 0, 0, 0, 0, 0, 0, 0, 0, 0});
  const cv::Mat m = image_to_mat(decode_image(rgb.data(), rgb.size()));
  ASSERT_EQ(m.type(), CV_8UC3);
  EXPECT_EQ(m.at<cv::Vec3b>(0, 0), cv::Vec3b(30, 20, 10));  // BGR
  const std::vector<std::uint8_t> mono16 = image("mono16", 4, {0, 1, 0, 2, 0, 0, 0, 4});
  const cv::Mat d = image_to_mat(decode_image(mono16.data(), mono16.size()));
  ASSERT_EQ(d.type(), CV_8UC1);
  EXPECT_EQ(d.at<std::uint8_t>(1, 1), 255);  // the frame's maximum
  const std::vector<std::uint8_t> yuv = image("yuv422", 4, std::vector<std::uint8_t>(8, 0));
  EXPECT_THROW(image_to_mat(decode_image(yuv.data(), yuv.size())), RosMessageError);
  const std::vector<std::uint8_t> short_rows = image("mono8", 1, {1, 2, 3, 4});
  EXPECT_THROW(image_to_mat(decode_image(short_rows.data(), short_rows.size())), RosMessageError);
}

TEST(Mcap, Crc32IsTheIsoHdlcCrc) {
  const char* check = "123456789";
  EXPECT_EQ(mcap_crc32(0, check, 9), 0xCBF43926u);
}

TEST(Mcap, NotAnMcapFileIsOneLineNamingIt) {
  const std::string path = ::testing::TempDir() + "/not.mcap";
  FILE* f = std::fopen(path.c_str(), "wb");
  std::fputs("this is not an mcap file", f);
  std::fclose(f);
  try {
    McapReader r(path);
    FAIL();
  } catch (const BagError& e) {
    EXPECT_EQ(std::string(e.what()), path + ": not an MCAP file (its first 8 bytes are not the MCAP magic 0x89 MCAP0)");
  }
}

}  // namespace
