#include "enclose/io/ros1_bag.hpp"

#include <algorithm>
#include <cerrno>
#include <cstring>

#include <sys/types.h>

#include "chunk_compression.hpp"
#include "enclose/config/input_checks.hpp"

namespace enclose::io {
namespace {

constexpr char kMagic[] = "#ROSBAG V2.0\n";
constexpr std::size_t kMagicSize = sizeof kMagic - 1;
enum Op : std::uint8_t {
  kMessageData = 0x02,
  kBagHeader = 0x03,
  kIndexData = 0x04,
  kChunk = 0x05,
  kChunkInfo = 0x06,
  kConnection = 0x07,
};
// A record's header or a chunk beyond this is taken as corrupt, not allocated (rosbag's
// chunks are 768 KiB by default; a header holds a few short fields).
constexpr std::uint32_t kMaxHeader = 1u << 20;
constexpr std::uint64_t kMaxChunk = 1ull << 30;

std::uint32_t u32_at(const std::uint8_t* p) {
  return std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 | std::uint32_t(p[2]) << 16 | std::uint32_t(p[3]) << 24;
}
std::uint64_t u64_at(const std::uint8_t* p) { return u32_at(p) | std::uint64_t(u32_at(p + 4)) << 32; }
/// A ROS 1 time (uint32 secs, then uint32 nsecs) in nanoseconds.
std::int64_t time_at(const std::uint8_t* p) { return std::int64_t(u32_at(p)) * 1000000000 + u32_at(p + 4); }

/// The `name=value` fields of a record header or a connection header, in place. A field
/// whose length runs past the header, or without '=', is an error naming it.
class HeaderFields {
 public:
  HeaderFields(const std::uint8_t* p, std::size_t n) {
    std::size_t at = 0;
    while (at < n) {
      if (n - at < 4) throw std::out_of_range("a header field's length is cut off");
      const std::uint32_t len = u32_at(p + at);
      at += 4;
      if (len > n - at)
        throw std::out_of_range("a header field of " + std::to_string(len) + " bytes runs past the header's " +
                                std::to_string(n) + "");
      const auto* f = reinterpret_cast<const char*>(p + at);
      const void* eq = std::memchr(f, '=', len);
      if (!eq) throw std::out_of_range("a header field without '=' (" + config::printable(std::string(f, len)) + ")");
      const std::size_t name = static_cast<std::size_t>(static_cast<const char*>(eq) - f);
      fields_.push_back({std::string(f, name), p + at + name + 1, len - name - 1});
      at += len;
    }
  }
  const std::uint8_t* find(const char* name, std::size_t& size) const {
    for (const Field& f : fields_)
      if (f.name == name) {
        size = f.size;
        return f.value;
      }
    return nullptr;
  }
  template <std::size_t N>
  const std::uint8_t* fixed(const char* name) const {
    std::size_t n = 0;
    const std::uint8_t* v = find(name, n);
    if (!v) throw std::out_of_range(std::string("no '") + name + "' field");
    if (n != N)
      throw std::out_of_range(std::string("field '") + name + "' of " + std::to_string(n) + " bytes, not " +
                              std::to_string(N));
    return v;
  }
  std::uint8_t op() const { return *fixed<1>("op"); }
  std::uint32_t u32(const char* name) const { return u32_at(fixed<4>(name)); }
  std::uint64_t u64(const char* name) const { return u64_at(fixed<8>(name)); }
  std::int64_t time(const char* name) const { return time_at(fixed<8>(name)); }
  std::string text(const char* name, bool required = true) const {
    std::size_t n = 0;
    const std::uint8_t* v = find(name, n);
    if (!v && required) throw std::out_of_range(std::string("no '") + name + "' field");
    return v ? std::string(reinterpret_cast<const char*>(v), n) : std::string();
  }

