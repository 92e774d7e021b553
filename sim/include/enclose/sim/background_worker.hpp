#pragma once
// One background thread that runs submitted jobs in order; wait() blocks until all have
// run and rethrows the first exception a job threw. The vision loop perceives robot i's
// frame here while the main thread renders robot i + 1's; the vision run's video draws and
// encodes its frames on one (wait_for_room() bounds how far it may fall behind).
#include <condition_variable>
#include <deque>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>

namespace enclose::sim {

class BackgroundWorker {
 public:
  BackgroundWorker() : thread_([this] { run(); }) {}
  ~BackgroundWorker() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stopping_ = true;
    }
    wake_.notify_all();
    thread_.join();
  }
  BackgroundWorker(const BackgroundWorker&) = delete;
  BackgroundWorker& operator=(const BackgroundWorker&) = delete;

  void submit(std::function<void()> job) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      jobs_.push_back(std::move(job));
      ++pending_;
    }
    wake_.notify_all();
  }

  /// Blocks until every submitted job has run, dropping any error: for unwinding, when
  /// the jobs reference the caller's stack and must finish before it goes.
  void drain() noexcept {
    std::unique_lock<std::mutex> lock(mutex_);
    done_.wait(lock, [this] { return pending_ == 0; });
    error_ = nullptr;
  }

  /// While alive, the caller's frame cannot be left with jobs of it still running: its
  /// destructor drains the worker (declare it after the locals the jobs use).
  class DrainOnExit {
   public:
    explicit DrainOnExit(BackgroundWorker& worker) : worker_(worker) {}
    ~DrainOnExit() { worker_.drain(); }
    DrainOnExit(const DrainOnExit&) = delete;
    DrainOnExit& operator=(const DrainOnExit&) = delete;

   private:
    BackgroundWorker& worker_;
  };

  void wait() { wait_for_room(0); }

  /// Blocks until at most `pending` jobs are waiting or running, and rethrows the first
  /// error a job threw.
  void wait_for_room(int pending) {
    std::unique_lock<std::mutex> lock(mutex_);
    done_.wait(lock, [this, pending] { return pending_ <= pending; });
    if (error_) {
      std::exception_ptr e = error_;
      error_ = nullptr;
      std::rethrow_exception(e);
    }
  }

 private:
  void run() {
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      wake_.wait(lock, [this] { return stopping_ || !jobs_.empty(); });
      if (jobs_.empty()) return;  // stopping, nothing left
      std::function<void()> job = std::move(jobs_.front());
      jobs_.pop_front();
      lock.unlock();
      std::exception_ptr failure;
      try {
        job();
      } catch (...) { failure = std::current_exception(); }
      lock.lock();
      if (failure && !error_) error_ = failure;
      --pending_;
      done_.notify_all();
    }
  }

  std::mutex mutex_;
  std::condition_variable wake_, done_;
  std::deque<std::function<void()>> jobs_;
  int pending_ = 0;
  bool stopping_ = false;
  std::exception_ptr error_;
  std::thread thread_;  // last: starts after the members it uses exist
};

}  // namespace enclose::sim
