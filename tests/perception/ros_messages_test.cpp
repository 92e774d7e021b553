// CDR decoding of the ROS 2 messages a camera bag carries: both byte orders, alignment
// counted from the encapsulation header, and every truncation or corrupt length an
// error naming the field, never a read past the message (the ASan suite runs these).
#include <gtest/gtest.h>

#include <sys/resource.h>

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

/// A minimal MCAP file: the header, one chunk as given, the data end and a footer.
std::string mcap_with_chunk(const std::string& compression, const std::vector<std::uint8_t>& records,
                            std::uint64_t declared_size) {
  std::vector<std::uint8_t> out = {0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'};
  auto le = [](std::vector<std::uint8_t>& b, std::uint64_t v, int n) {
    for (int i = 0; i < n; ++i) b.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  };
  auto text = [&](std::vector<std::uint8_t>& b, const std::string& t) {
    le(b, t.size(), 4);
    b.insert(b.end(), t.begin(), t.end());
  };
  auto record = [&](std::uint8_t opcode, const std::vector<std::uint8_t>& body) {
    out.push_back(opcode);
    le(out, body.size(), 8);
    out.insert(out.end(), body.begin(), body.end());
  };
  std::vector<std::uint8_t> header;
  text(header, "ros2");
  text(header, "enclose test");
  record(0x01, header);
  std::vector<std::uint8_t> chunk;
  le(chunk, 0, 8);
  le(chunk, 0, 8);
  le(chunk, declared_size, 8);
  le(chunk, 0, 4);  // no CRC
  text(chunk, compression);
  le(chunk, records.size(), 8);
  chunk.insert(chunk.end(), records.begin(), records.end());
  record(0x06, chunk);
  record(0x0F, std::vector<std::uint8_t>(4, 0));
  record(0x02, std::vector<std::uint8_t>(20, 0));
  out.insert(out.end(), {0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'});
  const std::string path = ::testing::TempDir() + "/chunk_" + (compression.empty() ? "none" : compression) + ".mcap";
  FILE* f = std::fopen(path.c_str(), "wb");
  std::fwrite(out.data(), 1, out.size(), f);
  std::fclose(f);
  return path;
}

std::string first_error(const std::string& path) {
  try {
    McapReader r(path);
    McapMessage m;
    while (r.next(m)) {}
  } catch (const BagError& e) { return e.what(); }
  return "";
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

// A chunk's declared uncompressed size is held to what its records can hold before any
// of it is allocated (the fuzzer's finding: a few bytes that claimed 1.8 GB).
TEST(Mcap, AChunkClaimingMoreThanItsRecordsHoldIsRefusedBeforeAllocating) {
  const std::uint64_t claim = 900000000;  // under the 1 GiB ceiling: only the records can refute it
  const std::string none = mcap_with_chunk("", {1, 2, 3}, claim);
  EXPECT_EQ(first_error(none), none + ": byte 41: uncompressed Chunk holds 3 bytes of records but declares 900000000");
  // One zstd frame holding one empty record of an opcode MCAP leaves to extensions
  // (readers skip it), 9 raw bytes, and saying so in its header: zstd's bound is exact.
  const std::vector<std::uint8_t> frame = {0x28, 0xB5, 0x2F, 0xFD, 0x20, 9, 0x49, 0, 0, 0x80, 0, 0, 0, 0, 0, 0, 0, 0};
  const std::string zstd = mcap_with_chunk("zstd", frame, claim);
  EXPECT_NE(first_error(zstd).find("zstd chunk declares 900000000 bytes uncompressed; its 18 bytes of frames hold "
                                   "at most 9"),
            std::string::npos)
      << first_error(zstd);
  EXPECT_NE(first_error(mcap_with_chunk("zstd", {1, 2, 3, 4}, 10)).find("its records are not zstd frames"),
            std::string::npos);
  const std::string lz4 = mcap_with_chunk("lz4", std::vector<std::uint8_t>(10, 0), claim);
  EXPECT_NE(first_error(lz4).find("lz4 chunk declares 900000000 bytes uncompressed; its 10 bytes of frames hold at "
                                  "most 4196854"),
            std::string::npos)
      << first_error(lz4);
  // The frame itself, declared truly, still reads.
  EXPECT_EQ(first_error(mcap_with_chunk("zstd", frame, 9)), "");
  // A frame whose own header claims the 900 MB (zstd's bound then is that claim) is
  // decompressed into memory that grows with what it really holds: 9 bytes, an error.
  const std::vector<std::uint8_t> boastful = {0x28, 0xB5, 0x2F, 0xFD, 0xA0, 0x00, 0xE9, 0xA4, 0x35, 0x49, 0,
                                              0,    0x80, 0,    0,    0,    0,    0,    0,    0,    0};
  const std::string boastful_file = mcap_with_chunk("zstd", boastful, claim);
  rusage before{}, after{};
  getrusage(RUSAGE_SELF, &before);
  const std::string claims = first_error(boastful_file);
  getrusage(RUSAGE_SELF, &after);
  EXPECT_NE(claims.find("zstd chunk does not decompress"), std::string::npos) << claims;
  // The peak resident size grew by far less than the claim (allocated whole, it would
  // have grown by 900 MB: the vector's bytes are zeroed, so every page is touched).
  EXPECT_LT(after.ru_maxrss - before.ru_maxrss, 100 * 1024) << "KiB";
}

}  // namespace
