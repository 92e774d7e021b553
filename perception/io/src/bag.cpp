#include "enclose/io/bag.hpp"

#include <sqlite3.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>

#include "enclose/config/input_checks.hpp"
#include "enclose/io/image_files.hpp"

namespace fs = std::filesystem;

namespace enclose::io {

namespace {

bool has_extension(const std::string& path, const char* ext) { return fs::path(path).extension() == ext; }

/// The files of a rosbag2 folder, in order, and their storage, from its metadata.yaml.
std::pair<std::vector<std::string>, std::string> folder_files(const fs::path& dir) {
  const fs::path meta = dir / "metadata.yaml";
  if (!fs::exists(meta)) {
    // No metadata (a recorder that died before writing it): its storage files, in name order.
    std::vector<std::string> files;
    for (const auto& e : fs::directory_iterator(dir))
      if (has_extension(e.path().string(), ".mcap") || has_extension(e.path().string(), ".db3"))
        files.push_back(e.path().string());
    std::sort(files.begin(), files.end());
    if (files.empty())
      throw BagError(dir.string() + ": not a bag (no metadata.yaml, and no .mcap or .db3 file in the folder)");
    return {files, has_extension(files.front(), ".mcap") ? "mcap" : "sqlite3"};
  }
  YAML::Node root;
  try {
    root = YAML::LoadFile(meta.string());
  } catch (const YAML::Exception& e) {
    throw BagError(meta.string() + ": not YAML (" + config::printable(e.msg) + ", line " +
                   std::to_string(e.mark.line + 1) + ")");
  }
  // yaml-cpp throws on a subscript of a scalar or a sequence (a metadata.yaml that is one
  // word): any such error is the file's, named (fuzz_rosbag2_folder's first find).
  try {
    const YAML::Node info = root["rosbag2_bagfile_information"];
    if (!info || !info.IsMap()) throw BagError(meta.string() + ": no rosbag2_bagfile_information map");
    std::string storage = info["storage_identifier"] ? info["storage_identifier"].as<std::string>("") : "";
    if (storage != "mcap" && storage != "sqlite3")
      throw BagError(meta.string() + ": storage_identifier '" + config::printable(storage) +
                     "' is not one this reads (mcap, sqlite3)");
    const std::string mode = info["compression_mode"] ? info["compression_mode"].as<std::string>("") : "";
    if (!mode.empty() && mode != "NONE" && mode != "none")
      throw BagError(
          meta.string() + ": compression_mode " + config::printable(mode) + " (" +
          config::printable(info["compression_format"] ? info["compression_format"].as<std::string>("") : "") +
          ") is not read; `ros2 bag decompress` it first (MCAP's own chunk compression is)");
    std::vector<std::string> files;
    const YAML::Node paths = info["relative_file_paths"];
    if (paths && paths.IsSequence()) {
      for (const YAML::Node& p : paths) files.push_back(p.as<std::string>(""));
    } else if (info["files"] && info["files"].IsSequence()) {
      for (const YAML::Node& f : info["files"]) files.push_back(f["path"] ? f["path"].as<std::string>("") : "");
    }
    if (files.empty()) throw BagError(meta.string() + ": relative_file_paths lists no file");
    for (std::string& f : files) {
      const std::string named = f;
      fs::path p = dir / named;
      // rosbag2 before Humble wrote the folder's name in front of each path.
      // (error_code overloads: a name too long for the file system is missing, not a throw)
      std::error_code ec;
      if (!fs::exists(p, ec) && fs::exists(dir / fs::path(named).filename(), ec)) p = dir / fs::path(named).filename();
      if (!fs::exists(p, ec))
        throw BagError(meta.string() + ": relative_file_paths names '" + config::printable(named) +
                       "', which is missing (" + config::printable(p.string()) + ")");
      f = p.string();
    }
    return {files, storage};
  } catch (const YAML::Exception& e) {
    throw BagError(meta.string() + ": not a rosbag2 metadata file (" + config::printable(e.msg) + ")");
  }
}

}  // namespace

bool is_bag(const std::string& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) return fs::exists(fs::path(path) / "metadata.yaml", ec);
  return has_extension(path, ".mcap") || has_extension(path, ".db3") || has_extension(path, ".bag") ||
         has_extension(path, ".active");  // what a ROS 1 recorder leaves while (or if killed while) it records
}

struct BagReader::Sqlite {
  sqlite3* db = nullptr;
  sqlite3_stmt* rows = nullptr;
  std::string file;
  std::vector<std::uint8_t> data;

