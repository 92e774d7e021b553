#include "enclose/io/mcap.hpp"

#include <unistd.h>
#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <memory>
#include <sstream>

#include "chunk_compression.hpp"

namespace enclose::io {
namespace {

constexpr std::uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'};
enum Opcode : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kDataEnd = 0x0F,
};
constexpr std::size_t kRecordHeader = 9;  // opcode, uint64 length
constexpr std::size_t kFooterRecord = kRecordHeader + 8 + 8 + 4;
// A chunk's declared uncompressed size beyond this is taken as corrupt, not allocated
// (rosbag2 writes 4 MiB chunks by default; the MCAP library's own writers 8 MiB).
constexpr std::uint64_t kMaxChunk = 1ull << 30;

std::string hex(std::uint64_t v) {
  std::ostringstream s;
  s << "0x" << std::hex << v;
  return s.str();
}

/// Little-endian fields of one record's body; a field past its end names the record.
class Fields {
 public:
  Fields(const std::uint8_t* data, std::size_t size, const char* record) : p_(data), n_(size), record_(record) {}
  template <typename T>
  T get(const char* field) {
    need(sizeof(T), field);
    T v = 0;
    for (std::size_t i = 0; i < sizeof(T); ++i) v |= static_cast<T>(static_cast<T>(p_[at_ + i]) << (8 * i));
    at_ += sizeof(T);
    return v;
  }
  std::string text(const char* field) {
    const std::uint32_t n = get<std::uint32_t>(field);
    need(n, field);
    std::string s(reinterpret_cast<const char*>(p_ + at_), n);
    at_ += n;
    return s;
  }
  /// A uint32 (or uint64) length prefix and its bytes.
  template <typename Length>
  std::pair<const std::uint8_t*, std::size_t> bytes(const char* field) {
    const std::uint64_t n = get<Length>(field);
    need(n, field);
    const std::uint8_t* at = p_ + at_;
    at_ += static_cast<std::size_t>(n);
    return {at, static_cast<std::size_t>(n)};
  }
  std::pair<const std::uint8_t*, std::size_t> rest() {
    const std::uint8_t* at = p_ + at_;
    const std::size_t n = n_ - at_;
    at_ = n_;
    return {at, n};
  }
  std::size_t remaining() const { return n_ - at_; }
  /// Set by need() when a field runs past the end; the caller throws with the offset.
  std::string error;

 private:
  void need(std::uint64_t bytes, const char* field) {
    if (bytes > n_ - at_)
      throw std::out_of_range(std::string(record_) + " record: field '" + field + "' needs " + std::to_string(bytes) +
                              " bytes, " + std::to_string(n_ - at_) + " left in the record");
  }
  const std::uint8_t* p_;
  std::size_t n_;
  std::size_t at_ = 0;
  const char* record_;
};

McapSchema read_schema(Fields& f) {
  McapSchema s;
  s.id = f.get<std::uint16_t>("id");
  s.name = f.text("name");
  s.encoding = f.text("encoding");
  const auto [data, size] = f.bytes<std::uint32_t>("data");
  s.data.assign(reinterpret_cast<const char*>(data), size);
  return s;
}

McapChannel read_channel(Fields& f) {
  McapChannel c;
  c.id = f.get<std::uint16_t>("id");
  c.schema_id = f.get<std::uint16_t>("schema_id");
  c.topic = f.text("topic");
  c.message_encoding = f.text("message_encoding");
  f.bytes<std::uint32_t>("metadata");  // a map<string, string>; not needed
  return c;
}

}  // namespace

std::uint32_t mcap_crc32(std::uint32_t crc, const void* data, std::size_t size) {
  // zlib's crc32 takes uInt lengths: large buffers in pieces.
  const auto* p = static_cast<const Bytef*>(data);
  uLong c = crc;
  while (size > 0) {
    const uInt n = static_cast<uInt>(std::min<std::size_t>(size, 1u << 30));
    c = ::crc32(c, p, n);
    p += n;
    size -= n;
  }
  return static_cast<std::uint32_t>(c);
}

