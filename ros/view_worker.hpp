#pragma once
/// @file
/// One SceneTracker behind a bounded queue and one worker thread, without ROS, so that the ROS 1 node
/// and a ROS 2 port share it: a subscription callback turns a message into a Job and submits it; the
/// worker integrates the jobs in order and hands each Outcome to a callback.
///
/// The queue holds at most `queue_size` waiting jobs. When a job arrives at a full queue, the OLDEST
/// waiting job is dropped (and counted): a robot controller wants the newest view, and submit() never
/// waits for a view being integrated. The job in progress is never dropped.

#include <facet/brep/brep.hpp>
#include <facet/brep/database.hpp>
#include <facet/core/error.hpp>
#include <facet/recog/recognizer.hpp>
#include <facet/recon/cloud.hpp>
#include <facet/tracker/tracker.hpp>

#include <Eigen/Geometry>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace facet::rosio {

/// One view to integrate.
struct ViewJob {
  std::string label;            ///< for reports ("frame-000003")
  double stamp_s = 0.0;         ///< the view's time stamp, seconds (ViewReport's time_s)
  recon::OrganizedCloud cloud;  ///< camera frame, the tracker camera's grid
  /// T_world_cam at the view's stamp, called on the worker thread (so a tf lookup may wait there);
  /// it may throw facet::Error, which fails the view.
  std::function<Eigen::Isometry3d()> pose;
};

/// What became of one job.
struct ViewOutcome {
  std::string label;
  double stamp_s = 0.0;
  /// The tracker's report; empty when the view failed (then `error` says why).
  std::optional<ViewReport> report;
  /// The facet::Error's message with its code's name ("...: registration refused view 4: ... (refused)");
  /// empty on success.
  std::string error;
  std::optional<ErrorCode> code;  ///< the failed view's error code (none for success or a non-facet error)
  /// The tracker's world before and after the view, e.g. for nbv::Planner::observe; shared, not
  /// copied: a view's world_before is the last view's world, and a failed view's world is its
  /// world_before (the tracker is transactional). One copy of the world per integrated view.
  std::shared_ptr<const brep::BRep> world_before;
  std::shared_ptr<const brep::BRep> world;
  std::size_t dropped_so_far = 0;  ///< jobs dropped from the full queue before the worker took this one
};

/// A SceneTracker with its own worker thread. Every method is thread-safe; those that read or change
/// the tracker take its mutex, so none of them runs while a view is being integrated (they wait for it).
class ViewWorker {
 public:
  using ResultCallback = std::function<void(const ViewOutcome&)>;

  /// Builds the tracker (SceneTracker's constructor: throws facet::Error, e.g. kBackend when no
  /// Vulkan device opens) and starts the worker. @param queue_size waiting jobs kept, at least 1
  /// (facet::Error otherwise). @param on_result called on the worker thread after every job, in
  /// submission order; it must not call stop() (the worker would wait for itself). An exception it
  /// throws is caught and dropped, and the worker goes on.
  ViewWorker(TrackerConfig config, brep::ObjectDatabase database, std::size_t queue_size, ResultCallback on_result);
  /// stop().
  ~ViewWorker();
  ViewWorker(const ViewWorker&) = delete;
  ViewWorker& operator=(const ViewWorker&) = delete;

  /// Queues a job; with the queue full, the oldest waiting job is dropped first. Never waits for an
  /// integration. After stop() the job is discarded.
  void submit(ViewJob job);
  /// Finishes the job in progress (its callback included), discards the waiting ones and joins the
  /// thread. Idempotent; not from on_result.
  void stop();
  /// Waits until no job waits and none is in progress (or the worker stopped). For tests.
  void waitIdle();

  /// Jobs dropped from the full queue so far.
  std::size_t dropped() const;
  /// Jobs waiting (not the one in progress).
  std::size_t waiting() const;

  /// SceneTracker::save / load under the tracker's mutex; they throw what those throw (facet::Error,
  /// kInvalidFile), the tracker then unchanged.
  void save(const std::filesystem::path& path) const;
  void load(const std::filesystem::path& path);
  /// Copies of the tracker's world, view count and recogniser hypotheses.
  brep::BRep world() const;
  std::uint32_t views() const;
  std::vector<recog::Recognition> recognitions() const;
  /// The tracker's configuration (fixed at construction; read without the mutex).
  const TrackerConfig& config() const { return config_; }
  /// Calls fn(const SceneTracker&) under the tracker's mutex and returns what it returns; fn must not
  /// keep references into the tracker.
  template <typename Fn>
  auto with(Fn&& fn) const {
    std::lock_guard<std::mutex> lock(tracker_mutex_);
    return std::forward<Fn>(fn)(static_cast<const SceneTracker&>(tracker_));
  }

 private:
  void run();
  ViewOutcome integrate(ViewJob& job, std::size_t dropped_so_far);

  const std::size_t queue_size_;
  const TrackerConfig config_;
  mutable std::mutex tracker_mutex_;
  SceneTracker tracker_;
  std::shared_ptr<const brep::BRep> world_;  // tracker_.world() as of the last job, or empty (then copied)
  ResultCallback on_result_;

  mutable std::mutex queue_mutex_;
  std::condition_variable queue_cv_;  // a job arrived, or stop
  std::condition_variable idle_cv_;   // the worker went idle, or stopped
  std::deque<ViewJob> queue_;
  std::size_t dropped_ = 0;
  bool busy_ = false;
  bool stopping_ = false;
  std::mutex join_mutex_;  // one stop() joins
  std::thread thread_;
};

}  // namespace facet::rosio