  explicit Sqlite(const std::string& path) : file(path) {
    // A constructor that throws runs no destructor: the handles are closed here before
    // each failure (sqlite3_open_v2 allocates its handle even when it fails), or every
    // file that is not a rosbag2 database leaked sqlite's memory (fuzz_db3's first find).
    if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) fail("cannot open as sqlite3");
    const char* query =
        "SELECT messages.id, topics.name, topics.type, topics.serialization_format, messages.timestamp, "
        "messages.data FROM messages JOIN topics ON messages.topic_id = topics.id "
        "ORDER BY messages.timestamp, messages.id";
    if (sqlite3_prepare_v2(db, query, -1, &rows, nullptr) != SQLITE_OK)
      fail("not a rosbag2 sqlite3 file (its messages and topics tables do not read)");
  }
  ~Sqlite() { close(); }
  void close() {
    sqlite3_finalize(rows);
    sqlite3_close(db);
    rows = nullptr, db = nullptr;
  }
  // sqlite's own message can quote the damaged schema, newlines and all: made one line.
  // The handles close before the throw (the destructor then finds nothing to close).
  [[noreturn]] void fail(const std::string& what) {
    const std::string why =
        file + ": " + what + " (" + (db ? config::printable(sqlite3_errmsg(db)) : "no database") + ")";
    close();
    throw BagError(why);
  }
};

BagReader::BagReader(const std::string& path) : path_(path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    std::tie(files_, storage_) = folder_files(path);
  } else if (!fs::exists(path, ec)) {
    throw BagError(path + ": no such file or folder");
  } else if (has_extension(path, ".mcap")) {
    files_ = {path}, storage_ = "mcap";
  } else if (has_extension(path, ".db3")) {
    files_ = {path}, storage_ = "sqlite3";
  } else if (has_extension(path, ".bag") || has_extension(path, ".active")) {
    files_ = {path}, storage_ = "ros1";
  } else {
    throw BagError(path + ": not a bag (a rosbag2 folder with metadata.yaml, a .mcap, .db3 or ROS 1 .bag file)");
  }
  open_file(0);
}

BagReader::~BagReader() = default;

bool BagReader::open_file(std::size_t index) {
  if (mcap_) {
    done_warnings_.insert(done_warnings_.end(), mcap_->warnings().begin(), mcap_->warnings().end());
    done_bytes_ += mcap_->bytes_read();
    done_attachments_ += mcap_->attachments();
    done_metadata_ += mcap_->metadata();
  }
  if (ros1_) {
    done_warnings_.insert(done_warnings_.end(), ros1_->warnings().begin(), ros1_->warnings().end());
    done_bytes_ += ros1_->bytes_read();
  }
  mcap_.reset();
  sqlite_.reset();
  ros1_.reset();
  file_ = index;
  if (index >= files_.size()) return false;
  const std::string& f = files_[index];
  if (storage_ == "ros1")
    ros1_ = std::make_unique<Ros1BagReader>(f);
  else if (has_extension(f, ".db3") || (storage_ == "sqlite3" && !has_extension(f, ".mcap")))
    sqlite_ = std::make_unique<Sqlite>(f);
  else
    mcap_ = std::make_unique<McapReader>(f);
  return true;
}