 private:
  struct Field {
    std::string name;
    const std::uint8_t* value;
    std::size_t size;
  };
  std::vector<Field> fields_;
};

/// A record's op and, for a message, its two other fields, found without building the
/// field list: a chunk holds thousands of messages and only `conn` and `time` matter.
bool message_fields(const std::uint8_t* p, std::size_t n, std::uint8_t& op, std::uint32_t& conn, std::int64_t& time) {
  bool have_op = false, have_conn = false, have_time = false;
  op = 0;
  for (std::size_t at = 0; at < n;) {
    if (n - at < 4) return false;
    const std::uint32_t len = u32_at(p + at);
    at += 4;
    if (len > n - at) return false;
    const auto* f = reinterpret_cast<const char*>(p + at);
    if (len == 4 && std::memcmp(f, "op=", 3) == 0) {
      have_op = true;
      op = p[at + 3];
    } else if (len == 9 && std::memcmp(f, "conn=", 5) == 0) {
      have_conn = true;
      conn = u32_at(p + at + 5);
    } else if (len == 13 && std::memcmp(f, "time=", 5) == 0) {
      have_time = true;
      time = time_at(p + at + 5);
    }
    at += len;
  }
  return have_op && (op != kMessageData || (have_conn && have_time));
}

/// The md5 of an empty definition (std_msgs/Empty's): the one type whose connection
/// header may carry an empty message_definition.
constexpr const char* kEmptyMd5 = "d41d8cd98f00b204e9800998ecf8427e";

}  // namespace

struct Ros1BagReader::Record {
  std::uint64_t offset = 0;
  const std::uint8_t* header = nullptr;
  std::size_t header_size = 0;
  const std::uint8_t* data = nullptr;
  std::size_t data_size = 0;
};

std::string ros1_md5sum(const std::string& type) {
  // The md5sums genmsg computes from each definition (and what rosbag records): a bag
  // whose connection gives another md5sum for the type has another layout.
  static const std::map<std::string, std::string> known = {
      {"sensor_msgs/Image", "060021388200f6f0f447d0fcd9c64743"},
      {"sensor_msgs/CompressedImage", "8f7a12909da2c9d3332d540a0977563f"},
      {"sensor_msgs/CameraInfo", "c9a58c1b0b154e0e6da7578cb991d214"},
      {"nav_msgs/Odometry", "cd5e73d190d741a2f92e81eda573aca7"},
      {"tf2_msgs/TFMessage", "94810edda583a504dfda3829e70d7eec"},
      {"tf/tfMessage", "94810edda583a504dfda3829e70d7eec"},
  };
  auto it = known.find(type);
  return it == known.end() ? "" : it->second;
}

bool is_ros1_bag_file(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return false;
  char head[9] = {};
  const bool yes = std::fread(head, 1, 9, f) == 9 && std::memcmp(head, "#ROSBAG V", 9) == 0;
  std::fclose(f);
  return yes;
}

Ros1BagReader::Ros1BagReader(const std::string& path) : path_(path) {
  file_ = std::fopen(path.c_str(), "rb");
  if (!file_) throw BagError(path + ": cannot open (" + std::strerror(errno) + ")");
  fseeko(file_, 0, SEEK_END);
  file_size_ = static_cast<std::uint64_t>(std::max<off_t>(0, ftello(file_)));
  fseeko(file_, 0, SEEK_SET);
  char magic[kMagicSize] = {};
  const std::size_t got = std::fread(magic, 1, kMagicSize, file_);
  pos_ = got;
  if (got < 9 || std::memcmp(magic, "#ROSBAG V", 9) != 0) {
    std::fclose(file_);
    throw BagError(path + ": not a ROS 1 bag (it does not begin with \"#ROSBAG V2.0\")");
  }
  if (got < kMagicSize || std::memcmp(magic, kMagic, kMagicSize) != 0) {
    const std::string version = config::printable(std::string(magic + 9, std::min<std::size_t>(got - 9, 3)));
    std::fclose(file_);
    throw BagError(path + ": ROS 1 bag format " + version +
                   " is not read, only 2.0 (`rosbag fix` converts older bags)");
  }
  Record r;
  if (!read_record(r)) {
    std::fclose(file_);
    throw BagError(path + ": byte 13: the bag header record is cut short");
  }
  try {
    const HeaderFields f(r.header, r.header_size);
    if (f.op() != kBagHeader)
      fail(r.offset, "the first record is not the bag header (op " + std::to_string(f.op()) + ")");
    if (!f.text("encryptor", false).empty())
      fail(r.offset, "the bag is encrypted (" + config::printable(f.text("encryptor", false)) + "): not read");
    index_pos_ = f.u64("index_pos");
  } catch (const std::out_of_range& e) {
    std::fclose(file_);
    throw BagError(path + ": byte " + std::to_string(r.offset) + ": bag header: " + e.what());
  } catch (...) {
    std::fclose(file_);
    throw;
  }
  if (index_pos_ == 0)
    warnings_.push_back(path +
                        ": no index (index_pos 0: the recorder did not close the bag); read by a pass "
                        "over its chunks");
  else if (index_pos_ >= file_size_)
    warnings_.push_back(path + ": its index (byte " + std::to_string(index_pos_) + ") lies past the end (" +
                        std::to_string(file_size_) + " bytes: cut short); read by a pass over its chunks");
}

Ros1BagReader::~Ros1BagReader() {
  if (file_) std::fclose(file_);
}

void Ros1BagReader::fail(std::uint64_t offset, const std::string& what) const {
  throw BagError(path_ + ": byte " + std::to_string(offset) + ": " + what);
}

bool Ros1BagReader::read_record(Record& r) {
  r.offset = pos_;
  const std::uint64_t left = file_size_ - std::min(pos_, file_size_);
  if (left == 0) return false;
  auto cut = [&](const std::string& what) {
    warnings_.push_back(path_ + ": cut short at byte " + std::to_string(r.offset) + " (" + what + ", " +
                        std::to_string(left) + " bytes left); the records before it are read");
    pos_ = file_size_;
    return false;
  };
  std::uint8_t len[4];
  if (left < 4 || std::fread(len, 1, 4, file_) != 4) return cut("a record's header length");
  const std::uint32_t header_size = u32_at(len);
  if (header_size > kMaxHeader)
    fail(r.offset, "record header of " + std::to_string(header_size) + " bytes (more than 1 MiB: corrupt?)");
  if (header_size > left - 4) return cut("a record header");
  header_.resize(header_size);
  if (header_size && std::fread(header_.data(), 1, header_size, file_) != header_size) return cut("a record header");
  if (left - 4 - header_size < 4 || std::fread(len, 1, 4, file_) != 4) return cut("a record's data length");
  const std::uint32_t data_size = u32_at(len);
  if (data_size > left - 8 - header_size) return cut("a record's data");
  if (data_size > data_.size()) data_.resize(data_size);
  if (data_size && std::fread(data_.data(), 1, data_size, file_) != data_size) return cut("a record's data");
  pos_ += 8 + std::uint64_t(header_size) + data_size;
  r.header = header_.data(), r.header_size = header_size;
  r.data = data_.data(), r.data_size = data_size;
  return true;
}

void Ros1BagReader::take_connection(const Record& r) {
  try {
    const HeaderFields rec(r.header, r.header_size);
    Ros1Connection c;
    c.id = rec.u32("conn");
    c.topic = rec.text("topic");
    const HeaderFields f(r.data, r.data_size);
    c.type = f.text("type", false);
    c.md5sum = f.text("md5sum", false);
    c.message_definition = f.text("message_definition", false);
    c.callerid = f.text("callerid", false);
    c.latching = f.text("latching", false) == "1";
    connections_[c.id] = std::move(c);
  } catch (const std::out_of_range& e) { fail(r.offset, std::string("connection record: ") + e.what()); }
}

void Ros1BagReader::open_chunk(const Record& r) {
  std::string compression;
  std::uint64_t size = 0;
  try {
    const HeaderFields f(r.header, r.header_size);
    compression = f.text("compression");
    size = f.u32("size");
  } catch (const std::out_of_range& e) { fail(r.offset, std::string("chunk record: ") + e.what()); }
  if (size > kMaxChunk)
    fail(r.offset, "chunk declares " + std::to_string(size) + " bytes uncompressed (more than 1 GiB: corrupt?)");
  if (compression == "none") {
    if (r.data_size != size)
      fail(r.offset,
           "uncompressed chunk holds " + std::to_string(r.data_size) + " bytes but declares " + std::to_string(size));
    // The records are the data as read: the buffers trade places (no copy of the chunk).
    chunk_.swap(data_);
    chunk_.resize(r.data_size);
  } else if (compression == "bz2" || compression == "lz4") {
    std::string why = detail::check_declared_size(compression, r.data, r.data_size, size);
    if (why.empty()) why = detail::decompress(compression, r.data, r.data_size, static_cast<std::size_t>(size), chunk_);
    if (!why.empty()) fail(r.offset, why);
  } else {
    fail(r.offset,
         "chunk compression '" + config::printable(compression) + "' is not one ROS 1 bags use (none, bz2, lz4)");
  }
  chunk_pos_ = 0;
  chunk_offset_ = r.offset;
  in_chunk_ = true;
}

void Ros1BagReader::check_connection(const Ros1Connection& conn) {
  if (conn.type.empty() || conn.md5sum.empty() || (conn.message_definition.empty() && conn.md5sum != kEmptyMd5))
    fail(chunk_offset_, "connection " + std::to_string(conn.id) + " (topic " + config::printable(conn.topic) +
                            ") has no " +
                            (conn.type.empty()     ? "type"
                             : conn.md5sum.empty() ? "md5sum"
                                                   : "message definition") +
                            " in its header: its messages cannot be checked against a layout");
  // A type this decodes must have the layout it decodes: genmsg's md5sum of its
  // definition says so (a bag of another ROS's sensor_msgs would not).
  if (const std::string md5 = ros1_md5sum(conn.type); !md5.empty() && md5 != conn.md5sum)
    fail(chunk_offset_, "topic " + config::printable(conn.topic) + ": type " + conn.type + " with md5sum " +
                            config::printable(conn.md5sum) + ", not the layout this decodes (" + md5 + ")");
  checked_.insert(conn.id);
}

bool Ros1BagReader::next(Ros1Message& m) {
  for (;;) {
    if (in_chunk_) {
      if (chunk_pos_ == chunk_.size()) {
        in_chunk_ = false;
        continue;
      }
      const std::uint8_t* p = chunk_.data() + chunk_pos_;
      const std::size_t left = chunk_.size() - chunk_pos_;
      // Where a corrupt record sits, in words only when one is met (not per message).
      const std::size_t record_at = chunk_pos_;
      auto corrupt = [&](const std::string& what) {
        fail(chunk_offset_, "chunk at byte " + std::to_string(chunk_offset_) + ", its byte " +
                                std::to_string(record_at) + ": " + what);
      };
      if (left < 4) corrupt("a record's header length is cut off (corrupt chunk)");
      const std::uint32_t hn = u32_at(p);
      if (hn > left - 4 || left - 4 - hn < 4) corrupt("a record runs past the chunk (corrupt)");
      const std::uint32_t dn = u32_at(p + 4 + hn);
      if (dn > left - 8 - hn) corrupt("a record's data runs past the chunk (corrupt)");
      Record inner{chunk_offset_, p + 4, hn, p + 8 + hn, dn};
      chunk_pos_ += 8 + std::size_t(hn) + dn;
      std::uint8_t op = 0;
      if (!message_fields(inner.header, hn, op, m.connection, m.time))
        corrupt("a record header without its op, conn or time field (corrupt)");
      if (op != kMessageData) {
        try {
          HeaderFields(inner.header, hn);  // every field well formed, as a message's are found
        } catch (const std::out_of_range& e) { corrupt(std::string("record header: ") + e.what()); }
        if (op == kConnection) take_connection(inner);
        continue;  // index data inside a chunk: nothing a reader needs
      }
      auto c = connections_.find(m.connection);
      if (c == connections_.end())
        corrupt("a message on connection " + std::to_string(m.connection) +
                ", which no connection record before it defines");
      if (!checked_.count(m.connection)) check_connection(c->second);
      m.data = inner.data;
      m.size = inner.data_size;
      m.offset = chunk_offset_;
      return true;
    }
    if (ended_) return false;
    Record r;
    if (!read_record(r)) {
      ended_ = true;
      return false;
    }
    std::uint8_t op = 0;
    try {
      op = HeaderFields(r.header, r.header_size).op();
    } catch (const std::out_of_range& e) { fail(r.offset, std::string("record header: ") + e.what()); }
    if (op == kChunk) {
      open_chunk(r);
    } else if (op == kConnection) {
      take_connection(r);
    } else if (op == kMessageData) {
      // Format 2.0 puts messages in chunks; a top-level one is read as one chunk of it.
      ByteBuffer one(8 + r.header_size + r.data_size);
      const std::uint32_t hn = static_cast<std::uint32_t>(r.header_size), dn = static_cast<std::uint32_t>(r.data_size);
      std::memcpy(one.data(), &hn, 4);
      std::memcpy(one.data() + 4, r.header, hn);
      std::memcpy(one.data() + 4 + hn, &dn, 4);
      std::memcpy(one.data() + 8 + hn, r.data, dn);
      chunk_ = std::move(one);
      chunk_pos_ = 0;
      chunk_offset_ = r.offset;
      in_chunk_ = true;
    } else if (op != kIndexData && op != kChunkInfo && op != kBagHeader) {
      fail(r.offset, "record op " + std::to_string(op) + " is not one of ROS 1 bag format 2.0 (2-7)");
    }
  }
}

std::optional<Ros1Index> Ros1BagReader::index() {
  if (index_pos_ == 0 || index_pos_ >= file_size_) return std::nullopt;
  // A second handle: the pass of next() keeps its place.
  Ros1BagReader at(path_);
  at.warnings_.clear();
  if (fseeko(at.file_, static_cast<off_t>(index_pos_), SEEK_SET) != 0) return std::nullopt;
  at.pos_ = index_pos_;
  Ros1Index out;
  std::vector<std::uint64_t> chunk_positions;
  bool first = true;
  Record r;
  while (at.read_record(r)) {
    try {
      const HeaderFields f(r.header, r.header_size);
      const std::uint8_t op = f.op();
      if (op == kConnection) {
        at.take_connection(r);
      } else if (op == kChunkInfo) {
        if (f.u32("ver") != 1) at.fail(r.offset, "chunk info version " + std::to_string(f.u32("ver")) + ", not 1");
        chunk_positions.push_back(f.u64("chunk_pos"));
        const std::int64_t start = f.time("start_time"), end = f.time("end_time");
        const std::uint32_t n = f.u32("count");
        if (std::uint64_t(n) * 8 > r.data_size)
          at.fail(r.offset, "chunk info lists " + std::to_string(n) + " connections in " + std::to_string(r.data_size) +
                                " bytes");
        for (std::uint32_t i = 0; i < n; ++i) {
          const std::uint32_t count = u32_at(r.data + 8 * i + 4);
          out.counts[u32_at(r.data + 8 * i)] += count;
          out.messages += count;
        }
        out.start = first ? start : std::min(out.start, start);
        out.end = first ? end : std::max(out.end, end);
        first = false;
        ++out.chunks;
      } else {
        at.fail(r.offset, "the index section holds record op " + std::to_string(op) +
                              " (only connections and chunk infos belong there)");
      }
    } catch (const std::out_of_range& e) { at.fail(r.offset, std::string("index record: ") + e.what()); }
  }
  if (!at.warnings_.empty()) throw BagError(at.warnings_.front());
  // Each chunk's own header: its compression and its two sizes (as `rosbag info` reports).
  for (const std::uint64_t pos : chunk_positions) {
    if (pos >= file_size_ || fseeko(at.file_, static_cast<off_t>(pos), SEEK_SET) != 0)
      at.fail(index_pos_, "a chunk info points at byte " + std::to_string(pos) + ", past the end");
    at.pos_ = pos;
    std::uint8_t len[4];
    if (std::fread(len, 1, 4, at.file_) != 4) at.fail(pos, "chunk record cut short");
    const std::uint32_t hn = u32_at(len);
    if (hn > kMaxHeader || hn > file_size_ - pos - 4) at.fail(pos, "chunk record header runs past the end");
    std::vector<std::uint8_t> h(hn);
    if (hn && std::fread(h.data(), 1, hn, at.file_) != hn) at.fail(pos, "chunk record cut short");
    if (std::fread(len, 1, 4, at.file_) != 4) at.fail(pos, "chunk record cut short");
    try {
      const HeaderFields f(h.data(), h.size());
      if (f.op() != kChunk) at.fail(pos, "a chunk info points at a record that is not a chunk");
      ++out.chunk_compressions[f.text("compression")];
      out.uncompressed_bytes += f.u32("size");
      out.compressed_bytes += u32_at(len);
    } catch (const std::out_of_range& e) { at.fail(pos, std::string("chunk record: ") + e.what()); }
  }
  out.connections = at.connections_;
  return out;
}

}  // namespace enclose::io
