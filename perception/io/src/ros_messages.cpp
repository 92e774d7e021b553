#include "enclose/io/ros_messages.hpp"

#include <cstring>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace enclose::io {

// The names this file takes from perception and config.
using perception::Distortion;
using perception::Intrinsics;
using perception::make_distortion;
using perception::to_string;

bool serialization_of(const std::string& encoding, Serialization& out) {
  if (encoding == "cdr") return out = Serialization::cdr, true;
  if (encoding == "ros1") return out = Serialization::ros1, true;
  return false;
}

CdrReader::CdrReader(const std::uint8_t* data, std::size_t size, Serialization serialization)
    : p_(data), n_(size), ros1_(serialization == Serialization::ros1) {
  if (ros1_) {
    at_ = 0;  // no encapsulation header; always little endian
    return;
  }
  if (size < 4)
    throw RosMessageError("CDR: " + std::to_string(size) + " bytes, shorter than the 4-byte encapsulation header");
  // Representation identifier: 0x0000 CDR_BE, 0x0001 CDR_LE (0x0002/0x0003 the PL_CDR
  // forms, whose plain members read the same way).
  if (data[0] != 0 || data[1] > 3)
    throw RosMessageError("CDR: encapsulation header " + std::to_string(data[0]) + "," + std::to_string(data[1]) +
                          " is not CDR (0,0 big endian or 0,1 little endian)");
  little_ = (data[1] & 1) != 0;
}

void CdrReader::need(std::size_t n, const char* field) const {
  if (n > n_ - at_)
    throw RosMessageError(std::string(ros1_ ? "ROS 1" : "CDR") + ": field '" + field + "' needs " + std::to_string(n) +
                          " bytes at offset " + std::to_string(at_) + ", the message has " + std::to_string(n_) +
                          " (truncated or corrupt)");
}

void CdrReader::align(std::size_t n) {
  if (ros1_) return;  // ROS 1 packs its fields
  // Alignment counts from the end of the encapsulation header.
  const std::size_t rel = at_ - 4;
  const std::size_t pad = (n - rel % n) % n;
  at_ = std::min(n_, at_ + pad);
}

template <typename T>
T CdrReader::primitive(const char* field) {
  align(sizeof(T));
  need(sizeof(T), field);
  T v = 0;
  for (std::size_t i = 0; i < sizeof(T); ++i) {
    const std::size_t byte = little_ ? i : sizeof(T) - 1 - i;
    v |= static_cast<T>(static_cast<T>(p_[at_ + i]) << (8 * byte));
  }
  at_ += sizeof(T);
  return v;
}

std::uint8_t CdrReader::u8(const char* field) {
  need(1, field);
  return p_[at_++];
}

double CdrReader::f64(const char* field) {
  const std::uint64_t bits = primitive<std::uint64_t>(field);
  double v;
  std::memcpy(&v, &bits, sizeof v);
  return v;
}

std::string CdrReader::string(const char* field) {
  const std::uint32_t n = u32(field);
  need(n, field);
  // CDR's length counts the NUL; an empty string is length 1 (some writers put 0). ROS 1
  // writes the characters alone.
  std::size_t chars = n;
  if (!ros1_ && chars > 0 && p_[at_ + chars - 1] == 0) --chars;
  std::string s(reinterpret_cast<const char*>(p_ + at_), chars);
  at_ += n;
  return s;
}

std::uint32_t CdrReader::sequence(const char* field, std::size_t min_element_bytes) {
  const std::uint32_t count = u32(field);
  if (min_element_bytes > 0 && count > (n_ - at_) / min_element_bytes)
    throw RosMessageError(std::string(ros1_ ? "ROS 1" : "CDR") + ": sequence '" + field + "' of " +
                          std::to_string(count) + " elements at offset " + std::to_string(at_) + " cannot fit in the " +
                          std::to_string(n_ - at_) + " bytes left (truncated or corrupt)");
  return count;
}

const std::uint8_t* CdrReader::bytes(const char* field, std::size_t n) {
  need(n, field);
  const std::uint8_t* at = p_ + at_;
  at_ += n;
  return at;
}