bool BagReader::next(BagMessage& m) {
  for (;;) {
    if (mcap_) {
      McapMessage mm;
      if (mcap_->next(mm)) {
        const McapChannel& c = mcap_->channels().at(mm.channel_id);
        const McapSchema* s = mcap_->schema_of(c);
        m.topic = &c.topic;
        static const std::string no_type;
        m.type = s ? &s->name : &no_type;
        m.encoding = &c.message_encoding;
        m.log_time = static_cast<std::int64_t>(mm.log_time);
        m.data = mm.data;
        m.size = mm.size;
        m.where = mcap_->path() + ": byte " + std::to_string(mm.offset);
        return true;
      }
    } else if (sqlite_) {
      const int rc = sqlite3_step(sqlite_->rows);
      if (rc == SQLITE_ROW) {
        sqlite3_stmt* r = sqlite_->rows;
        const auto text = [r](int col) {
          const unsigned char* t = sqlite3_column_text(r, col);
          return t ? std::string(reinterpret_cast<const char*>(t)) : std::string();
        };
        const std::int64_t id = sqlite3_column_int64(r, 0);
        topic_ = text(1);
        type_ = text(2);
        m.where = sqlite_->file + ": message id " + std::to_string(id);
        encoding_ = text(3);
        m.encoding = &encoding_;
        m.log_time = sqlite3_column_int64(r, 4);
        const auto* blob = static_cast<const std::uint8_t*>(sqlite3_column_blob(r, 5));
        const int n = sqlite3_column_bytes(r, 5);
        sqlite_->data.assign(blob, blob + std::max(0, n));
        m.topic = &topic_;
        m.type = &type_;
        m.data = sqlite_->data.data();
        m.size = sqlite_->data.size();
        return true;
      }
      if (rc != SQLITE_DONE) sqlite_->fail("reading its messages");
    } else if (ros1_) {
      Ros1Message rm;
      if (ros1_->next(rm)) {
        const Ros1Connection& c = ros1_->connections().at(rm.connection);
        m.where = ros1_->path() + ": byte " + std::to_string(rm.offset);
        static const std::string ros1 = "ros1";
        m.topic = &c.topic;
        m.type = &c.type;
        m.encoding = &ros1;
        m.log_time = rm.time;
        m.data = rm.data;
        m.size = rm.size;
        return true;
      }
    }
    if (!open_file(file_ + 1)) return false;
  }
}

std::vector<std::string> BagReader::warnings() const {
  std::vector<std::string> w = done_warnings_;
  if (mcap_) w.insert(w.end(), mcap_->warnings().begin(), mcap_->warnings().end());
  if (ros1_) w.insert(w.end(), ros1_->warnings().begin(), ros1_->warnings().end());
  return w;
}

std::uint64_t BagReader::attachments() const { return done_attachments_ + (mcap_ ? mcap_->attachments() : 0); }
std::uint64_t BagReader::metadata() const { return done_metadata_ + (mcap_ ? mcap_->metadata() : 0); }

std::map<std::string, std::string> BagReader::md5sums() const {
  std::map<std::string, std::string> out;
  if (ros1_)
    for (const auto& [id, c] : ros1_->connections()) out[c.type] = c.md5sum;
  return out;
}

std::uint64_t BagReader::bytes_read() const {
  return done_bytes_ + (mcap_ ? mcap_->bytes_read() : 0) + (ros1_ ? ros1_->bytes_read() : 0);
}

namespace {

/// The topics (with counts), time span and chunk compressions of an MCAP bag from its
/// files' summary sections, when every file has one with Statistics; else nullopt.
std::optional<BagInfo> summary_info(const std::vector<std::string>& files) {
  std::map<std::string, BagTopic> topics;
  BagInfo info;
  bool first = true;
  for (const std::string& f : files) {
    if (!has_extension(f, ".mcap")) return std::nullopt;
    McapReader r(f);
    const std::optional<McapSummary> s = r.summary();
    if (!s || !s->has_statistics) return std::nullopt;
    // A summary need not repeat the channels and schemas (they are optional there): then
    // the data section says which topics the counts belong to.
    for (const auto& [id, n] : s->channel_message_counts)
      if (n > 0 && !s->channels.count(id)) return std::nullopt;
    if (s->message_count > 0 && s->channels.empty()) return std::nullopt;
    for (const auto& [id, c] : s->channels)
      if (c.schema_id != 0 && !s->schemas.count(c.schema_id)) return std::nullopt;
    info.attachments += s->attachment_count;
    info.metadata += s->metadata_count;
    for (const auto& [id, c] : s->channels) {
      BagTopic& t = topics[c.topic];
      t.name = c.topic;
      if (auto schema = s->schemas.find(c.schema_id); schema != s->schemas.end()) t.type = schema->second.name;
      t.serialization_format = c.message_encoding;
      if (auto n = s->channel_message_counts.find(id); n != s->channel_message_counts.end()) t.count += n->second;
    }
    info.messages += s->message_count;
    if (s->message_count > 0) {
      const auto start = static_cast<std::int64_t>(s->message_start_time),
                 end = static_cast<std::int64_t>(s->message_end_time);
      info.start_ns = first ? start : std::min(info.start_ns, start);
      info.end_ns = first ? end : std::max(info.end_ns, end);
      first = false;
    }
    for (const std::string& c : s->compressions)
      if (std::find(info.compressions.begin(), info.compressions.end(), c) == info.compressions.end())
        info.compressions.push_back(c);
  }
  for (auto& [name, t] : topics) info.topics.push_back(t);
  info.from_summary = true;
  return info;
}

/// The topics, counts and span of a ROS 1 bag from its index section; nullopt without one.
std::optional<BagInfo> ros1_index_info(const std::string& file) {
  Ros1BagReader r(file);
  const std::optional<Ros1Index> index = r.index();
  if (!index) return std::nullopt;
  std::map<std::string, BagTopic> topics;
  BagInfo info;
  for (const auto& [id, c] : index->connections) {
    BagTopic& t = topics[c.topic];
    t.name = c.topic;
    t.type = c.type;
    t.serialization_format = "ros1";
    if (auto n = index->counts.find(id); n != index->counts.end()) t.count += n->second;
    info.md5sums[c.type] = c.md5sum;
  }
  for (auto& [name, t] : topics) info.topics.push_back(t);
  info.messages = index->messages;
  info.start_ns = index->start, info.end_ns = index->end;
  info.chunks = index->chunks;
  info.chunk_compressions = index->chunk_compressions;
  for (const auto& [c, n] : index->chunk_compressions) info.compressions.push_back(c);
  info.compressed_bytes = index->compressed_bytes, info.uncompressed_bytes = index->uncompressed_bytes;
  info.from_summary = true;
  return info;
}

/// The summary of a bag without a pass over its data, where its storage has one.
std::optional<BagInfo> indexed_info(const std::string& storage, const std::vector<std::string>& files) {
  if (storage == "mcap") return summary_info(files);
  if (storage == "ros1") return ros1_index_info(files.front());
  return std::nullopt;
}

}  // namespace

