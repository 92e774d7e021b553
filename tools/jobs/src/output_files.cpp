#include "enclose/jobs/output_files.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/file.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <iostream>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <sstream>
#include <cstring>

#include "enclose/jobs/output_level.hpp"
#include "enclose/sim/report.hpp"

namespace fs = std::filesystem;

namespace enclose::jobs {

std::string write_error(const fs::path& path) {
  return path.string() + ": cannot write (" + (errno ? std::strerror(errno) : "the stream failed") + ")";
}

void write_text(const fs::path& p, const std::string& text) {
  verbose_note("writing " + p.string());
  try {
    sim::write_file_atomically(p.string(), text);
  } catch (const std::runtime_error& e) {
    throw OutputError(e.what());  // a runtime failure: exit 1
  }
}

RowFile::RowFile(const fs::path& path, int precision) : path_(path) {
  verbose_note("writing " + path.string() + " (row by row)");
  out_.precision(precision);
  // An earlier run's file goes now: the new one appears with its first rows (flush()).
  std::error_code ec;
  fs::remove(path, ec);
}

namespace {

/// Writes all of `text` to `fd`; false (errno set) on a failed write.
bool write_all(int fd, const std::string& text) {
  for (std::size_t at = 0; at < text.size();) {
    const ssize_t n = ::write(fd, text.data() + at, text.size() - at);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    at += static_cast<std::size_t>(n);
  }
  return true;
}

}  // namespace

void RowFile::flush() { write_rows(false); }

void RowFile::write_rows(bool sync) {
  if (closed_) return;
  const std::string text = out_.str();
  out_.str("");
  auto fail = [&](const std::string& why) {
    // A failed write may have put part of a row on disk: cut back to the last whole one.
    if (fd_ >= 0 && ::ftruncate(fd_, static_cast<off_t>(committed_)) != 0) {}
    throw OutputError(path_.string() + ": cannot write (" + why + ")");
  };
  if (fd_ < 0) {
    if (text.empty()) return;  // nothing yet: the file appears with its first bytes, never empty
    // The first rows (the header) are written as a whole file is, on disk before the file
    // takes its name: it is absent or holds at least its header, never empty or torn.
    try {
      fd_ = sim::write_whole_file_and_keep(path_.string(), text);
    } catch (const sim::RunError& e) { throw OutputError(e.what()); }
    committed_ += text.size();
    last_sync_ = std::chrono::steady_clock::now();
    return;
  }
  // The checkpoint: the rows written so far on disk (fdatasync: the data and the size,
  // not the times), so a power cut keeps them whole. At most one a second: a run that
  // writes a row per output sample would otherwise wait on the disk for each.
  const auto now = std::chrono::steady_clock::now();
  sync = sync || now - last_sync_ >= std::chrono::seconds(1);
  if (!write_all(fd_, text) || (sync && ::fdatasync(fd_) != 0)) fail(std::strerror(errno));
  committed_ += text.size();
  if (sync) last_sync_ = now;
}

void RowFile::close() {
  write_rows(true);
  if (closed_) return;
  closed_ = true;
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) throw OutputError(path_.string() + ": cannot write (" + std::strerror(errno) + ")");
}

RowFile::~RowFile() {
  if (closed_) return;
  // A command ending early keeps its whole rows: what is buffered is written if it can
  // be, and cut back to the last whole row if that fails part-way.
  try {
    write_rows(true);
  } catch (const OutputError&) {}
  if (fd_ >= 0) ::close(fd_);
}

FolderLock::FolderLock(const fs::path& dir, const std::string& what) : path_(dir / ".lock") {
  // flock on an open descriptor: the kernel holds it for this process and drops it when
  // the process dies however it dies, so the lock cannot be stolen (a pid written into a
  // file after creating it left a moment in which a second process read pid 0, called the
  // lock stale and removed it). The pid and host in the file name the owner.
  char host[256] = {};
  gethostname(host, sizeof host - 1);
  // The owner the file names (pid 0: none written yet), and the refusal that names it.
  long pid = 0;
  std::string owner_host;
  auto read_owner = [&] {
    pid = 0, owner_host.clear();
    std::ifstream(path_) >> pid >> owner_host;
  };
  auto in_use = [&] {
    return std::runtime_error(dir.string() + ": in use by another " + what +
                              (pid > 0 ? " (pid " + std::to_string(pid) + " on " + owner_host + ", lock " : " (lock ") +
                              path_.string() + ")");
  };
  for (int attempt = 0; attempt < 100; ++attempt) {
    const int fd = ::open(path_.c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0644);
    if (fd < 0) throw OutputError(path_.string() + ": cannot create the lock (" + std::strerror(errno) + ")");
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      read_owner();
      ::close(fd);
      if (err != EWOULDBLOCK) throw OutputError(path_.string() + ": cannot take the lock (" + std::strerror(err) + ")");
      throw in_use();
    }
    // The holder before us removes the file as it lets go: locked, it must still be the
    // file the path names, else another process may lock the new one; then try again.
    struct stat held {
    }, named{};
    if (::fstat(fd, &held) != 0 || ::stat(path_.c_str(), &named) != 0 || held.st_ino != named.st_ino ||
        held.st_dev != named.st_dev) {
      ::close(fd);
      continue;
    }
    // A file that names a live process on this host (or one on another host, which
    // cannot be asked) is that process's lock even unlocked: a writer that keeps its pid
    // in the file and no flock, or an older enclose. Only a dead owner's file is taken.
    read_owner();
    const bool other_owner = pid > 0 && pid != ::getpid() &&
                             (owner_host != host || ::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM);
    if (other_owner) {
      ::close(fd);
      throw in_use();
    }
    const std::string text = std::to_string(::getpid()) + " " + host + "\n";
    if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, text.data(), text.size(), 0) != static_cast<ssize_t>(text.size())) {
      ::close(fd);
      throw OutputError(write_error(path_));
    }
    fd_ = fd;
    return;
  }
  throw OutputError(path_.string() + ": cannot take the lock (its file kept being replaced)");
}