McapReader::McapReader(const std::string& path) : path_(path) {
  std::error_code ec;
  file_size_ = std::filesystem::file_size(path, ec);
  if (ec) throw BagError(path + ": cannot open (" + ec.message() + ")");
  file_ = std::fopen(path.c_str(), "rb");
  if (!file_) throw BagError(path + ": cannot open (" + std::strerror(errno) + ")");
  std::setvbuf(file_, nullptr, _IOFBF, 1 << 20);
  std::uint8_t magic[8];
  if (file_size_ < sizeof magic) {
    std::fclose(file_);
    file_ = nullptr;
    throw BagError(path + ": " + std::to_string(file_size_) + " bytes, too short for an MCAP file (magic)");
  }
  read_exact(magic, sizeof magic);
  if (std::memcmp(magic, kMagic, sizeof magic) != 0) {
    std::fclose(file_);
    file_ = nullptr;
    throw BagError(path + ": not an MCAP file (its first 8 bytes are not the MCAP magic 0x89 MCAP0)");
  }
  data_crc_ = mcap_crc32(0, magic, sizeof magic);
  // The Header record comes first.
  std::uint8_t head[kRecordHeader];
  if (file_size_ - pos_ < kRecordHeader) {
    warnings_.push_back(path + ": truncated at byte " + std::to_string(pos_) + " (no Header record)");
    ended_ = true;
    return;
  }
  read_exact(head, kRecordHeader);
  data_crc_ = mcap_crc32(data_crc_, head, kRecordHeader);
  std::uint64_t length = 0;
  for (int i = 0; i < 8; ++i) length |= std::uint64_t(head[1 + i]) << (8 * i);
  if (head[0] != kHeader) fail(8, "the first record is opcode " + hex(head[0]) + ", not a Header (0x01)");
  if (length > file_size_ - pos_) {
    warnings_.push_back(path + ": truncated at byte " + std::to_string(file_size_) + " inside the Header record");
    ended_ = true;
    return;
  }
  record_.resize(static_cast<std::size_t>(length));
  read_exact(record_.data(), record_.size());
  data_crc_ = mcap_crc32(data_crc_, record_.data(), record_.size());
  try {
    Fields f(record_.data(), record_.size(), "Header");
    profile_ = f.text("profile");
    library_ = f.text("library");
  } catch (const std::out_of_range& e) { fail(8, e.what()); }
}

McapReader::~McapReader() {
  if (file_) std::fclose(file_);
}

void McapReader::fail(std::uint64_t offset, const std::string& what) const {
  throw BagError(path_ + ": byte " + std::to_string(offset) + ": " + what);
}

void McapReader::read_exact(void* into, std::size_t n) {
  if (n && std::fread(into, 1, n, file_) != n)
    throw BagError(path_ + ": byte " + std::to_string(pos_) + ": read failed (" +
                   (std::ferror(file_) ? std::strerror(errno) : "end of file") + ")");
  pos_ += n;
}

const McapSchema* McapReader::schema_of(const McapChannel& channel) const {
  auto it = schemas_.find(channel.schema_id);
  return it == schemas_.end() ? nullptr : &it->second;
}

void McapReader::take_definition(std::uint8_t opcode, const std::uint8_t* body, std::uint64_t size,
                                 std::uint64_t offset) {
  attachments_ += opcode == kAttachment;
  metadata_ += opcode == kMetadata;
  try {
    if (opcode == kSchema) {
      Fields f(body, static_cast<std::size_t>(size), "Schema");
      McapSchema s = read_schema(f);
      if (s.id == 0) fail(offset, "Schema record with id 0 (reserved for 'no schema')");
      schemas_[s.id] = std::move(s);
    } else if (opcode == kChannel) {
      Fields f(body, static_cast<std::size_t>(size), "Channel");
      McapChannel c = read_channel(f);
      if (c.schema_id != 0 && !schemas_.count(c.schema_id))
        fail(offset, "Channel " + std::to_string(c.id) + " (" + c.topic + ") names schema " +
                         std::to_string(c.schema_id) + ", not defined before it");
      channels_[c.id] = std::move(c);
    }
  } catch (const std::out_of_range& e) { fail(offset, e.what()); }
}