BagInfo bag_info(const std::string& path) {
  std::vector<std::string> files;
  std::string storage;
  {
    BagReader probe(path);
    storage = probe.storage();
    files = probe.files();
  }
  if (std::optional<BagInfo> s = indexed_info(storage, files)) {
    s->path = path;
    s->storage = storage;
    s->files = files;
    return *s;
  }
  BagInfo info;
  info.path = path;
  info.storage = storage;
  info.files = files;
  std::map<std::string, BagTopic> topics;
  BagReader reader(path);
  BagMessage m;
  bool first = true;
  while (reader.next(m)) {
    BagTopic& t = topics[*m.topic];
    t.name = *m.topic;
    t.type = *m.type;
    t.serialization_format = *m.encoding;
    ++t.count;
    ++info.messages;
    info.start_ns = first ? m.log_time : std::min(info.start_ns, m.log_time);
    info.end_ns = first ? m.log_time : std::max(info.end_ns, m.log_time);
    first = false;
  }
  info.warnings = reader.warnings();
  for (auto& [name, t] : topics) info.topics.push_back(t);
  info.md5sums = reader.md5sums();
  info.attachments = reader.attachments();
  info.metadata = reader.metadata();
  return info;
}

void TfBuffer::add(const RosTransform& t, bool is_static) {
  const std::string parent = t.header.frame_id, child = t.child_frame_id;
  if (parent.empty() || child.empty() || parent == child) return;
  parent_[child] = parent;
  Link& l = links_[child];
  l.is_static = is_static;
  const std::int64_t at = t.header.stamp.nanoseconds();
  if (is_static) {
    l.t.assign(1, at);
    l.translation.assign(1, t.translation);
    l.rotation.assign(1, t.rotation);
    return;
  }
  // Kept in time order (a recorder may interleave publishers).
  const auto pos = std::upper_bound(l.t.begin(), l.t.end(), at) - l.t.begin();
  l.t.insert(l.t.begin() + pos, at);
  l.translation.insert(l.translation.begin() + pos, t.translation);
  l.rotation.insert(l.rotation.begin() + pos, t.rotation);
}

std::string TfBuffer::root_of(const std::string& frame) const {
  if (!parent_.count(frame)) return "";
  std::string f = frame;
  for (std::size_t hops = 0; parent_.count(f) && hops < 1000; ++hops) f = parent_.at(f);
  return f;
}

std::string BagFrameSource::pose_source() const {
  const bool odometry = !options_.odom_topic.empty() && !odometry_.empty();
  if (tf_used_.empty()) return odometry ? "odometry " + options_.odom_topic : "";
  const std::string tf = "TF: " + tf_used_ + (options_.tf_world.empty() ? ", the root of its tree" : "");
  return odometry ? tf + "; heading from " + options_.odom_topic : tf;
}