namespace {

RosHeader read_header(CdrReader& r) {
  RosHeader h;
  if (r.ros1()) {
    r.u32("header.seq");
    // ROS 1's time is unsigned: a stamp past 2038 keeps its bits in sec's.
    h.stamp.sec = static_cast<std::int32_t>(r.u32("header.stamp.secs"));
    h.stamp.nanosec = r.u32("header.stamp.nsecs");
    h.frame_id = r.string("header.frame_id");
    return h;
  }
  h.stamp.sec = r.i32("header.stamp.sec");
  h.stamp.nanosec = r.u32("header.stamp.nanosec");
  h.frame_id = r.string("header.frame_id");
  return h;
}

Eigen::Vector3d read_vector3(CdrReader& r, const char* field) {
  const double x = r.f64(field), y = r.f64(field), z = r.f64(field);
  return {x, y, z};
}

Eigen::Quaterniond read_quaternion(CdrReader& r, const char* field) {
  const double x = r.f64(field), y = r.f64(field), z = r.f64(field), w = r.f64(field);
  Eigen::Quaterniond q(w, x, y, z);
  const double norm = q.norm();
  if (!(norm > 0.5 && norm < 2.0))  // all zeros (an unset quaternion) or garbage
    throw RosMessageError(std::string("field '") + field + "': quaternion of norm " + std::to_string(norm) +
                          " is not a rotation");
  return q.normalized();
}

}  // namespace

RosImage decode_image(const std::uint8_t* data, std::size_t size, Serialization s) {
  CdrReader r(data, size, s);
  RosImage m;
  m.header = read_header(r);
  m.height = r.u32("height");
  m.width = r.u32("width");
  m.encoding = r.string("encoding");
  m.big_endian = r.u8("is_bigendian") != 0;
  m.step = r.u32("step");
  m.size = r.sequence("data", 1);
  m.data = r.bytes("data", m.size);
  return m;
}

RosCompressedImage decode_compressed_image(const std::uint8_t* data, std::size_t size, Serialization s) {
  CdrReader r(data, size, s);
  RosCompressedImage m;
  m.header = read_header(r);
  m.format = r.string("format");
  m.size = r.sequence("data", 1);
  m.data = r.bytes("data", m.size);
  return m;
}

RosCameraInfo decode_camera_info(const std::uint8_t* data, std::size_t size, Serialization s) {
  CdrReader r(data, size, s);
  RosCameraInfo m;
  m.header = read_header(r);
  m.height = r.u32("height");
  m.width = r.u32("width");
  m.distortion_model = r.string("distortion_model");
  const std::uint32_t n = r.sequence("d", 8);
  for (std::uint32_t i = 0; i < n; ++i) m.d.push_back(r.f64("d"));
  for (double& v : m.k) v = r.f64("k");
  for (double& v : m.r) v = r.f64("r");
  for (double& v : m.p) v = r.f64("p");
  r.u32("binning_x");
  r.u32("binning_y");
  for (const char* f : {"roi.x_offset", "roi.y_offset", "roi.height", "roi.width"}) r.u32(f);
  r.u8("roi.do_rectify");
  return m;
}

RosOdometry decode_odometry(const std::uint8_t* data, std::size_t size, Serialization s) {
  CdrReader r(data, size, s);
  RosOdometry m;
  m.header = read_header(r);
  m.child_frame_id = r.string("child_frame_id");
  m.position = read_vector3(r, "pose.pose.position");
  m.orientation = read_quaternion(r, "pose.pose.orientation");
  for (int i = 0; i < 36; ++i) r.f64("pose.covariance");
  return m;
}

std::vector<RosTransform> decode_tf_message(const std::uint8_t* data, std::size_t size, Serialization s) {
  CdrReader r(data, size, s);
  // Each TransformStamped is at least 4 + 4 + 4 (stamp, frame_id) + 4 + 56 bytes.
  const std::uint32_t n = r.sequence("transforms", 72);
  std::vector<RosTransform> out(n);
  for (RosTransform& t : out) {
    t.header = read_header(r);
    t.child_frame_id = r.string("transforms.child_frame_id");
    t.translation = read_vector3(r, "transforms.transform.translation");
    t.rotation = read_quaternion(r, "transforms.transform.rotation");
  }
  return out;
}

bool is_type(const std::string& type, const char* package, const char* name) {
  if (type == "tf/tfMessage") return std::strcmp(package, "tf2_msgs") == 0 && std::strcmp(name, "TFMessage") == 0;
  return type == std::string(package) + "/msg/" + name || type == std::string(package) + "/" + name;
}

