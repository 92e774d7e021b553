#pragma once
/// @file
/// MCAP, the container of ROS 2 bags since Iron, read from its public specification
/// (mcap.dev/spec, format version 0): the records of the data section in file order,
/// chunked or not, chunks uncompressed, zstd or lz4 (frame format), every CRC the file
/// carries checked (each chunk's records, the data section, the summary section).
///
/// Reading is one linear pass over the data section (what replay needs: every message,
/// in the order it was written); the summary section, when the file has one, answers
/// `bag info` without that pass (its Statistics, Schema and Channel records). A file cut
/// short mid-record is read up to its last whole record, and warnings() says where it ends.
#include <cstdint>
#include <cstdio>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "enclose/io/byte_buffer.hpp"

namespace enclose::io {

/// A bag that cannot be read on: the message names the file and where (byte offset,
/// record, topic) and the rule broken.
class BagError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A bag that cannot be written (a full disk, a failed fsync or close): a runtime
/// failure, where a BagError of reading is bad input.
class BagWriteError : public BagError {
 public:
  using BagError::BagError;
};

struct McapSchema {
  std::uint16_t id = 0;
  std::string name;      ///< "sensor_msgs/msg/Image"
  std::string encoding;  ///< "ros2msg", "ros2idl", ...
  std::string data;      ///< the definition text
};

struct McapChannel {
  std::uint16_t id = 0;
  std::uint16_t schema_id = 0;  ///< 0: no schema
  std::string topic;
  std::string message_encoding;  ///< "cdr" for ROS 2
};

/// One message; `data` points into the reader's buffer, valid until the next call.
struct McapMessage {
  std::uint16_t channel_id = 0;
  std::uint32_t sequence = 0;
  std::uint64_t log_time = 0, publish_time = 0;  ///< [ns]
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;
  std::uint64_t offset = 0;  ///< byte offset of its record in the file (or of the chunk holding it)
};

/// What the summary section says, when the file has one.
struct McapSummary {
  bool has_statistics = false;
  std::uint64_t message_count = 0;
  std::uint64_t message_start_time = 0, message_end_time = 0;  ///< [ns]
  std::uint32_t chunk_count = 0;
  std::uint32_t attachment_count = 0, metadata_count = 0;
  std::map<std::uint16_t, std::uint64_t> channel_message_counts;
  std::map<std::uint16_t, McapSchema> schemas;
  std::map<std::uint16_t, McapChannel> channels;
  std::vector<std::string> compressions;  ///< of the chunks its Chunk Index records list
};

class McapReader {
 public:
  /// Opens `path` and reads its magic and Header record; BagError naming the file when it
  /// is not an MCAP file.
  explicit McapReader(const std::string& path);
  ~McapReader();
  McapReader(const McapReader&) = delete;
  McapReader& operator=(const McapReader&) = delete;

  /// The next message in file order; false at the end of the data section (or where a
  /// truncated file stops, with a warning). BagError naming the file and the byte offset
  /// for a bad record, a CRC mismatch, an unknown compression, a message on a channel
  /// never defined.
  bool next(McapMessage& message);
  /// The summary section, read through the footer without a pass over the data; nullopt
  /// when the file has none (or is cut short). BagError when it is present but corrupt.
  std::optional<McapSummary> summary();

  const std::map<std::uint16_t, McapSchema>& schemas() const { return schemas_; }
  const std::map<std::uint16_t, McapChannel>& channels() const { return channels_; }
  /// The schema of a channel (nullptr when it has none).
  const McapSchema* schema_of(const McapChannel& channel) const;
  const std::string& profile() const { return profile_; }
  const std::string& library() const { return library_; }
  const std::string& path() const { return path_; }
  std::uint64_t file_size() const { return file_size_; }
  /// Bytes of the file read so far (for throughput figures).
  std::uint64_t bytes_read() const { return pos_; }
  const std::vector<std::string>& warnings() const { return warnings_; }
  /// Attachment and Metadata records met so far (skipped, counted).
  std::uint64_t attachments() const { return attachments_; }
  std::uint64_t metadata() const { return metadata_; }

