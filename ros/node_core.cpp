// facet_node's facet side (C++20), without ROS: see node_core.hpp. node.cpp (C++17) is the ROS side.
#include "node_core.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <deque>
#include <mutex>
#include <numbers>
#include <utility>

#include "core/json_util.hpp"
#include "facet/brep/database.hpp"
#include "facet/brep/io.hpp"
#include "facet/core/error.hpp"
#include "facet/gpu/projector.hpp"
#include "facet/nbv/planner.hpp"
#include "facet/recon/io.hpp"
#include "facet/recon/reconstruct.hpp"
#include "facet/robot/reach.hpp"
#include "facet/sensor/camera.hpp"
#include "facet/tracker/tracker.hpp"
#include "facet/tracker/working_surface.hpp"
#include "messages.hpp"
#include "view_worker.hpp"

namespace facet::rosio {
namespace {

// Observations kept for the planner between two nextView calls; older ones are forgotten (the planner
// then counts the faces they measured as seen less often, and may ask to look there again).
constexpr std::size_t kMaxPendingObservations = 256;

std::string describe(const Error& e) { return fmt::format("{} ({})", e.what(), errorCodeName(e.code())); }

void checkParams(const NodeParams& p) {
  if (!(p.depth_scale > 0) || !std::isfinite(p.depth_scale))
    throw Error(fmt::format("~depth_scale {}: must be a positive number of metres per unit", p.depth_scale));
  if (p.queue_size < 1) throw Error(fmt::format("~queue_size {}: must be at least 1", p.queue_size));
  if (!(p.tf_timeout >= 0) || !std::isfinite(p.tf_timeout))
    throw Error(fmt::format("~tf_timeout {}: must be a non-negative number of seconds", p.tf_timeout));
  if (p.exit_after_views < 0) throw Error(fmt::format("~exit_after_views {}: must be 0 or more", p.exit_after_views));
  if (p.world_frame.empty()) throw Error("~world_frame: must not be empty");
}

// The configuration from the parameters: ~config (or a recorded sequence's defaults), ~sensor (its
// limits and baseline; the camera comes from camera info), ~cpu, a ~table file.
TrackerConfig trackerConfig(const NodeParams& p) {
  TrackerConfig config;
  try {
    config = p.config.empty() ? TrackerConfig::forRecordedSequence() : TrackerConfig::fromFile(p.config);
    if (!p.sensor.empty()) config.sensor = sensor::loadSensorConfig(p.sensor);
    if (p.cpu) config.projector.backend = gpu::Backend::kCpu;
    if (!p.table.empty() && p.table != "auto") config.working_surface = workingSurfaceFromFile(p.table);
  } catch (const Error& e) {
    throw e.withContext("facet_node parameters");
  }
  return config;
}

// The ROS layer's lookup, its failure (std::runtime_error from tf) as a facet::Error naming the view.
Eigen::Isometry3d poseOf(const PoseLookup& lookup, const std::string& label) {
  if (!lookup) throw Error(fmt::format("view {}: no pose lookup", label));
  plain::Matrix4 m{};
  try {
    m = lookup();
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw Error(fmt::format("view {}: {}", label, e.what()));
  }
  return isometryFromMatrix(m);
}

// The nextView answer: the chosen candidate (nulls when every candidate is excluded).
nlohmann::json planJson(const nbv::Plan& plan, const std::vector<nbv::Candidate>& candidates) {
  nlohmann::json j = {{"label", nullptr}, {"T_world_cam", nullptr}, {"q_rad", nullptr},
                      {"score", nullptr}, {"stop", plan.stop},      {"reason", plan.reason}};
  if (!plan.best) return j;
  const nbv::Candidate& c = candidates[*plan.best];
  j["label"] = c.label;
  j["T_world_cam"] = json::fromPose(c.T_world_cam);
  j["q_rad"] = std::vector<double>(c.q_rad.data(), c.q_rad.data() + c.q_rad.size());
  j["score"] = plan.scores[*plan.best].total;
  return j;
}

// What the planner observes of one integrated view.
struct Observation {
  std::shared_ptr<const brep::BRep> before, after;
  Eigen::Isometry3d T_world_cam = Eigen::Isometry3d::Identity();  // the pose it was integrated at
};

}  // namespace

struct NodeCore::Impl {
  NodeParams params;
  NodeOutputs out;
  TrackerConfig config;  // the camera still to be set from camera info
  brep::ObjectDatabase database;
  std::optional<robot::RobotSetup> robot;