std::optional<Eigen::Isometry3d> TfBuffer::link_at(const std::string& child, std::int64_t t, std::int64_t slack,
                                                   std::string* why) const {
  const Link& l = links_.at(child);
  std::size_t i = 0, j = 0;
  double f = 0;
  if (!l.is_static && l.t.size() > 1) {
    const auto hi = std::lower_bound(l.t.begin(), l.t.end(), t);
    if (hi == l.t.begin()) {
      i = j = 0;
    } else if (hi == l.t.end()) {
      i = j = l.t.size() - 1;
    } else {
      j = static_cast<std::size_t>(hi - l.t.begin());
      i = j - 1;
      f = double(t - l.t[i]) / double(l.t[j] - l.t[i]);
    }
  }
  if (!l.is_static && (t < l.t.front() - slack || t > l.t.back() + slack)) {
    if (why)
      *why = "TF " + parent_.at(child) + " -> " + child + " has no transform within " + std::to_string(slack / 1e6) +
             " ms of t = " + std::to_string(t * 1e-9) + " s";
    return std::nullopt;
  }
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = l.rotation[i].slerp(f, l.rotation[j]).toRotationMatrix();
  T.translation() = l.translation[i] + f * (l.translation[j] - l.translation[i]);
  return T;
}

std::optional<Eigen::Isometry3d> TfBuffer::lookup(const std::string& source, const std::string& target, std::int64_t t,
                                                  std::int64_t slack, std::string* why) const {
  // Both frames' paths up to the root; they meet at their lowest common ancestor.
  auto chain = [this](std::string f) {
    std::vector<std::string> up{f};
    while (parent_.count(f) && up.size() < 1000) up.push_back(f = parent_.at(f));
    return up;
  };
  const std::vector<std::string> a = chain(source), b = chain(target);
  std::string common;
  for (const std::string& f : b)
    if (std::find(a.begin(), a.end(), f) != a.end()) {
      common = f;
      break;
    }
  if (common.empty()) {
    if (why) *why = "TF has no chain between " + source + " and " + target;
    return std::nullopt;
  }
  // pose of frame f in `common`: the product of links from common down to f.
  auto in_common = [&](const std::vector<std::string>& up) -> std::optional<Eigen::Isometry3d> {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    for (const std::string& f : up) {
      if (f == common) break;
      const std::optional<Eigen::Isometry3d> link = link_at(f, t, slack, why);
      if (!link) return std::nullopt;
      T = *link * T;
    }
    return T;
  };
  const std::optional<Eigen::Isometry3d> s = in_common(a), g = in_common(b);
  if (!s || !g) return std::nullopt;
  return s->inverse() * *g;
}

namespace {

std::string list_topics(const std::vector<std::string>& names) {
  std::string s;
  for (const std::string& n : names) s += (s.empty() ? "" : ", ") + n;
  return s.empty() ? "none" : s;
}

double yaw_of(const Eigen::Quaterniond& q) {
  const Eigen::Vector3d x = q * Eigen::Vector3d::UnitX();
  return std::atan2(x.y(), x.x());
}

}  // namespace

void BagFrameSource::absorb(const BagMessage& m, bool inventory) {
  const std::string& type = *m.type;
  Serialization serialization;
  if (!serialization_of(*m.encoding, serialization)) return;  // listed, never decoded (the image topic is checked)
  try {
    if (is_type(type, "sensor_msgs", "CameraInfo")) {
      if (!infos_.count(*m.topic)) infos_[*m.topic] = decode_camera_info(m.data, m.size, serialization);
    } else if (is_type(type, "sensor_msgs", "Image") || is_type(type, "sensor_msgs", "CompressedImage")) {
      if (inventory) {
        if (!first_image_.count(*m.topic)) first_image_[*m.topic].assign(m.data, m.data + m.size);
      } else if (*m.topic == image_topic_) {
        cv::Mat bytes(1, static_cast<int>(m.size), CV_8UC1);
        if (m.size) std::memcpy(bytes.data, m.data, m.size);
        queue_.push_back({bytes, m.log_time, m.where});
      }
    } else if (is_type(type, "nav_msgs", "Odometry") && *m.topic == options_.odom_topic) {
      RosOdometry o = decode_odometry(m.data, m.size, serialization);
      const std::int64_t at = o.header.stamp.zero() ? m.log_time : o.header.stamp.nanoseconds();
      // Kept in time order (a recorder may interleave publishers).
      const auto pos = std::upper_bound(odometry_.begin(), odometry_.end(), at,
                                        [](std::int64_t t, const auto& e) { return t < e.first; });
      odometry_.emplace(pos, at, std::move(o));
    } else if (is_type(type, "tf2_msgs", "TFMessage") && options_.tf_world != "none") {
      for (const RosTransform& tr : decode_tf_message(m.data, m.size, serialization))
        tf_.add(tr, *m.topic == "/tf_static");
    }
  } catch (const RosMessageError& e) {
    throw BagError(m.where + ": topic " + *m.topic + " (" + type + "): " + e.what());
  }
}