cv::Mat image_to_mat(const RosImage& m) {
  const std::string& e = m.encoding;
  int type = -1, code = -1;
  if (e == "mono8") {
    type = CV_8UC1;
  } else if (e == "bgr8" || e == "8UC3") {
    type = CV_8UC3;
  } else if (e == "rgb8") {
    type = CV_8UC3, code = cv::COLOR_RGB2BGR;
  } else if (e == "bgra8" || e == "8UC4") {
    type = CV_8UC4, code = cv::COLOR_BGRA2BGR;
  } else if (e == "rgba8") {
    type = CV_8UC4, code = cv::COLOR_RGBA2BGR;
  } else if (e == "bayer_rggb8") {  // OpenCV names a Bayer pattern by its second row
    type = CV_8UC1, code = cv::COLOR_BayerBG2BGR;
  } else if (e == "bayer_bggr8") {
    type = CV_8UC1, code = cv::COLOR_BayerRG2BGR;
  } else if (e == "bayer_gbrg8") {
    type = CV_8UC1, code = cv::COLOR_BayerGR2BGR;
  } else if (e == "bayer_grbg8") {
    type = CV_8UC1, code = cv::COLOR_BayerGB2BGR;
  } else if (e == "mono16" || e == "16UC1") {
    type = CV_16UC1;
  } else {
    throw RosMessageError("image encoding '" + e +
                          "' is not supported (rgb8, bgr8, rgba8, bgra8, mono8, bayer_rggb8, bayer_bggr8, "
                          "bayer_gbrg8, bayer_grbg8, mono16, 16UC1)");
  }
  if (m.width == 0 || m.height == 0 || m.width > 65536 || m.height > 65536)
    throw RosMessageError("image of " + std::to_string(m.width) + "x" + std::to_string(m.height) + " pixels");
  const std::size_t row = std::size_t(m.width) * CV_ELEM_SIZE(type);
  if (m.step < row || std::size_t(m.step) * m.height > m.size)
    throw RosMessageError("image " + std::to_string(m.width) + "x" + std::to_string(m.height) + " " + e + ": step " +
                          std::to_string(m.step) + " and " + std::to_string(m.size) +
                          " data bytes do not hold its rows (step >= " + std::to_string(row) +
                          ", data >= step x height)");
  const cv::Mat view(static_cast<int>(m.height), static_cast<int>(m.width), type, const_cast<std::uint8_t*>(m.data),
                     m.step);
  cv::Mat out;
  if (type == CV_16UC1) {
    cv::Mat wide = view;
    const bool host_little = [] {
      const std::uint16_t one = 1;
      return *reinterpret_cast<const std::uint8_t*>(&one) == 1;
    }();
    if (m.big_endian == host_little) {  // byte order differs from this machine's
      wide = view.clone();
      for (int y = 0; y < wide.rows; ++y)
        for (std::uint16_t& v : cv::Mat_<std::uint16_t>(wide.row(y)))
          v = static_cast<std::uint16_t>((v >> 8) | (v << 8));
    }
    // Depth-like data: scaled by this frame's maximum so the silhouette keeps its contrast.
    double max = 0;
    cv::minMaxLoc(wide, nullptr, &max);
    wide.convertTo(out, CV_8U, max > 0 ? 255.0 / max : 1.0);
  } else if (code >= 0) {
    cv::cvtColor(view, out, code);
  } else {
    out = view.clone();  // the message buffer goes with the next message
  }
  return out;
}

cv::Mat compressed_to_mat(const RosCompressedImage& m) {
  if (m.size == 0) throw RosMessageError("compressed image '" + m.format + "' with no data");
  const cv::Mat bytes(1, static_cast<int>(m.size), CV_8UC1, const_cast<std::uint8_t*>(m.data));
  cv::Mat out = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
  if (out.empty())
    throw RosMessageError("compressed image (format '" + m.format + "', " + std::to_string(m.size) +
                          " bytes) does not decode as JPEG or PNG");
  if (out.depth() == CV_16U) out.convertTo(out, CV_8U, 1.0 / 257);
  if (out.channels() == 4) cv::cvtColor(out, out, cv::COLOR_BGRA2BGR);
  return out;
}

CameraModel camera_model_of(const RosCameraInfo& info) {
  CameraModel c;
  Intrinsics& K = c.intrinsics;
  K.width = static_cast<int>(info.width);
  K.height = static_cast<int>(info.height);
  K.fx = info.k[0];
  K.fy = info.k[4];
  K.cx = info.k[2];
  K.cy = info.k[5];
  if (info.k[1] != 0) throw RosMessageError("k: skew " + std::to_string(info.k[1]) + " is not supported (must be 0)");
  try {
    c.distortion = make_distortion(info.distortion_model, info.d);
  } catch (const std::invalid_argument& e) {
    throw RosMessageError("distortion_model '" + info.distortion_model + "', d of " + std::to_string(info.d.size()) +
                          ": " + e.what());
  }
  if (const std::string problem = camera_model_problem(c); !problem.empty())
    throw RosMessageError("camera info: " + problem);
  return c;
}

