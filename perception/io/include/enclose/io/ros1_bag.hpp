#pragma once
/// @file
/// ROS 1 bags, format 2.0 (wiki.ros.org/Bags/Format/2.0), read from the specification:
/// the magic line, then records of a header (fields `name=value`, `op` the record's kind)
/// and a data block. The bag header (op 3) gives the index position; chunks (op 5,
/// uncompressed, bz2 or lz4: roslz4 writes LZ4's frame format) hold connection (op 7) and
/// message (op 2) records; each chunk is followed by its index data (op 4), and the index
/// section at the end repeats the connections and gives a chunk info (op 6) per chunk.
///
/// Reading is one linear pass over the chunks, in the order they were written (what
/// replay needs). The index section, where the bag has one, answers `bag info` without
/// decompressing a chunk (its connections and the chunk infos' per-connection counts). A
/// bag without one (a recorder killed before it closed the bag: index_pos 0), or cut
/// short mid-record, is read by the same pass up to its last whole record, and warnings()
/// says where it ends.
#include <cstdint>
#include <cstdio>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "enclose/io/byte_buffer.hpp"
#include "enclose/io/mcap.hpp"  // BagError

namespace enclose::io {

/// A connection record's header: one topic as one publisher wrote it.
struct Ros1Connection {
  std::uint32_t id = 0;
  std::string topic;
  std::string type;                ///< "sensor_msgs/Image"
  std::string md5sum;              ///< of the message definition's canonical text
  std::string message_definition;  ///< the .msg text and its dependencies
  std::string callerid;
  bool latching = false;
};

struct Ros1Message {
  std::uint32_t connection = 0;
  std::int64_t time = 0;  ///< [ns] the time the recorder received it
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;
  std::uint64_t offset = 0;  ///< byte offset of its record (of its chunk, when chunked)
};

/// The index section: what `rosbag info` prints, without a pass over the chunks.
struct Ros1Index {
  std::map<std::uint32_t, Ros1Connection> connections;
  std::map<std::uint32_t, std::uint64_t> counts;  ///< messages per connection
  std::uint64_t messages = 0;
  std::int64_t start = 0, end = 0;  ///< [ns] the chunks' first and last message times
  std::uint32_t chunks = 0;
  std::map<std::string, std::uint32_t> chunk_compressions;     ///< "bz2" -> chunks
  std::uint64_t compressed_bytes = 0, uncompressed_bytes = 0;  ///< of the chunks' data
};

class Ros1BagReader {
 public:
  /// Opens `path` and reads its magic line and bag header; BagError naming the file when
  /// it is not a ROS 1 bag of format 2.0 (format 1.2 is named as such).
  explicit Ros1BagReader(const std::string& path);
  ~Ros1BagReader();
  Ros1BagReader(const Ros1BagReader&) = delete;
  Ros1BagReader& operator=(const Ros1BagReader&) = delete;

  /// The next message in file order; false at the end (or where a bag cut short stops,
  /// with a warning). BagError naming the file and the byte offset for a chunk of an
  /// unknown compression or that does not decompress, a record without its fields, a
  /// message on a connection never defined, or a connection whose header lacks its
  /// type, md5sum or message definition or gives a decoded type another layout's md5sum.
  bool next(Ros1Message& message);
  /// The index section (connections and chunk infos), read through index_pos; nullopt when
  /// the bag has none (index_pos 0, or past the end of a bag cut short). BagError when it
  /// is there but corrupt.
  std::optional<Ros1Index> index();

  const std::map<std::uint32_t, Ros1Connection>& connections() const { return connections_; }
  const std::string& path() const { return path_; }
  std::uint64_t file_size() const { return file_size_; }
  std::uint64_t bytes_read() const { return pos_; }
  const std::vector<std::string>& warnings() const { return warnings_; }

 private:
  struct Record;
  [[noreturn]] void fail(std::uint64_t offset, const std::string& what) const;
  /// The next top-level record, its data read into `data_`; false at the end of the file
  /// or where it is cut short (a warning then).
  bool read_record(Record& record);
  void open_chunk(const Record& chunk);
  /// A connection record's fields, kept.
  void take_connection(const Record& record);
  /// At a connection's first message: its header names a type, md5sum and definition, and
  /// a type this project decodes has the md5sum of that layout. BagError otherwise.
  void check_connection(const Ros1Connection& connection);

  std::string path_;
  std::FILE* file_ = nullptr;
  std::uint64_t file_size_ = 0;
  std::uint64_t pos_ = 0;  ///< next byte of the file to read
  std::uint64_t index_pos_ = 0;
  bool ended_ = false;
  std::map<std::uint32_t, Ros1Connection> connections_;
  std::set<std::uint32_t> checked_;   ///< connections whose first message has been read
  std::vector<std::uint8_t> header_;  ///< the current top-level record's header
  ByteBuffer data_;                   ///< and its data (grown, never shrunk)
  ByteBuffer chunk_;                  ///< the current chunk's records, uncompressed
  std::size_t chunk_pos_ = 0;
  std::uint64_t chunk_offset_ = 0;
  bool in_chunk_ = false;
  std::vector<std::string> warnings_;
};

/// The md5sum of the ROS 1 layout this project decodes for `type` (sensor_msgs/Image,
/// CompressedImage, CameraInfo, nav_msgs/Odometry, tf2_msgs/TFMessage and tf/tfMessage),
/// or "" for a type it does not decode.
std::string ros1_md5sum(const std::string& type);

/// True for a file whose first bytes are the ROS 1 bag magic line "#ROSBAG V".
bool is_ros1_bag_file(const std::string& path);

}  // namespace enclose::io