bool BagFrameSource::read_one() {
  if (end_ || deferred_) return false;
  BagMessage m;
  try {
    if (!reader_->next(m)) {
      end_ = true;
      return false;
    }
    absorb(m, false);
  } catch (const BagError& e) {
    // The frames read before it go out first; next() reports it after them.
    deferred_ = e.what();
    return false;
  }
  last_log_ = m.log_time;
  return true;
}

BagFrameSource::BagFrameSource(const std::string& path, const BagFootageOptions& options)
    : path_(path), options_(options) {
  std::map<std::string, BagTopic> topics;
  std::optional<std::string> deferred;  // a bad record met by the first pass: the second stops there too
  std::optional<BagInfo> summary;
  {
    BagReader probe(path);
    summary = indexed_info(probe.storage(), probe.files());
  }
  if (summary) {
    // Every file's summary lists its topics: one pass, reading a second ahead of each
    // image for the transforms and odometry around its stamp.
    streaming_ = true;
    for (const BagTopic& t : summary->topics) topics[t.name] = t;
    reader_ = std::make_unique<BagReader>(path);
  } else {
    // Topics known only by reading: a first pass for them, the calibration, odometry and TF.
    BagReader reader(path);
    BagMessage m;
    try {
      while (reader.next(m)) {
        BagTopic& t = topics[*m.topic];
        t.name = *m.topic;
        t.type = *m.type;
        t.serialization_format = *m.encoding;
        ++t.count;
        absorb(m, true);
      }
    } catch (const BagError& e) { deferred = e.what(); }
  }
  std::vector<std::string> image_topics, info_topics;
  for (const auto& [name, t] : topics) {
    if (t.count == 0) continue;
    if (is_type(t.type, "sensor_msgs", "Image") || is_type(t.type, "sensor_msgs", "CompressedImage"))
      image_topics.push_back(name);
    if (is_type(t.type, "sensor_msgs", "CameraInfo")) info_topics.push_back(name);
  }
  if (deferred && image_topics.empty()) throw BagError(*deferred);
  choose_image_topic(topics, image_topics);
  choose_camera_info_topic(info_topics);
  if (!options_.odom_topic.empty() &&
      (!topics.count(options_.odom_topic) || !is_type(topics[options_.odom_topic].type, "nav_msgs", "Odometry")))
    throw BagError(path + ": --odom-topic " + options_.odom_topic + ": no nav_msgs/msg/Odometry topic of that name");
  bool has_tf = !tf_.empty();
  for (const char* t : {"/tf", "/tf_static"})
    has_tf |= streaming_ && topics.count(t) && topics[t].count > 0 && is_type(topics[t].type, "tf2_msgs", "TFMessage");
  has_tf_ = has_tf && options_.tf_world != "none";
  if (!options_.tf_world.empty() && options_.tf_world != "none" && !has_tf)
    throw BagError(path + ": --tf-frames " + options_.tf_world + ":" + options_.tf_camera +
                   ": the bag has no TF (tf2_msgs/msg/TFMessage on /tf or /tf_static)");
  if (streaming_) {
    // Read up to the first image and the calibration (recorders publish it beside the images).
    while ((queue_.empty() || (!camera_info_topic_.empty() && !infos_.count(camera_info_topic_))) && read_one()) {}
    if (queue_.empty() || (!camera_info_topic_.empty() && !infos_.count(camera_info_topic_)))
      throw BagError(deferred_ ? *deferred_
                               : path + ": topic " + (queue_.empty() ? image_topic_ : camera_info_topic_) +
                                     ": the summary counts messages the file does not hold");
  }
  read_calibration_and_size();
  first_image_.clear();
  if (!streaming_) reader_ = std::make_unique<BagReader>(path);
}