template <typename T>
CdrWriter& CdrWriter::primitive(T v) {
  while ((bytes_.size() - 4) % sizeof(T)) bytes_.push_back(0);
  for (std::size_t i = 0; i < sizeof(T); ++i) bytes_.push_back(static_cast<std::uint8_t>(std::uint64_t(v) >> (8 * i)));
  return *this;
}

CdrWriter& CdrWriter::u8(std::uint8_t v) {
  bytes_.push_back(v);
  return *this;
}

CdrWriter& CdrWriter::f64(double v) {
  std::uint64_t bits;
  std::memcpy(&bits, &v, sizeof bits);
  return primitive(bits);
}

CdrWriter& CdrWriter::string(const std::string& s) {
  u32(static_cast<std::uint32_t>(s.size() + 1));
  bytes_.insert(bytes_.end(), s.begin(), s.end());
  bytes_.push_back(0);
  return *this;
}

CdrWriter& CdrWriter::bytes(const std::uint8_t* data, std::size_t n) {
  u32(static_cast<std::uint32_t>(n));
  bytes_.insert(bytes_.end(), data, data + n);
  return *this;
}

namespace {

void write_header(CdrWriter& w, const RosHeader& h) { w.i32(h.stamp.sec).u32(h.stamp.nanosec).string(h.frame_id); }
void write_vector3(CdrWriter& w, const Eigen::Vector3d& v) { w.f64(v.x()).f64(v.y()).f64(v.z()); }
void write_quaternion(CdrWriter& w, const Eigen::Quaterniond& q) { w.f64(q.x()).f64(q.y()).f64(q.z()).f64(q.w()); }

const char* kTime = "int32 sec\nuint32 nanosec\n";
const char* kHeader = "builtin_interfaces/Time stamp\nstring frame_id\n";
const char* kVector3 = "float64 x\nfloat64 y\nfloat64 z\n";
const char* kQuaternion = "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n";

std::string with_dependencies(const std::string& fields,
                              const std::vector<std::pair<const char*, const char*>>& dependencies) {
  std::string text = fields;
  for (const auto& [name, body] : dependencies) text += std::string(80, '=') + "\nMSG: " + name + "\n" + body;
  return text;
}

}  // namespace

std::vector<std::uint8_t> encode_image(const RosHeader& header, const cv::Mat& image) {
  if (image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3))
    throw RosMessageError("encode_image: an 8-bit grey or BGR image");
  const cv::Mat m = image.isContinuous() ? image : image.clone();
  CdrWriter w;
  write_header(w, header);
  w.u32(static_cast<std::uint32_t>(m.rows)).u32(static_cast<std::uint32_t>(m.cols));
  w.string(m.channels() == 1 ? "mono8" : "bgr8").u8(0).u32(static_cast<std::uint32_t>(m.cols * m.elemSize()));
  w.bytes(m.data, m.total() * m.elemSize());
  return w.data();
}

std::vector<std::uint8_t> encode_compressed_image(const RosHeader& header, const std::string& format,
                                                  const std::vector<std::uint8_t>& data) {
  CdrWriter w;
  write_header(w, header);
  w.string(format).bytes(data.data(), data.size());
  return w.data();
}

std::vector<std::uint8_t> encode_camera_info(const RosHeader& header, const CameraModel& camera) {
  const Intrinsics& K = camera.intrinsics;
  const Distortion& D = camera.distortion;
  CdrWriter w;
  write_header(w, header);
  w.u32(static_cast<std::uint32_t>(K.height)).u32(static_cast<std::uint32_t>(K.width)).string(to_string(D.model));
  const std::vector<double> coefficients = D.coefficients();
  w.u32(static_cast<std::uint32_t>(coefficients.size()));
  for (double d : coefficients) w.f64(d);
  for (double k : {K.fx, 0.0, K.cx, 0.0, K.fy, K.cy, 0.0, 0.0, 1.0}) w.f64(k);
  for (int i = 0; i < 9; ++i) w.f64(i % 4 == 0 ? 1.0 : 0.0);
  for (double p : {K.fx, 0.0, K.cx, 0.0, 0.0, K.fy, K.cy, 0.0, 0.0, 0.0, 1.0, 0.0}) w.f64(p);
  w.u32(0).u32(0);                      // binning
  w.u32(0).u32(0).u32(0).u32(0).u8(0);  // roi: the whole image
  return w.data();
}

