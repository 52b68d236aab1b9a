// facet_node, the ROS 1 side (C++17: ROS 1's message headers are not C++20, see plain.hpp). Depth
// images (or organized clouds) with camera info in, the camera's pose from tf; the world model out as
// RViz markers and every view's report as JSON; the tracker's state saved and loaded by service; with
// ~robot_dir, the next best view. What it does with them is node_core.hpp's NodeCore (C++20, no ROS);
// docs/ros.md is the user's page.
//
// Threading and the drop policy: ros::AsyncSpinner(2) runs the callbacks. A message callback only
// copies the message's contents into plain types and hands them to the core, which back-projects the
// image and submits the view to its worker. The pose is looked up in tf on the worker thread (waiting
// up to ~tf_timeout), which integrates one view at a time and publishes from there (roscpp's publishers
// are thread-safe). At most ~queue_size views wait for the worker; a view arriving at a full queue
// drops the OLDEST waiting one (counted in the report's "dropped_views"): a robot controller wants the
// newest view, and no callback waits for a view being integrated. The subscribers' queues (~queue_size
// for the images, 1 for camera info and joint states) drop their oldest message too when the callbacks
// fall behind, as roscpp does.
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/PointField.h>
#include <std_msgs/String.h>
#include <std_srvs/Trigger.h>
#include <tf2/exceptions.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>
#include <visualization_msgs/Marker.h>
#include <visualization_msgs/MarkerArray.h>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <exception>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "node_core.hpp"
#include "plain.hpp"
#include "ros1_messages.hpp"

namespace facet::rosio {
namespace {

NodeParams readParams(const ros::NodeHandle& pnh) {
  const NodeParams d;
  NodeParams p;
  pnh.param("depth_topic", p.depth_topic, d.depth_topic);
  pnh.param("cloud_topic", p.cloud_topic, d.cloud_topic);
  pnh.param("info_topic", p.info_topic, d.info_topic);
  pnh.param("world_frame", p.world_frame, d.world_frame);
  pnh.param("camera_frame", p.camera_frame, d.camera_frame);
  pnh.param("depth_scale", p.depth_scale, d.depth_scale);
  pnh.param("config", p.config, d.config);
  pnh.param("sensor", p.sensor, d.sensor);
  pnh.param("objects", p.objects, d.objects);
  pnh.param("table", p.table, d.table);
  pnh.param("cpu", p.cpu, d.cpu);
  pnh.param("queue_size", p.queue_size, d.queue_size);
  pnh.param("tf_timeout", p.tf_timeout, d.tf_timeout);
  pnh.param("exit_after_views", p.exit_after_views, d.exit_after_views);
  pnh.param("final_world", p.final_world, d.final_world);
  pnh.param("robot_dir", p.robot_dir, d.robot_dir);
  if (p.info_topic.empty())
    p.info_topic = plain::infoTopicBeside(p.cloud_topic.empty() ? p.depth_topic : p.cloud_topic);
  p.world_frame = plain::tfFrame(p.world_frame);
  p.camera_frame = plain::tfFrame(p.camera_frame);
  return p;
}

// A geometry_msgs/Transform as a row-major 4 x 4 matrix (the quaternion normalized).
plain::Matrix4 toMatrix(const geometry_msgs::Transform& t) {
  const auto& r = t.rotation;
  const double n = std::sqrt(r.x * r.x + r.y * r.y + r.z * r.z + r.w * r.w);
  if (!(n > 0) || !std::isfinite(n)) throw std::runtime_error("tf: a transform with a zero or non-finite quaternion");
  const double x = r.x / n, y = r.y / n, z = r.z / n, w = r.w / n;
  return {1 - 2 * (y * y + z * z),
          2 * (x * y - z * w),
          2 * (x * z + y * w),
          t.translation.x,
          2 * (x * y + z * w),
          1 - 2 * (x * x + z * z),
          2 * (y * z - x * w),
          t.translation.y,
          2 * (x * z - y * w),
          2 * (y * z + x * w),
          1 - 2 * (x * x + y * y),
          t.translation.z,
          0,
          0,
          0,
          1};
}

// A DELETEALL marker, then one TRIANGLE_LIST marker per world face (ns "faces", id = face ID).
visualization_msgs::MarkerArray markerArray(const std::vector<plain::FaceMarker>& faces, const std::string& frame,
                                            const ros::Time& stamp) {
  visualization_msgs::MarkerArray array;
  visualization_msgs::Marker clear;
  clear.header.frame_id = frame;
  clear.header.stamp = stamp;
  clear.ns = "faces";
  clear.action = visualization_msgs::Marker::DELETEALL;
  clear.pose.orientation.w = 1.0;
  array.markers.push_back(clear);
  for (const plain::FaceMarker& f : faces) {
    visualization_msgs::Marker m;
    m.header = clear.header;
    m.ns = "faces";
    m.id = static_cast<std::int32_t>(f.face);
    m.type = visualization_msgs::Marker::TRIANGLE_LIST;
    m.action = visualization_msgs::Marker::ADD;
    m.pose.orientation.w = 1.0;
    m.scale.x = m.scale.y = m.scale.z = 1.0;
    m.color.r = f.rgba[0];
    m.color.g = f.rgba[1];
    m.color.b = f.rgba[2];
    m.color.a = f.rgba[3];
    m.points.reserve(f.triangle_points.size());
    for (const auto& p : f.triangle_points) {
      geometry_msgs::Point q;
      q.x = p[0];
      q.y = p[1];
      q.z = p[2];
      m.points.push_back(q);
    }
    array.markers.push_back(std::move(m));
  }
  return array;
}

std::string statePath() {
  std::string path;
  ros::param::get("~state", path);
  return path;
}

bool reply(const ServiceResult& r, std_srvs::Trigger::Response& res) {
  res.success = r.success;
  res.message = r.message;
  return true;
}

class RosNode {
 public:
  /// Advertises, builds the core (which throws what NodeCore's constructor throws) and subscribes.
  RosNode(ros::NodeHandle nh, ros::NodeHandle pnh, const NodeParams& params);
  void stop() { core_->stop(); }
  int exitCode() const { return core_->exitCode(); }

