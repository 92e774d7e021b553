#pragma once
/// @file
/// The ROS 2 messages a camera bag carries, decoded from CDR (the OMG XCDR1 encoding
/// ROS 2's rmw layers write): a 4-byte encapsulation header (its second byte 0x00 big
/// endian, 0x01 little endian), then the fields in order, each primitive aligned to its
/// own size counted from the end of that header, strings as a uint32 length that counts
/// the terminating NUL, sequences as a uint32 count. Every read is bounds-checked: a
/// corrupt or truncated message is a RosMessageError naming the field, never a read
/// past its end.
#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "enclose/perception/camera.hpp"

namespace enclose::io {

using perception::CameraModel;

class RosMessageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// How a message's bytes are laid out: ROS 2's CDR (above), or ROS 1's serialisation
/// (little endian, no encapsulation header, no alignment, strings as a uint32 length
/// without a NUL, fixed arrays without a count, time as uint32 secs and nsecs, and a
/// Header that begins with a uint32 seq).
enum class Serialization { cdr, ros1 };
/// "cdr" and "ros1" (an MCAP channel's message_encoding, a rosbag2 serialization_format);
/// false for any other.
bool serialization_of(const std::string& encoding, Serialization& out);

/// Reads one message, CDR or ROS 1; errors name the field being read and the offset.
class CdrReader {
 public:
  CdrReader(const std::uint8_t* data, std::size_t size, Serialization serialization = Serialization::cdr);
  std::uint8_t u8(const char* field);
  bool boolean(const char* field) { return u8(field) != 0; }
  std::uint16_t u16(const char* field) { return primitive<std::uint16_t>(field); }
  std::uint32_t u32(const char* field) { return primitive<std::uint32_t>(field); }
  std::int32_t i32(const char* field) { return static_cast<std::int32_t>(primitive<std::uint32_t>(field)); }
  std::uint64_t u64(const char* field) { return primitive<std::uint64_t>(field); }
  double f64(const char* field);
  std::string string(const char* field);
  /// A sequence's count, checked against the bytes left (each element at least
  /// `min_element_bytes`).
  std::uint32_t sequence(const char* field, std::size_t min_element_bytes);
  /// `n` bytes in place (a uint8[] payload).
  const std::uint8_t* bytes(const char* field, std::size_t n);
  bool little_endian() const { return little_; }
  bool ros1() const { return ros1_; }
  std::size_t offset() const { return at_; }

 private:
  template <typename T>
  T primitive(const char* field);
  void align(std::size_t n);
  void need(std::size_t n, const char* field) const;
  const std::uint8_t* p_;
  std::size_t n_;
  std::size_t at_ = 4;
  bool little_ = true;
  bool ros1_ = false;
};

/// Writes one message in little-endian CDR (what rmw writes on x86 and ARM).
class CdrWriter {
 public:
  CdrWriter() : bytes_{0, 1, 0, 0} {}
  CdrWriter& u8(std::uint8_t v);
  CdrWriter& u32(std::uint32_t v) { return primitive(v); }
  CdrWriter& i32(std::int32_t v) { return primitive(static_cast<std::uint32_t>(v)); }
  CdrWriter& f64(double v);
  CdrWriter& string(const std::string& s);
  CdrWriter& bytes(const std::uint8_t* data, std::size_t n);  ///< a uint8[] with its count
  const std::vector<std::uint8_t>& data() const { return bytes_; }