  std::mutex setup_mutex;  // camera, camera_estimated, warned_no_camera, worker
  std::optional<sensor::PinholeCamera> camera;
  bool camera_estimated = false;  // from the first cloud, no camera info
  bool warned_no_camera = false;
  std::shared_ptr<ViewWorker> worker;

  std::atomic<std::uint64_t> messages{0};  // images (or clouds) received, for the labels
  int integrated = 0;                      // views integrated (worker thread only)
  std::atomic<bool> finished{false};       // exit_after_views reached: later outcomes are ignored
  std::atomic<int> exit_code{0};

  std::mutex joints_mutex;
  std::optional<std::vector<double>> joints;  // the last joint state's positions

  std::mutex pending_mutex;
  std::deque<Observation> pending;  // integrated since the last nextView
  std::mutex planner_mutex;         // the planner and its projector (nextView, loadState)
  std::unique_ptr<gpu::Projector> planner_projector;
  std::optional<nbv::Planner> planner;  // after planner_projector: destroyed before it

  void info(const std::string& s) const {
    if (out.info) out.info(s);
  }
  void warn(const std::string& s) const {
    if (out.warn) out.warn(s);
  }
  void error(const std::string& s) const {
    if (out.error) out.error(s);
  }
  void report(const nlohmann::json& j) const {
    if (out.report) out.report(j.dump());
  }
  void markers(const brep::BRep& world, const ViewReport& last_view, double stamp_s) const {
    if (out.markers) out.markers(faceMarkers(world, last_view), stamp_s);
  }
  const std::string& topic() const { return params.cloud_topic.empty() ? params.depth_topic : params.cloud_topic; }
  std::string nextLabel() { return fmt::format("frame-{:06d}", messages++); }
  std::shared_ptr<ViewWorker> currentWorker() {
    std::lock_guard<std::mutex> lock(setup_mutex);
    return worker;
  }