std::vector<std::uint8_t> encode_tf_message(const std::vector<RosTransform>& transforms) {
  CdrWriter w;
  w.u32(static_cast<std::uint32_t>(transforms.size()));
  for (const RosTransform& t : transforms) {
    write_header(w, t.header);
    w.string(t.child_frame_id);
    write_vector3(w, t.translation);
    write_quaternion(w, t.rotation);
  }
  return w.data();
}

std::vector<std::uint8_t> encode_odometry(const RosOdometry& o) {
  CdrWriter w;
  write_header(w, o.header);
  w.string(o.child_frame_id);
  write_vector3(w, o.position);
  write_quaternion(w, o.orientation);
  for (int i = 0; i < 36; ++i) w.f64(0.0);
  for (int i = 0; i < 6 + 36; ++i) w.f64(0.0);  // the twist, not known here, and its covariance
  return w.data();
}

std::vector<std::uint8_t> encode_target_bearing(const RosHeader& header, double phi, double beta, double rho) {
  CdrWriter w;
  write_header(w, header);
  w.f64(phi).f64(beta).f64(rho);
  return w.data();
}

std::vector<std::uint8_t> encode_unicycle_command(const RosHeader& header, double v, double omega) {
  CdrWriter w;
  write_header(w, header);
  w.f64(v).f64(omega);
  return w.data();
}

std::string ros2msg_definition(const std::string& type) {
  const std::pair<const char*, const char*> header{"std_msgs/Header", kHeader}, time{"builtin_interfaces/Time", kTime},
      vector3{"geometry_msgs/Vector3", kVector3}, quaternion{"geometry_msgs/Quaternion", kQuaternion};
  if (is_type(type, "sensor_msgs", "Image"))
    return with_dependencies(
        "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\nuint32 step\n"
        "uint8[] data\n",
        {header, time});
  if (is_type(type, "sensor_msgs", "CompressedImage"))
    return with_dependencies("std_msgs/Header header\nstring format\nuint8[] data\n", {header, time});
  if (is_type(type, "sensor_msgs", "CameraInfo"))
    return with_dependencies(
        "std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\nfloat64[] d\nfloat64[9] k\n"
        "float64[9] r\nfloat64[12] p\nuint32 binning_x\nuint32 binning_y\nsensor_msgs/RegionOfInterest roi\n",
        {header,
         time,
         {"sensor_msgs/RegionOfInterest",
          "uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify\n"}});
  if (is_type(type, "tf2_msgs", "TFMessage"))
    return with_dependencies(
        "geometry_msgs/TransformStamped[] transforms\n",
        {{"geometry_msgs/TransformStamped",
          "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n"},
         header,
         time,
         {"geometry_msgs/Transform", "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n"},
         vector3,
         quaternion});
  if (is_type(type, "nav_msgs", "Odometry"))
    return with_dependencies(
        "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\n"
        "geometry_msgs/TwistWithCovariance twist\n",
        {header,
         time,
         {"geometry_msgs/PoseWithCovariance", "geometry_msgs/Pose pose\nfloat64[36] covariance\n"},
         {"geometry_msgs/Pose", "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n"},
         {"geometry_msgs/Point", kVector3},
         quaternion,
         {"geometry_msgs/TwistWithCovariance", "geometry_msgs/Twist twist\nfloat64[36] covariance\n"},
         {"geometry_msgs/Twist", "geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n"},
         vector3});
  if (is_type(type, "enclose_msgs", "TargetBearing"))
    return with_dependencies(
        "# The target's bearing phi [rad, world, CCW from x], half the angle it subtends beta [rad],\n"
        "# and the range to its centre rho [m], seen from the camera.\n"
        "std_msgs/Header header\nfloat64 phi\nfloat64 beta\nfloat64 rho\n",
        {header, time});
  if (is_type(type, "enclose_msgs", "UnicycleCommand"))
    return with_dependencies(
        "# The command a robot's law issued: forward speed v [m/s] and turn rate omega [rad/s].\n"
        "std_msgs/Header header\nfloat64 v\nfloat64 omega\n",
        {header, time});
  throw RosMessageError("no ros2msg definition for " + type);
}

}  // namespace enclose::io
