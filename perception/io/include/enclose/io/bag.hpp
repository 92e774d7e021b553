#pragma once
/// @file
/// Bags as footage: a ROS 2 bag (a rosbag2 folder, its metadata.yaml naming its .mcap or
/// .db3 files, a bare .mcap file or a bare .db3 (sqlite3 storage) file) or a ROS 1 bag (a
/// .bag file, format 2.0); the camera's images
/// (sensor_msgs/msg/Image or CompressedImage), its calibration (CameraInfo) and where it
/// looked (nav_msgs/msg/Odometry, or TF: tf2_msgs/msg/TFMessage on /tf and /tf_static,
/// interpolated to each image's stamp) turned into perception Frames. Messages are decoded
/// where they are CDR (ROS 2) or ROS 1's serialisation (a ROS 1 bag, or an MCAP channel
/// of message encoding "ros1"); the others are listed and passed over.
///
/// Time is each message's header.stamp, or its log time where the stamp is zero.
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "enclose/perception/image.hpp"
#include "enclose/io/frame_source.hpp"
#include "enclose/io/mcap.hpp"
#include "enclose/io/ros1_bag.hpp"
#include "enclose/io/ros_messages.hpp"

namespace enclose::io {

using perception::CameraModel;
using perception::CameraPose;
using perception::Frame;
using perception::ImageError;

/// One message of a bag; `data` is valid until the next call on the reader.
struct BagMessage {
  const std::string* topic = nullptr;
  const std::string* type = nullptr;      ///< "sensor_msgs/msg/Image" (ROS 1: "sensor_msgs/Image")
  const std::string* encoding = nullptr;  ///< "cdr", "ros1", or another (not decoded)
  std::int64_t log_time = 0;              ///< [ns]
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;
  std::string where;  ///< "FILE: byte N" or "FILE: message id N", for errors
};

struct BagTopic {
  std::string name, type, serialization_format;
  std::uint64_t count = 0;
};

/// Every message of a bag in storage order, across its files.
class BagReader {
 public:
  /// BagError naming the path when it is none of the four, or a metadata.yaml names a
  /// file that is missing, or a storage or compression this cannot read.
  explicit BagReader(const std::string& path);
  ~BagReader();
  BagReader(const BagReader&) = delete;
  BagReader& operator=(const BagReader&) = delete;
  /// The next message; false at the end. BagError naming the file and where.
  bool next(BagMessage& message);
  const std::string& path() const { return path_; }
  const std::string& storage() const { return storage_; }  ///< "mcap", "sqlite3" or "ros1"
  const std::vector<std::string>& files() const { return files_; }
  /// Truncated files and the like, so far.
  std::vector<std::string> warnings() const;
  /// Bytes of storage read so far (MCAP, ROS 1), for throughput figures.
  std::uint64_t bytes_read() const;
  /// MCAP Attachment and Metadata records met so far.
  std::uint64_t attachments() const;
  std::uint64_t metadata() const;
  /// A ROS 1 bag's types and their md5sums, from the connections read so far.
  std::map<std::string, std::string> md5sums() const;

 private:
  struct Sqlite;
  bool open_file(std::size_t index);
  std::string path_, storage_;
  std::vector<std::string> files_;
  std::size_t file_ = 0;
  std::unique_ptr<McapReader> mcap_;
  std::unique_ptr<Sqlite> sqlite_;
  std::unique_ptr<Ros1BagReader> ros1_;
  std::vector<std::string> done_warnings_;
  std::uint64_t done_bytes_ = 0, done_attachments_ = 0, done_metadata_ = 0;
  std::string topic_, type_, encoding_;  ///< the current message's, for sqlite3
};

/// What `enclose bag info` prints.
struct BagInfo {
  std::string path, storage;
  std::vector<std::string> files;
  std::vector<BagTopic> topics;  ///< by name
  std::uint64_t messages = 0;
  std::int64_t start_ns = 0, end_ns = 0;        ///< log times
  std::vector<std::string> compressions;        ///< MCAP chunk compressions seen
  std::uint64_t attachments = 0, metadata = 0;  ///< MCAP Attachment and Metadata records
  bool from_summary = false;  ///< answered by the files' summary sections (a ROS 1 bag's index), no pass over the data
  std::vector<std::string> warnings;
  // A ROS 1 bag's, as `rosbag info` prints them:
  std::map<std::string, std::string> md5sums;  ///< type -> md5sum
  std::uint32_t chunks = 0;
  std::map<std::string, std::uint32_t> chunk_compressions;  ///< "bz2" -> chunks (from the index)
  std::uint64_t compressed_bytes = 0, uncompressed_bytes = 0;
};
/// Uses every MCAP file's summary section, or a ROS 1 bag's index, where it has one, else
/// reads the bag through.
BagInfo bag_info(const std::string& path);

/// TF: every transform of /tf and /tf_static by (parent, child), looked up along the tree
/// and interpolated in time (translation linearly, rotation by slerp; static ones hold).
class TfBuffer {
 public:
  void add(const RosTransform& t, bool is_static);
  /// `target` frame's pose in `source` frame at `t_ns`; nullopt when the tree does not
  /// join them, or the time lies outside a moving link's records by more than
  /// `slack_ns`. `why` (optional) says what is missing.
  std::optional<Eigen::Isometry3d> lookup(const std::string& source, const std::string& target, std::int64_t t_ns,
                                          std::int64_t slack_ns, std::string* why = nullptr) const;
  bool empty() const { return parent_.empty(); }
  /// The root of `frame`'s tree (the frame that has no parent above it), or "" when
  /// `frame` has no parent: it is not in the tree, or is a root itself.
  std::string root_of(const std::string& frame) const;