  std::optional<sensor::PinholeCamera> cameraOrWarn();
  void reject(const std::string& label, double stamp_s, const std::string& why) const;
  void submit(const std::string& label, recon::OrganizedCloud cloud, double stamp_s, PoseLookup pose);
  std::shared_ptr<ViewWorker> ensureWorker(const recon::OrganizedCloud& cloud, const PoseLookup& pose,
                                           const std::string& label);
  void onOutcome(const ViewOutcome& o);
  void finish(const ViewOutcome& o);
  void makePlanner(const ViewWorker& w, const brep::BRep& world);
  Eigen::VectorXd currentJoints();
};

std::optional<sensor::PinholeCamera> NodeCore::Impl::cameraOrWarn() {
  std::lock_guard<std::mutex> lock(setup_mutex);
  if (!camera && !warned_no_camera) {
    warned_no_camera = true;
    warn(fmt::format("facet_node: no camera info on {} yet; images are skipped until one arrives", params.info_topic));
  }
  return camera;
}

void NodeCore::Impl::reject(const std::string& label, double stamp_s, const std::string& why) const {
  error(fmt::format("facet_node: {} at {:.3f} s ({}): {}; skipped", topic(), stamp_s, label, why));
  report({{"label", label}, {"stamp_s", stamp_s}, {"error", why}});
}

// The pose is looked up on the worker thread (ViewJob::pose), waiting there for tf.
void NodeCore::Impl::submit(const std::string& label, recon::OrganizedCloud cloud, double stamp_s, PoseLookup pose) {
  std::shared_ptr<ViewWorker> w;
  try {
    w = ensureWorker(cloud, pose, label);
  } catch (const Error& e) {
    reject(label, stamp_s, fmt::format("no tracker: {}", describe(e)));
    return;
  }
  w->submit(
      ViewJob{.label = label, .stamp_s = stamp_s, .cloud = std::move(cloud), .pose = [lookup = std::move(pose), label] {
                return poseOf(lookup, label);
              }});
}

// The tracker, created at the first view that has a camera: the camera from camera info (the baseline
// from the configuration's sensor) and, with ~table auto, the working surface from this view (its pose
// looked up here, synchronously). A failure leaves no tracker; the next view tries again.
std::shared_ptr<ViewWorker> NodeCore::Impl::ensureWorker(const recon::OrganizedCloud& cloud, const PoseLookup& pose,
                                                         const std::string& label) {
  std::lock_guard<std::mutex> lock(setup_mutex);
  if (worker) return worker;
  TrackerConfig c = config;
  c.sensor.camera = sensor::StereoCamera::rectified(*camera, c.sensor.camera.baseline_m());
  if (camera_estimated) c.sensor.limits.stereo_check = false;
  if (params.table == "auto") {
    try {
      c.working_surface = workingSurfaceFromView(cloud, poseOf(pose, label), c.reconstruction, label);
    } catch (const Error& e) {
      throw e.withContext("~table auto");
    }
  }
  worker = std::make_shared<ViewWorker>(std::move(c), database, static_cast<std::size_t>(params.queue_size),
                                        [this](const ViewOutcome& o) { onOutcome(o); });
  const std::string projector = worker->with([](const SceneTracker& t) { return t.projectorName(); });
  const std::string table = !worker->config().working_surface ? "none"
                            : params.table == "auto"          ? fmt::format("auto, from {}", label)
                                                              : params.table;
  info(fmt::format("facet_node: tracker ready (camera {} x {}, projector {}, {} object model(s), working surface {})",
                   camera->width, camera->height, projector, database.size(), table));
  return worker;
}

// On the worker thread, after every view: the report, the planner's observation, the markers, and
// with ~exit_after_views the end.
void NodeCore::Impl::onOutcome(const ViewOutcome& o) {
  if (finished) return;
  try {
    if (!o.report) {
      warn(fmt::format("facet_node: view {} at {:.3f} s not integrated: {}", o.label, o.stamp_s, o.error));
      report({{"label", o.label}, {"stamp_s", o.stamp_s}, {"error", o.error}});
      return;
    }
    nlohmann::json j = o.report->toJson();
    j["label"] = o.label;
    j["stamp_s"] = o.stamp_s;
    j["dropped_views"] = o.dropped_so_far;
    report(j);
    if (robot) {
      std::lock_guard<std::mutex> lock(pending_mutex);
      pending.push_back({o.world_before, o.world, o.report->registration.T_world_cam});
      if (pending.size() > kMaxPendingObservations) pending.pop_front();
    }
    ++integrated;
    if (params.exit_after_views > 0 && integrated == params.exit_after_views) {
      finished = true;
      finish(o);
      return;
    }
    markers(*o.world, *o.report, o.stamp_s);
  } catch (const Error& e) {
    error(fmt::format("facet_node: view {}: {}", o.label, describe(e)));
  }
}

// ~exit_after_views reached: the final world, the markers one last time, then the node's finish.
void NodeCore::Impl::finish(const ViewOutcome& o) {
  if (!params.final_world.empty()) {
    try {
      brep::save(*o.world, params.final_world);
      info(
          fmt::format("facet_node: final world ({} faces) written to {}", o.world->faces().size(), params.final_world));
    } catch (const Error& e) {
      error(fmt::format("facet_node: ~final_world {}: {}", params.final_world, describe(e)));
      exit_code = 1;
    }
  }
  markers(*o.world, *o.report, o.stamp_s);
  info(fmt::format("facet_node: {} view(s) integrated (~exit_after_views); finishing", integrated));
  if (out.finished) out.finished();
}

// The candidates (once per planner) over the world's working surface, and the planner with its own
// projector (the tracker's is not shared: the tracker integrates on another thread).
void NodeCore::Impl::makePlanner(const ViewWorker& w, const brep::BRep& world) {
  std::optional<brep::FaceInput> table;
  for (brep::FaceInput& f : world.faceInputs()) {
    if (f.working_surface) {
      table = std::move(f);
      break;
    }
  }
  if (!table) throw Error("the world has no working surface (set ~table)");
  table->holes.clear();  // the candidates need its outer loop and plane only
  std::vector<nbv::Candidate> candidates =
      nbv::reachableCandidates(*robot, brep::BRep::build({*table}), w.config().sensor.limits);
  if (!planner_projector) planner_projector = gpu::makeProjector(w.config().projector);
  planner.emplace(nbv::PlannerParams{}, std::move(candidates), *robot, w.config().sensor, *planner_projector);
}

// The arm's configuration now: the last joint state's first positions, taken in the message's order
// (its names are not matched against the robot model's joints); without one, the first candidate's
// configuration, which the planner then treats as where the arm is (that candidate is not chosen).
Eigen::VectorXd NodeCore::Impl::currentJoints() {
  const Eigen::VectorXd& first = planner->candidates().front().q_rad;
  std::lock_guard<std::mutex> lock(joints_mutex);
  if (!joints || joints->size() < static_cast<std::size_t>(first.size())) return first;
  Eigen::VectorXd q(first.size());
  for (Eigen::Index k = 0; k < q.size(); ++k) q[k] = (*joints)[static_cast<std::size_t>(k)];
  return q;
}

NodeCore::NodeCore(NodeParams params, NodeOutputs outputs) : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  checkParams(params);
  s.config = trackerConfig(params);
  if (!params.objects.empty()) {
    try {
      s.database = brep::ObjectDatabase::load(params.objects);
    } catch (const Error& e) {
      throw e.withContext("~objects");
    }
    s.config.recognize = !s.database.empty();  // as `facet track --objects`: an empty folder leaves it off
  }
  if (!params.robot_dir.empty()) {
    try {
      s.robot = robot::loadRobotSetup(params.robot_dir);
    } catch (const Error& e) {
      throw e.withContext("~robot_dir");
    }
  }
  s.params = std::move(params);
  s.out = std::move(outputs);
}

