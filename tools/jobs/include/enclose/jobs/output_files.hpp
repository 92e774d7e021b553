#pragma once
/// @file
/// Outputs that are never lost or silently wrong: whole-file results written to a temporary
// name and renamed, row files that reach the disk only in whole rows and fail the command
// at the first write error, and an output folder owned by one process at a time.
#include <atomic>
#include <csignal>
#include <cstdint>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <opencv2/videoio.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace enclose::jobs {

/// A file could not be written: the message names it and the OS error. Exit code 1.
class OutputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The message for a failed write of `path`, with errno's text.
std::string write_error(const std::filesystem::path& path);

/// A row file (CSV): its buffer is large enough that the stream never writes on its own,
/// so the file grows only at flush(), which callers issue between rows; a failed write or
/// flush throws OutputError naming the file and cuts the file back to its last whole row.
/// After any kill the file ends on a whole row.
class RowFile {
 public:
  /// `precision`: significant digits of numbers written through stream(). An earlier
  /// file of that name is removed; the new one appears, header and all, at the first
  /// flush().
  explicit RowFile(const std::filesystem::path& path, int precision = 6);
  /// Writes what is left (a command that ends early still keeps its whole rows); if that
  /// fails part-way, the file is cut back to its last whole row.
  ~RowFile();
  RowFile(const RowFile&) = delete;
  RowFile& operator=(const RowFile&) = delete;
  std::ostream& stream() { return out_; }
  /// Writes what is buffered (whole rows), and fdatasync's the file where the last
  /// checkpoint is a second old or more (after one, a power cut keeps those rows).
  /// Throws OutputError on failure, the file cut back to its last whole row.
  void flush();
  /// The last checkpoint, then the file closed; OutputError naming it when any fails.
  /// (The destructor closes quietly: a command that stops on an error keeps its rows.)
  void close();
  const std::filesystem::path& path() const { return path_; }

 private:
  void write_rows(bool sync);
  std::filesystem::path path_;
  std::ostringstream out_;  ///< rows not yet written
  int fd_ = -1;             ///< the file, from the first flush()
  bool closed_ = false;
  std::chrono::steady_clock::time_point last_sync_;
  std::uintmax_t committed_ = 0;  ///< bytes on disk after the last successful flush
};

/// The output folder's owner: .lock, held with flock(LOCK_EX) on an open descriptor from
/// before the first write to the end (the kernel lets go when the process dies, however it
/// dies), its pid and host written in it. A second writer is refused with a message naming
/// the owner: while the lock is held, or while the file names a live process on this host
/// (or any on another); a file whose process is dead on this host is taken over.
class FolderLock {
 public:
  FolderLock(const std::filesystem::path& dir, const std::string& what);
  ~FolderLock();
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

 private:
  std::filesystem::path path_;
  int fd_ = -1;  ///< the locked descriptor, held until destruction
};

/// One signal policy for every long-running subcommand: while alive, SIGINT and SIGTERM
/// ask the command to stop at its next frame or step (installed without SA_RESTART, so a
/// blocking wait wakes up); the command then closes what it writes, marks its summary
/// interrupted and exits exit_code(): 130 for SIGINT, 143 for SIGTERM. The previous
/// handlers come back at destruction.
class StopSignals {
 public:
  StopSignals();
  ~StopSignals();
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;
  bool requested() const;
  const std::atomic<bool>* flag() const;
  int exit_code() const;
  /// For a forked worker: the same handlers, nothing to restore.
  static void install();
};

/// The flag the handlers set (one per process), for code that has no StopSignals at hand.
const std::atomic<bool>* stop_flag();

/// An MPEG-4 Part 2 (mp4v) MP4 through OpenCV's FFmpeg backend, for footage that replay
/// measures (footage make's clip.mp4 keeps the codec its accuracy figures were measured
/// with; videos for people are H.264, h264_writer.hpp); OutputError if it cannot.
cv::VideoWriter open_mp4v_writer(const std::filesystem::path& path, double fps, cv::Size size);

/// FFmpeg reports no write errors to OpenCV: the closed file is opened again and must
/// hold `frames` frames, else OutputError (a full disk fails the command, not silently).
void check_video_written(const std::filesystem::path& path, std::size_t frames);

/// Writes `text` to `path` atomically (a temporary renamed over it); OutputError naming
/// the file when it cannot.
void write_text(const std::filesystem::path& path, const std::string& text);

/// Creates `dir` (its parent must exist); std::runtime_error naming `option` (the flag or
/// field it came from) when it cannot.
void make_output_dir(const std::string& dir, const std::string& option);

/// The whole of a file (to copy an input into an output folder atomically).
std::string read_text_file(const std::filesystem::path& path);

/// Removes `names` (files, or folders with what they hold) from `dir` where present, so no file of an earlier run
/// survives beside this run's; throws OutputError when one cannot be removed.
void clear_outputs(const std::filesystem::path& dir, const std::vector<std::string>& names);

/// The --out default, one rule for every job: runs/NAME, NAME being the input's name
/// (the scenario's, the sweep's, the image set's, the footage's) and, for a job that
/// does not make a run, what it makes (_render, _footage, _replay, _edge_bench). Creates runs/.
std::string default_out(const std::string& name);

}  // namespace enclose::jobs