FolderLock::~FolderLock() {
  if (fd_ < 0) return;
  // Removed while still locked, so no process can lock the old file after this one.
  std::error_code ec;
  fs::remove(path_, ec);
  ::close(fd_);
}

namespace {
std::atomic<bool> g_stop_requested{false};
volatile std::sig_atomic_t g_stop_signal = SIGINT;
extern "C" void on_stop_signal(int sig) {
  g_stop_signal = sig;
  g_stop_requested.store(true);
}
struct sigaction g_previous_int {
}, g_previous_term{};
}  // namespace

void StopSignals::install() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

StopSignals::StopSignals() {
  g_stop_requested.store(false);
  g_stop_signal = SIGINT;
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;
  sigaction(SIGINT, &sa, &g_previous_int);
  sigaction(SIGTERM, &sa, &g_previous_term);
}

StopSignals::~StopSignals() {
  sigaction(SIGINT, &g_previous_int, nullptr);
  sigaction(SIGTERM, &g_previous_term, nullptr);
}

const std::atomic<bool>* stop_flag() { return &g_stop_requested; }
bool StopSignals::requested() const { return g_stop_requested.load(); }
const std::atomic<bool>* StopSignals::flag() const { return &g_stop_requested; }
int StopSignals::exit_code() const { return 128 + g_stop_signal; }

void clear_outputs(const fs::path& dir, const std::vector<std::string>& names) {
  for (const std::string& n : names) {
    std::error_code ec;
    fs::remove_all(dir / n, ec);  // a folder (dataset make's images/) goes with what it holds
    if (ec) throw OutputError((dir / n).string() + ": cannot remove the earlier run's file (" + ec.message() + ")");
    // A run killed between naming a replacement and renaming it over the old file leaves
    // its temporary (sim::write_file_atomically): whole, but not an output.
    fs::remove(dir / ("." + n + ".tmp"), ec);
  }
}

namespace {

/// OpenCV's video writer says only that it failed; the OS error its failing write left in
/// errno is the reason, when it is a write's error (any other errno may be older than
/// the failure, and would mislead).
std::string os_reason() {
  const int e = errno;
  const bool write_error = e == ENOSPC || e == EIO || e == EDQUOT || e == EFBIG || e == EROFS;
  return write_error ? std::string(" (") + std::strerror(e) + ")" : std::string();
}

}  // namespace

cv::VideoWriter open_mp4v_writer(const fs::path& p, double fps, cv::Size size) {
  errno = 0;
  cv::VideoWriter w(p.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('m', 'p', '4', 'v'), fps, size);
  if (!w.isOpened())
    throw OutputError(p.string() + ": cannot open for writing an MP4 (OpenCV FFmpeg backend)" + os_reason());
  return w;
}

void check_video_written(const fs::path& p, std::size_t frames) {
  const std::string reason = os_reason();  // what the writer's last failed call left
  cv::VideoCapture back(p.string(), cv::CAP_FFMPEG);
  const double n = back.isOpened() ? back.get(cv::CAP_PROP_FRAME_COUNT) : -1;
  back.release();
  if (!(n >= static_cast<double>(frames))) {
    // A container cut short has no index and plays nowhere: it goes, and the error says so.
    std::error_code ec;
    fs::remove(p, ec);
    throw OutputError(
        p.string() + ": the video was not written whole (" + std::to_string(frames) + " frames written, " +
        (n < 0 ? std::string("the file does not open") : std::to_string(static_cast<long>(n)) + " readable") +
        "; disk full?), removed" + reason);
  }
}

void make_output_dir(const std::string& dir, const std::string& option) {
  const fs::path p = fs::absolute(dir);
  verbose_note(option + ": " + p.string());
  const fs::path parent = p.parent_path();
  if (!fs::is_directory(parent))
    throw std::runtime_error(option + " = '" + dir + "': its parent folder '" + parent.string() + "' does not exist");
  std::error_code ec;
  fs::create_directory(p, ec);
  if (ec || !fs::is_directory(p))
    throw std::runtime_error(option + " = '" + dir + "': cannot create the folder (" + ec.message() + ")");
}

std::string read_text_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path.string() + ": cannot open (" + std::strerror(errno) + ")");
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

std::string default_out(const std::string& name) {
  std::error_code ec;
  fs::create_directories("runs", ec);
  if (ec)
    throw std::runtime_error("--out: not given, and its default folder runs/ cannot be created (" + ec.message() + ")");
  return "runs/" + name;
}

}  // namespace enclose::jobs