 private:
  struct Chunk;
  [[noreturn]] void fail(std::uint64_t offset, const std::string& what) const;
  void read_exact(void* into, std::size_t n);
  /// A record of the data section or of a chunk that is not a message: schemas and
  /// channels are kept, the rest skipped.
  void take_definition(std::uint8_t opcode, const std::uint8_t* body, std::uint64_t size, std::uint64_t offset);
  void open_chunk(const std::vector<std::uint8_t>& body, std::uint64_t offset);
  void check_declared_size(const std::string& compression, const std::uint8_t* records, std::size_t records_size,
                           std::uint64_t uncompressed_size, std::uint64_t offset) const;
  /// A Message record's fields; `offset` is where errors say it is.
  void read_message(const std::uint8_t* body, std::size_t size, std::uint64_t offset, McapMessage& m);

  std::string path_;
  std::FILE* file_ = nullptr;
  std::uint64_t file_size_ = 0;
  std::uint64_t pos_ = 0;  ///< next byte of the file to read
  std::uint32_t data_crc_ = 0;
  bool ended_ = false;
  std::string profile_, library_;
  std::map<std::uint16_t, McapSchema> schemas_;
  std::map<std::uint16_t, McapChannel> channels_;
  std::vector<std::uint8_t> record_;  ///< the current top-level record's body
  ByteBuffer chunk_;                  ///< the current chunk's records, uncompressed
  std::size_t chunk_pos_ = 0;
  std::uint64_t chunk_offset_ = 0;
  bool in_chunk_ = false;
  std::vector<std::string> warnings_;
  std::uint64_t attachments_ = 0, metadata_ = 0;
};

/// Writes an MCAP file: Header (profile "ros2"), Schema and Channel records as they are
/// added, messages in zstd chunks (each with its CRC and Message Index records), then
/// Data End with the data section's CRC and a summary section (the schemas, channels,
/// Statistics and a Chunk Index per chunk) with its CRC, so that indexed readers
/// (Foxglove, `ros2 bag play` through rosbag2_storage_mcap) seek in it and linear ones
/// stream it. Messages must come in log-time order per channel.
class McapWriter {
 public:
  /// BagError naming the file when it cannot be created.
  explicit McapWriter(const std::string& path, std::size_t chunk_bytes = 4 << 20, int zstd_level = 3);
  ~McapWriter();  ///< close(), errors swallowed
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;
  std::uint16_t add_schema(const std::string& name, const std::string& encoding, const std::string& data);
  std::uint16_t add_channel(const std::string& topic, std::uint16_t schema_id, const std::string& message_encoding);
  /// BagError naming the file on a failed write (a full disk).
  void write(std::uint16_t channel, std::uint64_t log_time, const std::uint8_t* data, std::size_t size);
  /// Writes the last chunk, Data End, the summary and the footer. Idempotent.
  void close();

 private:
  struct ChunkIndex;
  void put(const std::vector<std::uint8_t>& bytes, bool data_section);
  void flush_chunk();
  std::string path_;
  std::FILE* file_ = nullptr;
  std::size_t chunk_bytes_;
  int level_;
  std::uint64_t pos_ = 0;
  std::uint32_t data_crc_ = 0;
  std::vector<std::uint8_t> chunk_;  ///< records of the open chunk
  std::uint64_t chunk_start_ = 0, chunk_end_ = 0;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>>
      chunk_index_;  ///< channel -> (time, offset)
  std::vector<std::vector<std::uint8_t>> schema_records_, channel_records_, chunk_indexes_;
  std::map<std::uint16_t, std::uint64_t> counts_;
  std::map<std::uint16_t, std::uint32_t> sequence_;
  std::uint64_t messages_ = 0, first_time_ = 0, last_time_ = 0;
  std::uint16_t next_schema_ = 1, next_channel_ = 0;
  std::uint32_t chunks_ = 0;
  bool closed_ = false;
};

/// CRC-32 (ISO-HDLC, zlib's) as MCAP uses it.
std::uint32_t mcap_crc32(std::uint32_t crc, const void* data, std::size_t size);

}  // namespace enclose::io