NodeCore::~NodeCore() { stop(); }

const NodeParams& NodeCore::params() const { return impl_->params; }

bool NodeCore::nextViewEnabled() const { return impl_->robot.has_value(); }

void NodeCore::onCameraInfo(const plain::CameraInfo& info) {
  Impl& s = *impl_;
  std::lock_guard<std::mutex> lock(s.setup_mutex);
  if (s.camera) return;
  try {
    s.camera = cameraFromInfo(info.K, info.width, info.height);
    s.info(fmt::format("facet_node: camera {} x {} from {} (fx {:.1f}, fy {:.1f}, cx {:.1f}, cy {:.1f})",
                       s.camera->width, s.camera->height, s.params.info_topic, s.camera->fx, s.camera->fy, s.camera->cx,
                       s.camera->cy));
  } catch (const Error& e) {
    s.error(fmt::format("facet_node: {} at {:.3f} s: {}", s.params.info_topic, info.stamp_s, describe(e)));
  }
}

void NodeCore::onImage(const plain::Image& image, PoseLookup pose) {
  Impl& s = *impl_;
  const std::string label = s.nextLabel();
  const std::optional<sensor::PinholeCamera> camera = s.cameraOrWarn();
  if (!camera) return;
  recon::OrganizedCloud cloud;
  try {
    cloud = cloudFromImage(image, *camera, s.params.depth_scale);
  } catch (const Error& e) {
    s.reject(label, image.stamp_s, describe(e));
    return;
  }
  s.submit(label, std::move(cloud), image.stamp_s, std::move(pose));
}