void McapReader::check_declared_size(const std::string& compression, const std::uint8_t* records,
                                     std::size_t records_size, std::uint64_t uncompressed_size,
                                     std::uint64_t offset) const {
  if (compression.empty()) {
    if (records_size != uncompressed_size)
      fail(offset, "uncompressed Chunk holds " + std::to_string(records_size) + " bytes of records but declares " +
                       std::to_string(uncompressed_size));
  } else if (compression == "zstd" || compression == "lz4") {
    if (const std::string why = detail::check_declared_size(compression, records, records_size, uncompressed_size);
        !why.empty())
      fail(offset, why);
  } else {
    fail(offset, "Chunk compression '" + compression + "' is not one MCAP defines (none, zstd, lz4)");
  }
}

void McapReader::open_chunk(const std::vector<std::uint8_t>& body, std::uint64_t offset) {
  std::uint64_t uncompressed_size = 0;
  std::uint32_t crc = 0;
  std::string compression;
  const std::uint8_t* records = nullptr;
  std::size_t records_size = 0;
  try {
    Fields f(body.data(), body.size(), "Chunk");
    f.get<std::uint64_t>("message_start_time");
    f.get<std::uint64_t>("message_end_time");
    uncompressed_size = f.get<std::uint64_t>("uncompressed_size");
    crc = f.get<std::uint32_t>("uncompressed_crc");
    compression = f.text("compression");
    std::tie(records, records_size) = f.bytes<std::uint64_t>("records");
  } catch (const std::out_of_range& e) { fail(offset, e.what()); }
  if (uncompressed_size > kMaxChunk)
    fail(offset, "Chunk record declares " + std::to_string(uncompressed_size) +
                     " bytes uncompressed (more than 1 GiB: corrupt?)");
  // The declared size is checked against what the records can hold before it is
  // allocated: a few corrupt bytes must not claim gigabytes.
  check_declared_size(compression, records, records_size, uncompressed_size, offset);
  const std::size_t declared = static_cast<std::size_t>(uncompressed_size);
  if (compression.empty()) {
    chunk_.assign(records, records + records_size);
  } else {
    if (const std::string why = detail::decompress(compression, records, records_size, declared, chunk_); !why.empty())
      fail(offset, why);
  }
  if (crc != 0) {
    const std::uint32_t computed = mcap_crc32(0, chunk_.data(), chunk_.size());
    if (computed != crc)
      fail(offset, "Chunk CRC mismatch: stored " + hex(crc) + ", its records give " + hex(computed) + " (corrupt)");
  }
  chunk_pos_ = 0;
  chunk_offset_ = offset;
  in_chunk_ = true;
}

void McapReader::read_message(const std::uint8_t* body, std::size_t size, std::uint64_t offset, McapMessage& m) {
  try {
    Fields f(body, size, "Message");
    m.channel_id = f.get<std::uint16_t>("channel_id");
    m.sequence = f.get<std::uint32_t>("sequence");
    m.log_time = f.get<std::uint64_t>("log_time");
    m.publish_time = f.get<std::uint64_t>("publish_time");
    std::tie(m.data, m.size) = f.rest();
  } catch (const std::out_of_range& e) { fail(offset, e.what()); }
  m.offset = offset;
  if (!channels_.count(m.channel_id))
    fail(offset, "Message on channel " + std::to_string(m.channel_id) + ", never defined");
}