void BagFrameSource::choose_image_topic(std::map<std::string, BagTopic>& topics,
                                        const std::vector<std::string>& image_topics) {
  const std::string& path = path_;
  if (!options_.image_topic.empty()) {
    if (!topics.count(options_.image_topic))
      throw BagError(path + ": --image-topic " + options_.image_topic +
                     ": no such topic (image topics: " + list_topics(image_topics) + ")");
    if (std::find(image_topics.begin(), image_topics.end(), options_.image_topic) == image_topics.end())
      throw BagError(path + ": --image-topic " + options_.image_topic + " is " + topics[options_.image_topic].type +
                     ", not sensor_msgs/msg/Image or CompressedImage (with messages)");
    image_topic_ = options_.image_topic;
  } else if (image_topics.size() == 1) {
    image_topic_ = image_topics.front();
  } else {
    throw BagError(path + ": " +
                   (image_topics.empty()
                        ? std::string("no image topic (sensor_msgs/msg/Image or CompressedImage)")
                        : "several image topics (" + list_topics(image_topics) + "): choose one with --image-topic"));
  }
  image_type_ = topics[image_topic_].type;
  if (!serialization_of(topics[image_topic_].serialization_format, image_serialization_))
    throw BagError(path + ": topic " + image_topic_ + " has message encoding '" +
                   config::printable(topics[image_topic_].serialization_format) +
                   "': images are decoded from cdr (ROS 2) or ros1");
  compressed_ = is_type(image_type_, "sensor_msgs", "CompressedImage");
  images_ = topics[image_topic_].count;
}

void BagFrameSource::choose_camera_info_topic(const std::vector<std::string>& info_topics) {
  const std::string& path = path_;
  auto has_info = [&](const std::string& name) {
    return std::find(info_topics.begin(), info_topics.end(), name) != info_topics.end();
  };

  if (!options_.camera_info_topic.empty()) {
    if (!has_info(options_.camera_info_topic))
      throw BagError(path + ": --camera-info-topic " + options_.camera_info_topic +
                     ": no CameraInfo message on it (CameraInfo topics: " + list_topics(info_topics) + ")");
    camera_info_topic_ = options_.camera_info_topic;
  } else {
    std::string ns = image_topic_;
    for (const char* tail : {"/compressed", "/image_raw", "/image_rect", "/image_color", "/image_mono", "/image"})
      if (ns.size() > std::strlen(tail) && ns.compare(ns.size() - std::strlen(tail), std::strlen(tail), tail) == 0)
        ns.erase(ns.size() - std::strlen(tail));
    if (has_info(ns + "/camera_info"))
      camera_info_topic_ = ns + "/camera_info";
    else if (info_topics.size() == 1)
      camera_info_topic_ = info_topics.front();
  }
}

void BagFrameSource::read_calibration_and_size() {
  const std::string& path = path_;
  if (!camera_info_topic_.empty()) {
    try {
      camera_info_ = camera_model_of(infos_.at(camera_info_topic_));
    } catch (const RosMessageError& e) { throw BagError(path + ": topic " + camera_info_topic_ + ": " + e.what()); }
  }
  // The size, from the first image.
  const std::uint8_t* first = streaming_ ? queue_.front().data.data : first_image_[image_topic_].data();
  const std::size_t first_size = streaming_ ? queue_.front().data.total() : first_image_[image_topic_].size();
  try {
    const cv::Mat img = compressed_
                            ? compressed_to_mat(decode_compressed_image(first, first_size, image_serialization_))
                            : image_to_mat(decode_image(first, first_size, image_serialization_));
    size_ = img.size();
  } catch (const RosMessageError& e) {
    throw BagError(path + ": topic " + image_topic_ + " (" + image_type_ + "), its first message: " + e.what());
  }
}

BagFrameSource::~BagFrameSource() = default;

// The reading pass (the only one, or the second) meets every warning the first met.
std::vector<std::string> BagFrameSource::warnings() const { return reader_->warnings(); }