 private:
  template <typename T>
  CdrWriter& primitive(T v);
  std::vector<std::uint8_t> bytes_;
};

struct RosTime {
  std::int32_t sec = 0;
  std::uint32_t nanosec = 0;
  bool zero() const { return sec == 0 && nanosec == 0; }
  std::int64_t nanoseconds() const { return std::int64_t(sec) * 1000000000 + nanosec; }
};

struct RosHeader {
  RosTime stamp;
  std::string frame_id;
};

/// sensor_msgs/msg/Image; `data` points into the message buffer.
struct RosImage {
  RosHeader header;
  std::uint32_t height = 0, width = 0;
  std::string encoding;
  bool big_endian = false;
  std::uint32_t step = 0;
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;
};

/// sensor_msgs/msg/CompressedImage.
struct RosCompressedImage {
  RosHeader header;
  std::string format;
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;
};

/// sensor_msgs/msg/CameraInfo.
struct RosCameraInfo {
  RosHeader header;
  std::uint32_t height = 0, width = 0;
  std::string distortion_model;
  std::vector<double> d;
  std::array<double, 9> k{}, r{};
  std::array<double, 12> p{};
};

/// One geometry_msgs/msg/TransformStamped: child_frame_id's pose in header.frame_id.
struct RosTransform {
  RosHeader header;
  std::string child_frame_id;
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
};

/// nav_msgs/msg/Odometry (the pose; the twist is read past).
struct RosOdometry {
  RosHeader header;
  std::string child_frame_id;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
};

/// Each type's ROS 2 and ROS 1 forms have their fields in the same order (CameraInfo's
/// d k r p are ROS 1's D K R P); only the serialisation and the Header differ.
RosImage decode_image(const std::uint8_t* data, std::size_t size, Serialization s = Serialization::cdr);
RosCompressedImage decode_compressed_image(const std::uint8_t* data, std::size_t size,
                                           Serialization s = Serialization::cdr);
RosCameraInfo decode_camera_info(const std::uint8_t* data, std::size_t size, Serialization s = Serialization::cdr);
RosOdometry decode_odometry(const std::uint8_t* data, std::size_t size, Serialization s = Serialization::cdr);
/// tf2_msgs/msg/TFMessage (ROS 1: tf2_msgs/TFMessage or tf/tfMessage).
std::vector<RosTransform> decode_tf_message(const std::uint8_t* data, std::size_t size,
                                            Serialization s = Serialization::cdr);

/// sensor_msgs/msg/Image of an 8-bit grey (mono8) or BGR (bgr8) image.
std::vector<std::uint8_t> encode_image(const RosHeader& header, const cv::Mat& image);
std::vector<std::uint8_t> encode_compressed_image(const RosHeader& header, const std::string& format,
                                                  const std::vector<std::uint8_t>& data);
/// A CameraInfo of a camera model (its distortion model; R identity, P = [K | 0]).
std::vector<std::uint8_t> encode_camera_info(const RosHeader& header, const CameraModel& camera);
std::vector<std::uint8_t> encode_tf_message(const std::vector<RosTransform>& transforms);
std::vector<std::uint8_t> encode_odometry(const RosOdometry& odometry);

/// The ros2msg schema text of a type this writes (its fields, then each dependency after
/// a line of '=' and "MSG: pkg/Name", as rosbag2 records it): sensor_msgs/msg/
/// CompressedImage, CameraInfo, tf2_msgs/msg/TFMessage, nav_msgs/msg/Odometry, and
/// enclose_msgs/msg/TargetBearing (header; float64 phi, beta, rho: the truth or a
/// measurement of the target's bearing [rad], half-angle [rad] and range [m]).
std::string ros2msg_definition(const std::string& type);
std::vector<std::uint8_t> encode_target_bearing(const RosHeader& header, double phi, double beta, double rho);
/// enclose_msgs/msg/UnicycleCommand: header; float64 v [m/s], omega [rad/s].
std::vector<std::uint8_t> encode_unicycle_command(const RosHeader& header, double v, double omega);

/// "sensor_msgs/msg/Image" and the ROS 1 spelling "sensor_msgs/Image" name one type;
/// tf2_msgs' TFMessage is also ROS 1's older tf/tfMessage (the same layout and md5sum).
bool is_type(const std::string& type, const char* package, const char* name);

/// The image as 8-bit grey or BGR: rgb8, bgr8, rgba8, bgra8, mono8, the four bayer_*8
/// (demosaiced), mono16 and 16UC1 (scaled to 8 bits by their maximum). RosMessageError
/// naming the encoding for any other, or for a step or size that do not fit.
cv::Mat image_to_mat(const RosImage& image);
/// JPEG or PNG by cv::imdecode; RosMessageError when it does not decode.
cv::Mat compressed_to_mat(const RosCompressedImage& image);

/// The camera model of a CameraInfo (K, and D in its distortion_model: plumb_bob,
/// rational_polynomial or equidistant). RosMessageError naming the field.
CameraModel camera_model_of(const RosCameraInfo& info);

}  // namespace enclose::io