 private:
  struct Link {
    std::vector<std::int64_t> t;
    std::vector<Eigen::Vector3d> translation;
    std::vector<Eigen::Quaterniond> rotation;
    bool is_static = false;
  };
  std::optional<Eigen::Isometry3d> link_at(const std::string& child, std::int64_t t_ns, std::int64_t slack_ns,
                                           std::string* why) const;
  std::map<std::string, std::string> parent_;  ///< child -> parent
  std::map<std::string, Link> links_;          ///< by child
};

struct BagFootageOptions {
  std::string image_topic;        ///< "": the bag's only image topic
  std::string camera_info_topic;  ///< "": the image topic's sibling camera_info, or the only one
  std::string odom_topic;         ///< heading (and position) from Odometry
  /// TF: the camera's optical frame (z forward, x right, y down; "" = the images'
  /// header.frame_id) in `tf_world`; its optical axis gives yaw and tilt. With `tf_world`
  /// empty, a bag whose /tf or /tf_static holds the camera's frame gives its pose in the
  /// root of that frame's tree (TF by default); `tf_world` "none" ignores TF.
  std::string tf_world, tf_camera;
};

/// The images of one topic as Frames (8-bit grey or BGR), in order, each with its stamp
/// and, given odometry or TF, the camera's pose. An MCAP bag whose files all have summary
/// sections is read once (its topics from the summaries; each image waits until the
/// messages of the second after it are read, for the transforms around its stamp);
/// other bags are read twice (a first pass for the topics, calibration, odometry and TF).
class BagFrameSource final : public FrameSource {
 public:
  /// Reads the bag once for its topics, the camera info, odometry and TF; BagError (a
  /// one-line message naming the bag and the topic) for a missing or ambiguous topic.
  BagFrameSource(const std::string& path, const BagFootageOptions& options);
  ~BagFrameSource() override;
  /// ImageError naming the bag, the topic and the message for an image that does not
  /// decode, is of another size than the first (or than the camera info), or whose stamp
  /// goes back in time; BagError for a corrupt bag record.
  bool next(Frame& frame) override;
  cv::Size size() const override { return size_; }
  std::optional<std::size_t> frame_count() const override { return images_; }
  std::string name() const override { return path_ + " " + image_topic_; }

  const std::string& image_topic() const { return image_topic_; }
  /// From the camera info topic (its first message), when the bag has one.
  const std::optional<CameraModel>& camera_info() const { return camera_info_; }
  const std::string& camera_info_topic() const { return camera_info_topic_; }
  std::vector<std::string> warnings() const;
  /// Where the frames' camera poses come from, in words ("TF: camera_optical in odom, the
  /// root of its tree", "odometry /odom", ...), or "" when no frame had one.
  std::string pose_source() const;
  /// Bytes of storage read so far (for throughput figures).
  std::uint64_t bytes_read() const { return reader_->bytes_read(); }

 private:
  bool pose_at(std::int64_t t_ns, const std::string& frame_id, CameraPose& pose);
  /// A message into the calibrations, odometry or TF, or (not `inventory`) the image queue.
  void absorb(const BagMessage& m, bool inventory);
  /// One more message of the single pass; false at the end or at a bad record (kept).
  bool read_one();
  /// The constructor's steps: the image topic (--image-topic, else the only one), its
  /// calibration's (--camera-info-topic, else the image topic's sibling, else the only
  /// one), then the calibration and the image size from the first messages.
  void choose_image_topic(std::map<std::string, BagTopic>& topics, const std::vector<std::string>& image_topics);
  void choose_camera_info_topic(const std::vector<std::string>& info_topics);
  void read_calibration_and_size();
  /// `owner` (optional) holds `data`: a raw bgr8 or mono8 image then shares it, uncopied.
  bool emit(const std::uint8_t* data, std::size_t size, std::int64_t log_time, const std::string& where, Frame& frame,
            const cv::Mat* owner = nullptr);
  struct Queued {
    cv::Mat data;  ///< the message, 1 x size bytes
    std::int64_t log_time = 0;
    std::string where;
  };

  std::string path_;
  BagFootageOptions options_;
  std::string image_topic_, image_type_, camera_info_topic_;
  bool compressed_ = false;
  Serialization image_serialization_ = Serialization::cdr;  ///< the image topic's (checked when opened)
  std::size_t images_ = 0, index_ = 0;
  cv::Size size_;
  std::optional<CameraModel> camera_info_;
  std::vector<std::pair<std::int64_t, RosOdometry>> odometry_;
  TfBuffer tf_;
  bool has_tf_ = false;  ///< the bag holds transforms (/tf, /tf_static)
  std::string tf_used_;  ///< "CAMERA in WORLD" of the last frame TF placed
  std::unique_ptr<BagReader> reader_;
  std::int64_t last_stamp_ = INT64_MIN;
  bool streaming_ = false, end_ = false;
  std::deque<Queued> queue_;
  std::map<std::string, RosCameraInfo> infos_;  ///< the first message of each CameraInfo topic
  std::map<std::string, std::vector<std::uint8_t>> first_image_;
  std::optional<std::string> deferred_;
  std::int64_t last_log_ = INT64_MIN;
};

/// True for what BagReader opens: a folder holding metadata.yaml, or a .mcap / .db3 / .bag file.
bool is_bag(const std::string& path);

}  // namespace enclose::io