bool BagFrameSource::pose_at(std::int64_t t, const std::string& frame_id, CameraPose& pose) {
  // Yaw and tilt from the optical axis (z) in the world; pan is what TF adds to odometry's heading.
  double heading = 0, yaw = 0, tilt = 0;
  bool have_heading = false, have_camera = false;
  if (!odometry_.empty()) {
    auto hi = std::lower_bound(odometry_.begin(), odometry_.end(), t,
                               [](const auto& o, std::int64_t at) { return o.first < at; });
    if (hi == odometry_.end()) --hi;
    auto lo = hi == odometry_.begin() ? hi : hi - 1;
    const double f =
        hi->first == lo->first ? 0.0 : std::clamp(double(t - lo->first) / double(hi->first - lo->first), 0.0, 1.0);
    heading = yaw_of(lo->second.orientation.slerp(f, hi->second.orientation));
    have_heading = true;
  }
  if (has_tf_) {
    // The world: as given, else the root of the camera frame's tree (TF by default).
    const std::string camera = options_.tf_camera.empty() ? frame_id : options_.tf_camera;
    const std::string world = options_.tf_world.empty() ? tf_.root_of(camera) : options_.tf_world;
    std::optional<Eigen::Isometry3d> T;
    if (!world.empty()) T = tf_.lookup(world, camera, t, 200'000'000);
    if (T) {
      const Eigen::Vector3d z = T->linear().col(2);
      yaw = std::atan2(z.y(), z.x());
      tilt = std::asin(std::clamp(-z.z(), -1.0, 1.0));
      have_camera = true;
      tf_used_ = camera + " in " + world;
    } else if (!options_.tf_world.empty()) {
      return false;  // the frames asked for do not join at this time
    }
  }
  if (!have_heading && !have_camera) return false;
  if (!have_camera) yaw = heading;
  if (!have_heading) heading = yaw;
  pose = CameraPose::of(heading, std::remainder(yaw - heading, 2 * M_PI), tilt);
  return true;
}

bool BagFrameSource::next(Frame& frame) {
  if (streaming_) {
    while (queue_.empty() && read_one()) {}
    if (queue_.empty()) {
      if (deferred_) throw BagError(*deferred_);
      return false;
    }
    // The transforms and odometry of the second after the image, for its interpolation.
    if (has_tf_ || !options_.odom_topic.empty())
      while (last_log_ < queue_.front().log_time + 1'000'000'000 && read_one()) {}
    const Queued q = std::move(queue_.front());
    queue_.pop_front();
    return emit(q.data.data, q.data.total(), q.log_time, q.where, frame, &q.data);
  }
  BagMessage m;
  while (reader_->next(m))
    if (*m.topic == image_topic_) return emit(m.data, m.size, m.log_time, m.where, frame);
  return false;
}

bool BagFrameSource::emit(const std::uint8_t* data, std::size_t size, std::int64_t log_time, const std::string& where,
                          Frame& frame, const cv::Mat* owner) {
  RosHeader header;
  cv::Mat image;
  bool lossy = false;
  try {
    if (compressed_) {
      const RosCompressedImage c = decode_compressed_image(data, size, image_serialization_);
      header = c.header;
      image = compressed_to_mat(c);
      lossy = is_lossy_jpeg(c.data, c.size);
    } else {
      const RosImage r = decode_image(data, size, image_serialization_);
      header = r.header;
      const int channels = r.encoding == "mono8" ? 1 : r.encoding == "bgr8" ? 3 : 0;
      if (owner && channels && r.width > 0 && r.height > 0 && r.step == r.width * std::uint32_t(channels) &&
          std::size_t(r.step) * r.height <= r.size) {
        // The image as it lies in the message: no copy (the frame keeps the message alive).
        const int begin = static_cast<int>(r.data - owner->data);
        image = owner->colRange(begin, begin + static_cast<int>(r.step * r.height))
                    .reshape(channels, static_cast<int>(r.height));
      } else {
        image = image_to_mat(r);
      }
    }
  } catch (const RosMessageError& e) {
    throw ImageError(where + ": topic " + image_topic_ + " (" + image_type_ + "): " + e.what());
  }
  if (image.size() != size_)
    throw ImageError(where + ": topic " + image_topic_ + ": image of " + std::to_string(image.cols) + "x" +
                     std::to_string(image.rows) + " after " + std::to_string(size_.width) + "x" +
                     std::to_string(size_.height) + " ones");
  const std::int64_t stamp = header.stamp.zero() ? log_time : header.stamp.nanoseconds();
  if (stamp <= last_stamp_)
    throw ImageError(where + ": topic " + image_topic_ + ": stamp " + std::to_string(stamp * 1e-9) +
                     " s does not come after the previous image's " + std::to_string(last_stamp_ * 1e-9) +
                     " s (stamps must increase)");
  last_stamp_ = stamp;
  frame = Frame{};
  frame.image = image;
  frame.lossy = lossy;
  frame.time = double(stamp) * 1e-9;
  if (!pose_at(stamp, header.frame_id, frame.pose)) frame.pose = CameraPose{};
  ++index_;
  return true;
}

}  // namespace enclose::io