 private:
  NodeOutputs outputs();
  PoseLookup poseLookup(const std::string& frame_id, const ros::Time& stamp) const;
  void onInfo(const sensor_msgs::CameraInfo::ConstPtr& msg);
  void onDepth(const sensor_msgs::Image::ConstPtr& msg);
  void onCloud(const sensor_msgs::PointCloud2::ConstPtr& msg);
  void onJoints(const sensor_msgs::JointState::ConstPtr& msg) { core_->onJoints(msg->position); }
  bool onSave(std_srvs::Trigger::Request& req, std_srvs::Trigger::Response& res);
  bool onLoad(std_srvs::Trigger::Request& req, std_srvs::Trigger::Response& res);
  bool onNextView(std_srvs::Trigger::Request& req, std_srvs::Trigger::Response& res);

  ros::NodeHandle nh_, pnh_;
  tf2_ros::Buffer tf_;
  tf2_ros::TransformListener tf_listener_;  // its own thread fills tf_, so a lookup may wait
  ros::Publisher markers_pub_, report_pub_;
  std::unique_ptr<NodeCore> core_;  // after tf and the publishers, which its worker uses
  ros::Subscriber image_sub_, info_sub_, joints_sub_;
  ros::ServiceServer save_srv_, load_srv_, next_view_srv_;
};

RosNode::RosNode(ros::NodeHandle nh, ros::NodeHandle pnh, const NodeParams& params)
    : nh_(std::move(nh)), pnh_(std::move(pnh)), tf_listener_(tf_) {
  markers_pub_ = pnh_.advertise<visualization_msgs::MarkerArray>("world_markers", 1, true);
  report_pub_ = pnh_.advertise<std_msgs::String>("report", 10, true);
  core_ = std::make_unique<NodeCore>(params, outputs());
  const NodeParams& p = core_->params();
  const auto queue = static_cast<std::uint32_t>(p.queue_size);
  if (p.cloud_topic.empty()) {
    image_sub_ = nh_.subscribe(p.depth_topic, queue, &RosNode::onDepth, this);
  } else {
    image_sub_ = nh_.subscribe(p.cloud_topic, queue, &RosNode::onCloud, this);
  }
  info_sub_ = nh_.subscribe(p.info_topic, 1, &RosNode::onInfo, this);
  save_srv_ = pnh_.advertiseService("save_state", &RosNode::onSave, this);
  load_srv_ = pnh_.advertiseService("load_state", &RosNode::onLoad, this);
  if (core_->nextViewEnabled()) {
    joints_sub_ = nh_.subscribe("joint_states", 1, &RosNode::onJoints, this);
    next_view_srv_ = pnh_.advertiseService("next_view", &RosNode::onNextView, this);
  }
  ROS_INFO("%s",
           fmt::format("facet_node: {} {}, camera info {}, world frame '{}'{}",
                       p.cloud_topic.empty() ? "depth" : "cloud", p.cloud_topic.empty() ? p.depth_topic : p.cloud_topic,
                       p.info_topic, p.world_frame, core_->nextViewEnabled() ? ", ~next_view on" : "")
               .c_str());
}

// Publishing is skipped once ROS shuts down (a view finishing then has nobody to tell).
NodeOutputs RosNode::outputs() {
  NodeOutputs o;
  o.report = [this](const std::string& json) {
    if (!ros::ok()) return;
    std_msgs::String msg;
    msg.data = json;
    report_pub_.publish(msg);
  };
  o.markers = [this](const std::vector<plain::FaceMarker>& faces, double stamp_s) {
    if (!ros::ok()) return;
    const ros::Time stamp = stamp_s < 0 ? ros::Time::now() : ros::Time(stamp_s);
    markers_pub_.publish(markerArray(faces, core_->params().world_frame, stamp));
  };
  o.info = [](const std::string& line) { ROS_INFO("%s", line.c_str()); };
  o.warn = [](const std::string& line) { ROS_WARN("%s", line.c_str()); };
  o.error = [](const std::string& line) { ROS_ERROR("%s", line.c_str()); };
  // ~exit_after_views: a second for latched subscribers to get the last markers, then shutdown.
  o.finished = [] {
    ros::WallDuration(1.0).sleep();
    ros::requestShutdown();
  };
  return o;
}

// T_world_cam at the stamp; on the worker thread, waiting up to ~tf_timeout for tf.
PoseLookup RosNode::poseLookup(const std::string& frame_id, const ros::Time& stamp) const {
  const NodeParams& p = core_->params();
  const std::string frame = p.camera_frame.empty() ? plain::tfFrame(frame_id) : p.camera_frame;
  const std::string world = p.world_frame;
  const double timeout = p.tf_timeout;
  const tf2_ros::Buffer* buffer = &tf_;
  return [buffer, world, frame, stamp, timeout]() -> plain::Matrix4 {
    geometry_msgs::TransformStamped t;
    try {
      t = buffer->lookupTransform(world, frame, stamp, ros::Duration(timeout));
    } catch (const tf2::TransformException& e) {
      throw std::runtime_error(fmt::format("tf: no transform from '{}' to '{}' at {:.3f} s within {} s: {}", frame,
                                           world, stamp.toSec(), timeout, e.what()));
    }
    return toMatrix(t.transform);
  };
}

void RosNode::onInfo(const sensor_msgs::CameraInfo::ConstPtr& msg) {
  plain::CameraInfo info;
  std::copy(msg->K.begin(), msg->K.end(), info.K.begin());
  info.width = msg->width;
  info.height = msg->height;
  info.stamp_s = msg->header.stamp.toSec();
  core_->onCameraInfo(info);
}

void RosNode::onDepth(const sensor_msgs::Image::ConstPtr& msg) {
  core_->onImage(toPlain(*msg), poseLookup(msg->header.frame_id, msg->header.stamp));
}

void RosNode::onCloud(const sensor_msgs::PointCloud2::ConstPtr& msg) {
  core_->onCloud(toPlain(*msg), poseLookup(msg->header.frame_id, msg->header.stamp));
}

// ~state is read at each call, so `rosparam set` changes it.
bool RosNode::onSave(std_srvs::Trigger::Request& /*req*/, std_srvs::Trigger::Response& res) {
  return reply(core_->saveState(statePath()), res);
}

bool RosNode::onLoad(std_srvs::Trigger::Request& /*req*/, std_srvs::Trigger::Response& res) {
  return reply(core_->loadState(statePath()), res);
}

bool RosNode::onNextView(std_srvs::Trigger::Request& /*req*/, std_srvs::Trigger::Response& res) {
  return reply(core_->nextView(), res);
}

int runNode() {
  ros::NodeHandle nh;
  ros::NodeHandle pnh("~");
  RosNode node(nh, pnh, readParams(pnh));
  ros::AsyncSpinner spinner(2);
  spinner.start();
  ros::waitForShutdown();
  spinner.stop();
  node.stop();
  return node.exitCode();
}

}  // namespace
}  // namespace facet::rosio

// A facet::Error (a std::runtime_error; this C++17 file does not see facet's headers) or a ROS
// exception ends the node with ROS_FATAL and exit status 1.
int main(int argc, char** argv) {
  ros::init(argc, argv, "facet_node");
  try {
    return facet::rosio::runNode();
  } catch (const std::exception& e) {
    ROS_FATAL("facet_node: %s", facet::rosio::describeError(e).c_str());
    return 1;
  }
}
