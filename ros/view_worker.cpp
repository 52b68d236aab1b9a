// The tracker behind a drop-oldest queue and one worker thread: see view_worker.hpp.
#include "view_worker.hpp"

#include <fmt/format.h>

#include <exception>

namespace facet::rosio {
namespace {

std::size_t checkedQueueSize(std::size_t queue_size) {
  if (queue_size < 1) throw Error("ViewWorker: queue_size must be at least 1");
  return queue_size;
}

std::string describe(const Error& e) { return fmt::format("{} ({})", e.what(), errorCodeName(e.code())); }

}  // namespace

ViewWorker::ViewWorker(TrackerConfig config, brep::ObjectDatabase database, std::size_t queue_size,
                       ResultCallback on_result)
    : queue_size_(checkedQueueSize(queue_size)),
      config_(config),
      tracker_(std::move(config), std::move(database)),
      on_result_(std::move(on_result)) {
  thread_ = std::thread([this] { run(); });
}

ViewWorker::~ViewWorker() { stop(); }

void ViewWorker::submit(ViewJob job) {
  {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    if (stopping_) return;
    while (queue_.size() >= queue_size_) {
      queue_.pop_front();
      ++dropped_;
    }
    queue_.push_back(std::move(job));
  }
  queue_cv_.notify_one();
}

void ViewWorker::stop() {
  {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    stopping_ = true;
    queue_.clear();
  }
  queue_cv_.notify_all();
  idle_cv_.notify_all();
  std::lock_guard<std::mutex> join_lock(join_mutex_);
  if (thread_.joinable()) thread_.join();
}

void ViewWorker::waitIdle() {
  std::unique_lock<std::mutex> lock(queue_mutex_);
  idle_cv_.wait(lock, [this] { return stopping_ || (queue_.empty() && !busy_); });
}

std::size_t ViewWorker::dropped() const {
  std::lock_guard<std::mutex> lock(queue_mutex_);
  return dropped_;
}

std::size_t ViewWorker::waiting() const {
  std::lock_guard<std::mutex> lock(queue_mutex_);
  return queue_.size();
}

void ViewWorker::save(const std::filesystem::path& path) const {
  std::lock_guard<std::mutex> lock(tracker_mutex_);
  tracker_.save(path);
}

void ViewWorker::load(const std::filesystem::path& path) {
  std::lock_guard<std::mutex> lock(tracker_mutex_);
  tracker_.load(path);
  world_.reset();  // the loaded world: copied at the next job
}

brep::BRep ViewWorker::world() const {
  std::lock_guard<std::mutex> lock(tracker_mutex_);
  return tracker_.world();
}

std::uint32_t ViewWorker::views() const {
  std::lock_guard<std::mutex> lock(tracker_mutex_);
  return tracker_.views();
}

std::vector<recog::Recognition> ViewWorker::recognitions() const {
  std::lock_guard<std::mutex> lock(tracker_mutex_);
  return tracker_.recognitions();
}

void ViewWorker::run() {
  for (;;) {
    ViewJob job;
    std::size_t dropped_so_far = 0;
    {
      std::unique_lock<std::mutex> lock(queue_mutex_);
      queue_cv_.wait(lock, [this] { return stopping_ || !queue_.empty(); });
      if (stopping_) break;
      job = std::move(queue_.front());
      queue_.pop_front();
      dropped_so_far = dropped_;
      busy_ = true;
    }
    const ViewOutcome outcome = integrate(job, dropped_so_far);
    if (on_result_) {
      try {
        on_result_(outcome);
      } catch (const std::exception&) {
        // The callback's own failure (documented: dropped); the next view goes on.
      }
    }
    {
      std::lock_guard<std::mutex> lock(queue_mutex_);
      busy_ = false;
    }
    idle_cv_.notify_all();
  }
  {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    busy_ = false;
  }
  idle_cv_.notify_all();
}

// The pose first (it may wait for tf), outside the tracker's mutex; then the integration under it.
ViewOutcome ViewWorker::integrate(ViewJob& job, std::size_t dropped_so_far) {
  ViewOutcome out;
  out.label = job.label;
  out.stamp_s = job.stamp_s;
  out.dropped_so_far = dropped_so_far;
  std::optional<Eigen::Isometry3d> T_world_cam;
  try {
    if (!job.pose) throw Error(fmt::format("view {}: no pose lookup", job.label));
    T_world_cam = job.pose();
  } catch (const Error& e) {
    out.error = describe(e);
    out.code = e.code();
  } catch (const std::exception& e) {
    out.error = fmt::format("view {}: pose lookup failed: {}", job.label, e.what());
  }
  std::lock_guard<std::mutex> lock(tracker_mutex_);
  if (!world_) world_ = std::make_shared<const brep::BRep>(tracker_.world());
  out.world_before = world_;
  if (T_world_cam) {
    try {
      out.report = tracker_.integrate(job.cloud, *T_world_cam, {}, job.stamp_s);
    } catch (const Error& e) {
      out.error = describe(e);
      out.code = e.code();
    } catch (const std::exception& e) {
      out.error = fmt::format("view {}: {}", job.label, e.what());
    }
  }
  if (out.report) world_ = std::make_shared<const brep::BRep>(tracker_.world());
  out.world = world_;
  return out;
}

}  // namespace facet::rosio