// Without camera info, the camera is estimated from the first cloud (recon::estimateIntrinsics) with the
// stereo check off, as `facet track` does for clouds without intrinsics.
void NodeCore::onCloud(const plain::Cloud& msg, PoseLookup pose) {
  Impl& s = *impl_;
  const std::string label = s.nextLabel();
  recon::OrganizedCloud cloud;
  sensor::PinholeCamera camera;
  try {
    cloud = cloudFromPointCloud(msg);
    std::lock_guard<std::mutex> lock(s.setup_mutex);
    if (!s.camera) {
      s.camera = recon::estimateIntrinsics(cloud);
      s.camera_estimated = true;
      s.warn(fmt::format("facet_node: no camera info on {} before the first cloud; the camera is estimated from it",
                         s.params.info_topic));
    }
    camera = *s.camera;
  } catch (const Error& e) {
    s.reject(label, msg.stamp_s, describe(e));
    return;
  }
  if (cloud.width != camera.width || cloud.height != camera.height) {
    s.reject(
        label, msg.stamp_s,
        fmt::format("cloud {} x {}, the camera's {} x {}", cloud.width, cloud.height, camera.width, camera.height));
    return;
  }
  s.submit(label, std::move(cloud), msg.stamp_s, std::move(pose));
}

void NodeCore::onJoints(std::vector<double> positions) {
  std::lock_guard<std::mutex> lock(impl_->joints_mutex);
  impl_->joints = std::move(positions);
}

ServiceResult NodeCore::saveState(const std::string& path) {
  if (path.empty()) return {false, "~state is not set (rosparam set ~state FILE)"};
  const auto w = impl_->currentWorker();
  if (!w) return {false, "no tracker yet: it is created at the first image that has camera info"};
  try {
    w->save(path);
    return {true, path};
  } catch (const Error& e) {
    return {false, describe(e)};
  }
}

// A loaded state replaces the world: the planner's history no longer fits it and starts again.
ServiceResult NodeCore::loadState(const std::string& path) {
  Impl& s = *impl_;
  if (path.empty()) return {false, "~state is not set (rosparam set ~state FILE)"};
  const auto w = s.currentWorker();
  if (!w) return {false, "no tracker yet: it is created at the first image that has camera info"};
  try {
    w->load(path);
    {
      std::lock_guard<std::mutex> planner_lock(s.planner_mutex);
      s.planner.reset();
      std::lock_guard<std::mutex> pending_lock(s.pending_mutex);
      s.pending.clear();
    }
    s.markers(w->world(), ViewReport{}, -1.0);
    return {true, path};
  } catch (const Error& e) {
    return {false, describe(e)};
  }
}

ServiceResult NodeCore::nextView() {
  Impl& s = *impl_;
  if (!s.robot) return {false, "next_view needs ~robot_dir"};
  const auto w = s.currentWorker();
  if (!w) return {false, "no tracker yet: it is created at the first image that has camera info"};
  try {
    std::lock_guard<std::mutex> lock(s.planner_mutex);
    auto [world, recognitions] = w->with([](const SceneTracker& t) { return std::pair{t.world(), t.recognitions()}; });
    if (!s.planner) s.makePlanner(*w, world);
    std::deque<Observation> pending;
    {
      std::lock_guard<std::mutex> pending_lock(s.pending_mutex);
      pending.swap(s.pending);
    }
    for (const Observation& o : pending) s.planner->observe(*o.before, *o.after, o.T_world_cam);
    const nbv::Plan plan = s.planner->plan({world, recognitions, s.database, s.currentJoints()});
    return {plan.best.has_value(), planJson(plan, s.planner->candidates()).dump()};
  } catch (const Error& e) {
    return {false, fmt::format("next_view: {}", describe(e))};
  }
}

void NodeCore::stop() {
  if (const auto w = impl_->currentWorker()) w->stop();
}

int NodeCore::exitCode() const { return impl_->exit_code.load(); }

std::string describeError(const std::exception& e) {
  if (const auto* f = dynamic_cast<const Error*>(&e)) return describe(*f);
  return e.what();
}

}  // namespace facet::rosio