bool McapReader::next(McapMessage& m) {
  for (;;) {
    if (in_chunk_) {
      if (chunk_.size() - chunk_pos_ >= kRecordHeader) {
        const std::uint8_t* head = chunk_.data() + chunk_pos_;
        std::uint64_t length = 0;
        for (int i = 0; i < 8; ++i) length |= std::uint64_t(head[1 + i]) << (8 * i);
        if (length > chunk_.size() - chunk_pos_ - kRecordHeader)
          fail(chunk_offset_, "a record inside the Chunk (opcode " + hex(head[0]) + ", " + std::to_string(length) +
                                  " bytes at " + std::to_string(chunk_pos_) + ") runs past the chunk's end");
        const std::uint8_t* body = head + kRecordHeader;
        chunk_pos_ += kRecordHeader + static_cast<std::size_t>(length);
        if (head[0] == kMessage) {
          read_message(body, static_cast<std::size_t>(length), chunk_offset_, m);
          return true;
        }
        take_definition(head[0], body, length, chunk_offset_);
        continue;
      }
      if (chunk_pos_ != chunk_.size())
        fail(chunk_offset_, std::to_string(chunk_.size() - chunk_pos_) + " stray bytes at the end of the Chunk");
      in_chunk_ = false;
    }
    if (ended_) return false;
    const std::uint64_t offset = pos_;
    if (file_size_ - pos_ < kRecordHeader) {
      warnings_.push_back(path_ + ": truncated at byte " + std::to_string(file_size_) +
                          " (no Data End record): read up to its last whole record, at byte " + std::to_string(pos_));
      ended_ = true;
      return false;
    }
    std::uint8_t head[kRecordHeader];
    read_exact(head, kRecordHeader);
    std::uint64_t length = 0;
    for (int i = 0; i < 8; ++i) length |= std::uint64_t(head[1 + i]) << (8 * i);
    const std::uint8_t opcode = head[0];
    if (opcode == kFooter) {  // no Data End (allowed): the data section ends here
      ended_ = true;
      return false;
    }
    if (length > file_size_ - pos_) {
      warnings_.push_back(path_ + ": truncated at byte " + std::to_string(file_size_) + " inside a record (opcode " +
                          hex(opcode) + " at byte " + std::to_string(offset) + ", " + std::to_string(length) +
                          " bytes): read up to its last whole record");
      ended_ = true;
      return false;
    }
    if (opcode == kDataEnd) {
      record_.resize(static_cast<std::size_t>(length));
      read_exact(record_.data(), record_.size());
      ended_ = true;
      if (record_.size() >= 4) {
        std::uint32_t stored = 0;
        for (int i = 0; i < 4; ++i) stored |= std::uint32_t(record_[i]) << (8 * i);
        if (stored != 0 && stored != data_crc_)
          fail(offset, "Data End CRC mismatch: stored " + hex(stored) + ", the data section gives " + hex(data_crc_) +
                           " (corrupt)");
      }
      return false;
    }
    data_crc_ = mcap_crc32(data_crc_, head, kRecordHeader);
    record_.resize(static_cast<std::size_t>(length));
    read_exact(record_.data(), record_.size());
    data_crc_ = mcap_crc32(data_crc_, record_.data(), record_.size());
    if (opcode == kChunk) {
      open_chunk(record_, offset);
    } else if (opcode == kMessage) {
      read_message(record_.data(), record_.size(), offset, m);
      return true;
    } else if (opcode == kHeader) {
      fail(offset, "a second Header record");
    } else {
      take_definition(opcode, record_.data(), length, offset);
    }
  }
}

