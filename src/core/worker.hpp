#pragma once
// Internal: a second thread that runs one job at a time for a hot loop split in two (the projector's
// two readbacks, the classifier's pixel pass, reconstruction's pixel passes through splitInTwo). It sleeps between jobs; a job is passed by reference,
// without allocating. The caller starts a job, does its own half, then waits.
#include <condition_variable>
#include <exception>
#include <memory>
#include <mutex>
#include <thread>
#include <utility>

namespace facet::core {

class Worker {
 public:
  Worker() : thread_([this] { loop(); }) {}
  /// A worker where the machine has a second hardware thread, else null (callers then do the job themselves).
  static std::unique_ptr<Worker> ifSecondCore() {
    return std::thread::hardware_concurrency() > 1 ? std::make_unique<Worker>() : nullptr;
  }
  ~Worker() {
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    wake_.notify_one();
    thread_.join();
  }
  Worker(const Worker&) = delete;
  Worker& operator=(const Worker&) = delete;

  /// Runs job() on the worker; `job` must not throw and must live until wait() returns.
  template <typename F>
  void start(F& job) {
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      run_ = [](void* f) { (*static_cast<F*>(f))(); };
      job_ = &job;
      pending_ = true;
    }
    wake_.notify_one();
  }
  void wait() {
    std::unique_lock<std::mutex> lock(mutex_);
    done_.wait(lock, [&] { return !pending_; });
  }

 private:
  void loop() {
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      wake_.wait(lock, [&] { return pending_ || stop_; });
      if (stop_) return;
      lock.unlock();
      run_(job_);
      lock.lock();
      pending_ = false;
      done_.notify_all();
    }
  }

  std::mutex mutex_;
  std::condition_variable wake_, done_;
  void (*run_)(void*) = nullptr;
  void* job_ = nullptr;
  bool pending_ = false;
  bool stop_ = false;
  std::thread thread_;
};

/// The calling thread's own second thread, made on its first use (null on a one-core machine); it
/// lives until the calling thread ends.
inline Worker* secondCoreOfThisThread() {
  thread_local const std::unique_ptr<Worker> worker = Worker::ifSecondCore();
  return worker.get();
}

/// Runs job(0) on this thread and job(1) on `worker` (both here when it is null), then rethrows what
/// either half threw. For a pass split into two halves that write disjoint data.
template <typename F>
void splitInTwo(Worker* worker, F&& job) {
  if (worker == nullptr) {
    job(0);
    job(1);
    return;
  }
  std::exception_ptr error;
  auto second = [&]() noexcept {
    try {
      job(1);
    } catch (...) {
      error = std::current_exception();
    }
  };
  worker->start(second);
  try {
    job(0);
  } catch (...) {
    worker->wait();
    throw;
  }
  worker->wait();
  if (error) std::rethrow_exception(error);
}

/// The same on the calling thread's own second thread.
template <typename F>
void splitInTwo(F&& job) {
  splitInTwo(secondCoreOfThisThread(), std::forward<F>(job));
}

}  // namespace facet::core
