#pragma once
/// @file
/// What facet_node does, without ROS and without facet's headers (C++17, see plain.hpp): the ROS
/// layer (node.cpp) reads the parameters, hands every message's contents to a NodeCore in plain types,
/// and publishes what the core gives back through NodeOutputs. The core (node_core.cpp, C++20) builds
/// the tracker's configuration, the ViewWorker (view_worker.hpp) and the view planner. A ROS 2 port
/// writes another node.cpp against this interface.
///
/// The drop policy: views are integrated one at a time on the worker thread; at most
/// NodeParams::queue_size wait, and a view arriving at a full queue drops the OLDEST waiting one
/// (counted in the report's "dropped_views"). No call here waits for a view being integrated, except
/// the services (saveState, loadState, nextView), which wait for the view in progress.

#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "plain.hpp"

namespace facet::rosio {

/// The node's parameters (docs/ros.md has the table), as the ROS layer read them.
struct NodeParams {
  std::string depth_topic = "/camera/depth/image_rect_raw";
  std::string cloud_topic;  ///< non-empty: organized sensor_msgs/PointCloud2 instead of depth images
  std::string info_topic;   ///< the ROS layer resolves an empty one ("camera_info" beside the topic)
  std::string world_frame = "world";
  std::string camera_frame;    ///< empty: each image's frame_id
  double depth_scale = 0.001;  ///< metres per 16UC1 / mono16 unit
  std::string config;          ///< TrackerConfig::fromFile; empty: TrackerConfig::forRecordedSequence()
  std::string sensor;          ///< a sensor file (sensor::loadSensorConfig): the limits and the baseline
  std::string objects;         ///< an object database folder: turns recognition on
  std::string table;           ///< "auto", a table JSON (recon::loadTableConfig), or empty (none)
  bool cpu = false;            ///< the CPU reference projector
  int queue_size = 2;          ///< views waiting for the worker, at least 1
  double tf_timeout = 0.5;     ///< seconds a pose lookup waits for tf
  int exit_after_views = 0;    ///< > 0: finish after this many integrated views
  std::string final_world;     ///< with exit_after_views: the world written there (brep::save)
  std::string robot_dir;       ///< a calibration folder (robot::loadRobotSetup): enables nextView
};

/// How the core publishes and logs. Each hook may be called from the worker thread or from the thread
/// of a service call, so each must be thread-safe (roscpp's publishers are). An empty hook is skipped.
struct NodeOutputs {
  /// A view's report (JSON: ViewReport::toJson() with "label", "stamp_s", "dropped_views"), or a
  /// failed view's {"label", "stamp_s", "error"}.
  std::function<void(const std::string& json)> report;
  /// The world's faces (world frame) after a view (stamp_s: the view's stamp) or a loaded state
  /// (stamp_s < 0: now).
  std::function<void(const std::vector<plain::FaceMarker>& markers, double stamp_s)> markers;
  std::function<void(const std::string&line)> info, warn, error;
  /// exit_after_views reached: the final world written and the markers published for the last time;
  /// the node should shut down. Called on the worker thread, once.
  std::function<void()> finished;
};

/// One view's camera pose in the world at its stamp (row-major T_world_cam). Called on the worker
/// thread (it may wait there for tf), or, for the first view with table "auto", in the call that
/// submits it. Throws std::runtime_error when there is no transform; the view is then reported failed.
using PoseLookup = std::function<plain::Matrix4()>;

/// A service's answer (std_srvs/Trigger's fields).
struct ServiceResult {
  bool success = false;
  std::string message;
};

class NodeCore {
 public:
  /// Checks the parameters and reads the files they name (config, sensor, table file, objects,
  /// robot_dir). Throws an exception derived from std::runtime_error (facet::Error) naming the
  /// parameter and the problem; describeError gives its message with the error code's name.
  NodeCore(NodeParams params, NodeOutputs outputs);
  /// stop().
  ~NodeCore();
  NodeCore(const NodeCore&) = delete;
  NodeCore& operator=(const NodeCore&) = delete;

  const NodeParams& params() const;
  bool nextViewEnabled() const;  ///< robot_dir was given

  /// The first camera info that converts fixes the camera; later ones are ignored.
  void onCameraInfo(const plain::CameraInfo& info);
  /// A depth image: back-projected here (an unknown encoding or a size other than the camera's is
  /// logged with the topic and the stamp and reported failed), then submitted. Images before the
  /// first camera info are skipped (with one warning).
  void onImage(const plain::Image& image, PoseLookup pose);
  /// An organized cloud; without camera info, the camera is estimated from the first cloud.
  void onCloud(const plain::Cloud& cloud, PoseLookup pose);
  /// The arm's joint positions (sensor_msgs/JointState's, in the message's order).
  void onJoints(std::vector<double> positions);

  /// The tracker's state to / from `path` (the ROS layer reads ~state at call time). message: the
  /// path, or why not.
  ServiceResult saveState(const std::string& path);
  ServiceResult loadState(const std::string& path);
  /// The next best view (JSON {"label", "T_world_cam" (4 rows), "q_rad", "score", "stop", "reason"});
  /// success false when none is chosen or planning failed (message: why).
  ServiceResult nextView();

  /// Stops the worker: the view in progress finishes, the waiting ones are discarded. Idempotent.
  void stop();
  /// 0, or 1 when writing final_world failed.
  int exitCode() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// e.what(), with the error code's name for a facet::Error ("... (invalid-file)").
std::string describeError(const std::exception& e);

}  // namespace facet::rosio