std::optional<McapSummary> McapReader::summary() {
  // The footer sits just before the closing magic.
  if (file_size_ < 8 + kRecordHeader + kFooterRecord + 8) return std::nullopt;
  std::FILE* f = std::fopen(path_.c_str(), "rb");
  if (!f) throw BagError(path_ + ": cannot open (" + std::strerror(errno) + ")");
  auto read_at = [&](std::uint64_t at, std::size_t n) {
    std::vector<std::uint8_t> b(n);
    if (fseeko(f, static_cast<off_t>(at), SEEK_SET) != 0 || std::fread(b.data(), 1, n, f) != n) b.clear();
    return b;
  };
  const std::uint64_t footer_at = file_size_ - 8 - kFooterRecord;
  const std::vector<std::uint8_t> tail = read_at(footer_at, kFooterRecord + 8);
  if (tail.size() != kFooterRecord + 8 || std::memcmp(tail.data() + kFooterRecord, kMagic, 8) != 0 ||
      tail[0] != kFooter) {
    std::fclose(f);
    return std::nullopt;  // cut short, or written without a footer
  }
  Fields footer(tail.data() + kRecordHeader, kFooterRecord - kRecordHeader, "Footer");
  const std::uint64_t summary_start = footer.get<std::uint64_t>("summary_start");
  footer.get<std::uint64_t>("summary_offset_start");
  const std::uint32_t summary_crc = footer.get<std::uint32_t>("summary_crc");
  if (summary_start == 0) {
    std::fclose(f);
    return std::nullopt;
  }
  if (summary_start < 8 || summary_start > footer_at) {
    std::fclose(f);
    fail(footer_at, "Footer's summary_start " + std::to_string(summary_start) + " lies outside the file");
  }
  const std::vector<std::uint8_t> bytes = read_at(summary_start, static_cast<std::size_t>(footer_at - summary_start));
  std::fclose(f);
  if (summary_crc != 0) {
    std::uint32_t crc = mcap_crc32(0, bytes.data(), bytes.size());
    crc = mcap_crc32(crc, tail.data(), kRecordHeader + 16);  // the footer up to its CRC field
    if (crc != summary_crc)
      fail(summary_start, "summary CRC mismatch: stored " + hex(summary_crc) + ", the section gives " + hex(crc));
  }
  McapSummary s;
  std::size_t at = 0;
  while (bytes.size() - at >= kRecordHeader) {
    const std::uint8_t opcode = bytes[at];
    std::uint64_t length = 0;
    for (int i = 0; i < 8; ++i) length |= std::uint64_t(bytes[at + 1 + i]) << (8 * i);
    const std::uint64_t offset = summary_start + at;
    if (length > bytes.size() - at - kRecordHeader) fail(offset, "summary record runs past the footer");
    const std::uint8_t* body = bytes.data() + at + kRecordHeader;
    at += kRecordHeader + static_cast<std::size_t>(length);
    try {
      if (opcode == kSchema) {
        Fields r(body, static_cast<std::size_t>(length), "Schema");
        McapSchema schema = read_schema(r);
        s.schemas[schema.id] = schema;
      } else if (opcode == kChannel) {
        Fields r(body, static_cast<std::size_t>(length), "Channel");
        McapChannel channel = read_channel(r);
        s.channels[channel.id] = channel;
      } else if (opcode == kStatistics) {
        Fields r(body, static_cast<std::size_t>(length), "Statistics");
        s.has_statistics = true;
        s.message_count = r.get<std::uint64_t>("message_count");
        r.get<std::uint16_t>("schema_count");
        r.get<std::uint32_t>("channel_count");
        s.attachment_count = r.get<std::uint32_t>("attachment_count");
        s.metadata_count = r.get<std::uint32_t>("metadata_count");
        s.chunk_count = r.get<std::uint32_t>("chunk_count");
        s.message_start_time = r.get<std::uint64_t>("message_start_time");
        s.message_end_time = r.get<std::uint64_t>("message_end_time");
        const auto [map, map_size] = r.bytes<std::uint32_t>("channel_message_counts");
        Fields counts(map, map_size, "Statistics");
        while (counts.remaining() > 0) {
          const std::uint16_t channel = counts.get<std::uint16_t>("channel_message_counts key");
          s.channel_message_counts[channel] = counts.get<std::uint64_t>("channel_message_counts value");
        }
      } else if (opcode == kChunkIndex) {
        Fields r(body, static_cast<std::size_t>(length), "Chunk Index");
        for (const char* field : {"message_start_time", "message_end_time", "chunk_start_offset"})
          r.get<std::uint64_t>(field);
        r.get<std::uint64_t>("chunk_length");
        r.bytes<std::uint32_t>("message_index_offsets");
        r.get<std::uint64_t>("message_index_length");
        const std::string compression = r.text("compression");
        if (std::find(s.compressions.begin(), s.compressions.end(), compression) == s.compressions.end())
          s.compressions.push_back(compression);
      }
    } catch (const std::out_of_range& e) { fail(offset, e.what()); }
  }
  return s;
}

}  // namespace enclose::io

namespace enclose::io {
namespace {

/// A record being built: little-endian fields after an opcode and a length filled in last.
class Record {
 public:
  explicit Record(std::uint8_t opcode) : bytes_{opcode, 0, 0, 0, 0, 0, 0, 0, 0} {}
  template <typename T>
  Record& put(T v) {
    for (std::size_t i = 0; i < sizeof(T); ++i)
      bytes_.push_back(static_cast<std::uint8_t>(std::uint64_t(v) >> (8 * i)));
    return *this;
  }
  Record& text(const std::string& s) {
    put<std::uint32_t>(static_cast<std::uint32_t>(s.size()));
    bytes_.insert(bytes_.end(), s.begin(), s.end());
    return *this;
  }
  Record& raw(const std::uint8_t* p, std::size_t n) {
    bytes_.insert(bytes_.end(), p, p + n);
    return *this;
  }
  std::vector<std::uint8_t> done() {
    const std::uint64_t n = bytes_.size() - kRecordHeader;
    for (int i = 0; i < 8; ++i) bytes_[1 + i] = static_cast<std::uint8_t>(n >> (8 * i));
    return std::move(bytes_);
  }

 private:
  std::vector<std::uint8_t> bytes_;
};

}  // namespace

McapWriter::McapWriter(const std::string& path, std::size_t chunk_bytes, int zstd_level)
    : path_(path), chunk_bytes_(chunk_bytes), level_(zstd_level) {
  file_ = std::fopen(path.c_str(), "wb");
  if (!file_) throw BagWriteError(path + ": cannot create (" + std::strerror(errno) + ")");
  put(std::vector<std::uint8_t>(kMagic, kMagic + 8), true);
  put(Record(kHeader).text("ros2").text("enclose").done(), true);
}

McapWriter::~McapWriter() {
  try {
    close();
  } catch (const BagError&) {  // NOLINT(bugprone-empty-catch): close() is how to see errors
  }
  if (file_) std::fclose(file_);
}

void McapWriter::put(const std::vector<std::uint8_t>& bytes, bool data_section) {
  if (std::fwrite(bytes.data(), 1, bytes.size(), file_) != bytes.size())
    throw BagWriteError(path_ + ": byte " + std::to_string(pos_) + ": write failed (" + std::strerror(errno) + ")");
  if (data_section) data_crc_ = mcap_crc32(data_crc_, bytes.data(), bytes.size());
  pos_ += bytes.size();
}

std::uint16_t McapWriter::add_schema(const std::string& name, const std::string& encoding, const std::string& data) {
  const std::uint16_t id = next_schema_++;
  Record r(kSchema);
  r.put<std::uint16_t>(id).text(name).text(encoding).text(data);
  std::vector<std::uint8_t> bytes = r.done();
  put(bytes, true);  // before any chunk that uses it
  schema_records_.push_back(std::move(bytes));
  return id;
}

std::uint16_t McapWriter::add_channel(const std::string& topic, std::uint16_t schema_id,
                                      const std::string& message_encoding) {
  const std::uint16_t id = next_channel_++;
  Record r(kChannel);
  r.put<std::uint16_t>(id).put<std::uint16_t>(schema_id).text(topic).text(message_encoding);
  r.put<std::uint32_t>(0);  // metadata: an empty map
  std::vector<std::uint8_t> bytes = r.done();
  put(bytes, true);
  channel_records_.push_back(std::move(bytes));
  counts_[id] = 0;
  return id;
}

void McapWriter::write(std::uint16_t channel, std::uint64_t log_time, const std::uint8_t* data, std::size_t size) {
  if (closed_) throw BagWriteError(path_ + ": written after it was closed");
  if (chunk_.empty()) chunk_start_ = log_time;
  chunk_start_ = std::min(chunk_start_, log_time);
  chunk_end_ = std::max(chunk_end_, log_time);
  chunk_index_[channel].emplace_back(log_time, chunk_.size());
  Record r(kMessage);
  r.put<std::uint16_t>(channel).put<std::uint32_t>(sequence_[channel]++).put<std::uint64_t>(log_time);
  r.put<std::uint64_t>(log_time).raw(data, size);
  const std::vector<std::uint8_t> bytes = r.done();
  chunk_.insert(chunk_.end(), bytes.begin(), bytes.end());
  first_time_ = messages_ == 0 ? log_time : std::min(first_time_, log_time);
  last_time_ = std::max(last_time_, log_time);
  ++messages_;
  ++counts_[channel];
  if (chunk_.size() >= chunk_bytes_) flush_chunk();
}

void McapWriter::flush_chunk() {
  if (chunk_.empty()) return;
  std::vector<std::uint8_t> compressed(ZSTD_compressBound(chunk_.size()));
  const std::size_t n = ZSTD_compress(compressed.data(), compressed.size(), chunk_.data(), chunk_.size(), level_);
  if (ZSTD_isError(n)) throw BagWriteError(path_ + ": zstd: " + ZSTD_getErrorName(n));
  const std::uint64_t chunk_at = pos_;
  Record c(kChunk);
  c.put<std::uint64_t>(chunk_start_).put<std::uint64_t>(chunk_end_).put<std::uint64_t>(chunk_.size());
  c.put<std::uint32_t>(mcap_crc32(0, chunk_.data(), chunk_.size())).text("zstd").put<std::uint64_t>(n);
  c.raw(compressed.data(), n);
  const std::vector<std::uint8_t> chunk_record = c.done();
  put(chunk_record, true);
  // A Message Index per channel, and their offsets for the Chunk Index.
  const std::uint64_t indexes_at = pos_;
  std::vector<std::uint8_t> offsets;
  for (const auto& [channel, entries] : chunk_index_) {
    Record m(kMessageIndex);
    m.put<std::uint16_t>(channel).put<std::uint32_t>(static_cast<std::uint32_t>(entries.size() * 16));
    for (const auto& [time, offset] : entries) m.put<std::uint64_t>(time).put<std::uint64_t>(offset);
    const std::uint64_t at = pos_;
    put(m.done(), true);
    for (int i = 0; i < 2; ++i) offsets.push_back(static_cast<std::uint8_t>(channel >> (8 * i)));
    for (int i = 0; i < 8; ++i) offsets.push_back(static_cast<std::uint8_t>(at >> (8 * i)));
  }
  const std::uint64_t offsets_bytes = pos_ - indexes_at;
  Record ci(kChunkIndex);
  ci.put<std::uint64_t>(chunk_start_).put<std::uint64_t>(chunk_end_).put<std::uint64_t>(chunk_at);
  ci.put<std::uint64_t>(chunk_record.size());
  ci.put<std::uint32_t>(static_cast<std::uint32_t>(offsets.size())).raw(offsets.data(), offsets.size());
  ci.put<std::uint64_t>(offsets_bytes).text("zstd").put<std::uint64_t>(n).put<std::uint64_t>(chunk_.size());
  chunk_indexes_.push_back(ci.done());
  ++chunks_;
  chunk_.clear();
  chunk_index_.clear();
  chunk_end_ = 0;
}

void McapWriter::close() {
  if (closed_ || !file_) return;
  closed_ = true;
  flush_chunk();
  put(Record(kDataEnd).put<std::uint32_t>(data_crc_).done(), false);
  const std::uint64_t summary_start = pos_;
  std::uint32_t crc = 0;
  auto summary = [&](const std::vector<std::uint8_t>& bytes) {
    put(bytes, false);
    crc = mcap_crc32(crc, bytes.data(), bytes.size());
  };
  for (const auto& r : schema_records_) summary(r);
  for (const auto& r : channel_records_) summary(r);
  Record st(kStatistics);
  st.put<std::uint64_t>(messages_).put<std::uint16_t>(static_cast<std::uint16_t>(schema_records_.size()));
  st.put<std::uint32_t>(static_cast<std::uint32_t>(channel_records_.size()))
      .put<std::uint32_t>(0)
      .put<std::uint32_t>(0);
  st.put<std::uint32_t>(chunks_).put<std::uint64_t>(first_time_).put<std::uint64_t>(last_time_);
  st.put<std::uint32_t>(static_cast<std::uint32_t>(counts_.size() * 10));
  for (const auto& [channel, count] : counts_) st.put<std::uint16_t>(channel).put<std::uint64_t>(count);
  summary(st.done());
  for (const auto& r : chunk_indexes_) summary(r);
  // The summary CRC covers the footer up to its own CRC field.
  std::vector<std::uint8_t> f =
      Record(kFooter).put<std::uint64_t>(summary_start).put<std::uint64_t>(0).put<std::uint32_t>(0).done();
  crc = mcap_crc32(crc, f.data(), f.size() - 4);
  for (int i = 0; i < 4; ++i) f[f.size() - 4 + i] = static_cast<std::uint8_t>(crc >> (8 * i));
  put(f, false);
  put(std::vector<std::uint8_t>(kMagic, kMagic + 8), false);
  // The whole file on disk before close says so (a power cut after a bag is reported
  // written keeps it), and a close that fails is said.
  std::FILE* f_done = file_;
  file_ = nullptr;
  const bool flushed = std::fflush(f_done) == 0 && ::fsync(::fileno(f_done)) == 0;
  const int saved = errno;
  const bool closed = std::fclose(f_done) == 0;
  if (!flushed || !closed)
    throw BagWriteError(path_ + ": write failed (" + std::strerror(flushed ? errno : saved) + ")");
}

}  // namespace enclose::io
