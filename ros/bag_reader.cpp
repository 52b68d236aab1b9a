// The ROS 1 side of the bag reader (C++17: ROS 1's message headers are not C++20): see bag_reader.hpp.
#include "bag_reader.hpp"

#include <fmt/format.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2/buffer_core.h>
#include <tf2/exceptions.h>
#include <tf2_msgs/TFMessage.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <map>
#include <stdexcept>

#include "ros1_messages.hpp"

namespace facet::rosio {
namespace {

[[noreturn]] void refuse(const std::string& what) { throw std::runtime_error(what); }

std::string stampText(double t) { return fmt::format("t = {:.6f} s", t); }

// The bag's tf: tf2's buffer (which interpolates), and which frame hangs from which with the stamps
// of its samples, to say what is missing or too old in words tf2 does not have.
struct TfGraph {
  struct Link {
    std::string parent;
    bool is_static = false;
    std::vector<double> stamps;  // sorted, /tf only
  };
  std::map<std::string, Link> links;  // by child frame
  std::unique_ptr<tf2::BufferCore> buffer;

  bool has(const std::string& frame) const {
    if (links.count(frame)) return true;
    return std::any_of(links.begin(), links.end(), [&](const auto& l) { return l.second.parent == frame; });
  }
  std::vector<std::string> ancestors(const std::string& frame) const {
    std::vector<std::string> chain{frame};
    for (auto it = links.find(frame); it != links.end() && chain.size() < 1000; it = links.find(it->second.parent))
      chain.push_back(it->second.parent);
    return chain;
  }
  std::string held() const {
    std::vector<std::string> edges;
    for (const auto& [child, l] : links)
      edges.push_back(fmt::format("{} -> {}{}", l.parent, child, l.is_static ? " (static)" : ""));
    return edges.empty() ? "nothing" : fmt::format("{}", fmt::join(edges, ", "));
  }
};

TfGraph readTf(const rosbag::Bag& bag, double duration_s) {
  TfGraph g;
  g.buffer = std::make_unique<tf2::BufferCore>(ros::Duration(duration_s + 10.0));
  rosbag::View view(bag, rosbag::TopicQuery(std::vector<std::string>{"/tf", "/tf_static", "tf", "tf_static"}));
  for (const rosbag::MessageInstance& m : view) {
    const bool is_static = m.getTopic().find("tf_static") != std::string::npos;
    const auto msg = m.instantiate<tf2_msgs::TFMessage>();
    if (!msg) {
      refuse(fmt::format("{} at {}: a {} message, expected tf2_msgs/TFMessage", m.getTopic(),
                         stampText(m.getTime().toSec()), m.getDataType()));
    }
    for (geometry_msgs::TransformStamped t : msg->transforms) {
      t.header.frame_id = plain::tfFrame(t.header.frame_id);
      t.child_frame_id = plain::tfFrame(t.child_frame_id);
      g.buffer->setTransform(t, "bag", is_static);
      TfGraph::Link& link = g.links[t.child_frame_id];
      link.parent = t.header.frame_id;
      link.is_static = link.is_static || is_static;
      if (!is_static) link.stamps.push_back(t.header.stamp.toSec());
    }
  }
  for (auto& entry : g.links) std::sort(entry.second.stamps.begin(), entry.second.stamps.end());
  return g;
}

// The moving links between `world` and `frame` each need samples on both sides of t (tf2 never
// extrapolates) and one within max_gap of it; throws naming what is missing or too old.
void checkChain(const TfGraph& g, const std::string& world, const std::string& frame, double t, double max_gap) {
  const std::vector<std::string> up = g.ancestors(frame), world_up = g.ancestors(world);
  const auto common = std::find_first_of(up.begin(), up.end(), world_up.begin(), world_up.end());
  if (!g.has(frame) || !g.has(world) || common == up.end()) {
    refuse(fmt::format("no transform connects '{}' and '{}' in /tf and /tf_static, which hold: {}", world, frame,
                       g.held()));
  }
  const auto lca = std::find(world_up.begin(), world_up.end(), *common);
  std::vector<std::string> children(up.begin(), common);
  children.insert(children.end(), world_up.begin(), lca);
  for (const std::string& child : children) {
    const TfGraph::Link& l = g.links.at(child);
    if (l.is_static) continue;
    const auto after = std::lower_bound(l.stamps.begin(), l.stamps.end(), t - 1e-9);  // first sample >= t
    const bool before = after != l.stamps.end() && (*after <= t + 1e-9 || after != l.stamps.begin());
    if (l.stamps.empty() || !before) {
      refuse(fmt::format(
          "the transform {} -> {} on /tf has samples from {:.6f} s to {:.6f} s only, and tf does not "
          "extrapolate",
          l.parent, child, l.stamps.empty() ? 0.0 : l.stamps.front(), l.stamps.empty() ? 0.0 : l.stamps.back()));
    }
    double nearest = std::abs(*after - t);
    if (after != l.stamps.begin()) nearest = std::min(nearest, std::abs(*std::prev(after) - t));
    if (nearest > max_gap) {
      refuse(
          fmt::format("the transform {} -> {} is too old: its nearest sample on /tf is {:.3f} s away (at most "
                      "{:.3f} s, --tf-max-gap)",
                      l.parent, child, nearest, max_gap));
    }
  }
}

plain::Matrix4 toMatrix(const geometry_msgs::Transform& t) {
  const Eigen::Quaterniond q = Eigen::Quaterniond(t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z).normalized();
  const Eigen::Matrix3d R = q.toRotationMatrix();
  return {R(0, 0), R(0, 1), R(0, 2), t.translation.x, R(1, 0), R(1, 1), R(1, 2), t.translation.y,
          R(2, 0), R(2, 1), R(2, 2), t.translation.z, 0,       0,       0,       1};
}

}  // namespace

struct BagReader::Impl {
  std::string path;
  BagReaderOptions options;
  std::string world_frame;
  rosbag::Bag bag;
  std::vector<rosbag::MessageInstance> instances;
  std::vector<BagMessage> messages;
  std::optional<plain::CameraInfo> info;

  void readCameraInfo();
  void readMessages(const TfGraph& tf);
};

void BagReader::Impl::readCameraInfo() {
  rosbag::View view(bag, rosbag::TopicQuery(options.info_topic));
  for (const rosbag::MessageInstance& m : view) {
    const auto msg = m.instantiate<sensor_msgs::CameraInfo>();
    if (!msg) {
      refuse(fmt::format("{}: a {} message, expected sensor_msgs/CameraInfo", options.info_topic, m.getDataType()));
    }
    plain::CameraInfo c;
    std::copy(msg->K.begin(), msg->K.end(), c.K.begin());
    c.width = msg->width;
    c.height = msg->height;
    c.stamp_s = msg->header.stamp.toSec();
    if (info && (info->K != c.K || info->width != c.width || info->height != c.height)) {
      refuse(fmt::format(
          "{} at {}: the camera changed ({} x {}, fx {:.2f} to {} x {}, fx {:.2f}); one sequence has one "
          "camera",
          options.info_topic, stampText(c.stamp_s), info->width, info->height, info->K[0], c.width, c.height, c.K[0]));
    }
    if (!info) info = c;
  }
}

void BagReader::Impl::readMessages(const TfGraph& tf) {
  rosbag::View view(bag, rosbag::TopicQuery(options.topic));
  for (const rosbag::MessageInstance& m : view) {
    std_msgs::Header header;
    std::string encoding;
    if (options.clouds) {
      const auto msg = m.instantiate<sensor_msgs::PointCloud2>();
      if (!msg)
        refuse(fmt::format("{}: a {} message, expected sensor_msgs/PointCloud2", options.topic, m.getDataType()));
      header = msg->header;
    } else {
      const auto msg = m.instantiate<sensor_msgs::Image>();
      if (!msg) refuse(fmt::format("{}: a {} message, expected sensor_msgs/Image", options.topic, m.getDataType()));
      header = msg->header;
      encoding = msg->encoding;
    }
    BagMessage v;
    v.stamp_s = header.stamp.toSec();
    v.encoding = encoding;
    v.frame_id = options.camera_frame.empty() ? plain::tfFrame(header.frame_id) : options.camera_frame;
    const std::string where = fmt::format("{} at {}", options.topic, stampText(v.stamp_s));
    if (v.frame_id.empty()) refuse(where + ": the message has no frame_id (--camera-frame names it)");
    try {
      checkChain(tf, world_frame, v.frame_id, v.stamp_s, options.max_tf_gap_s);
      v.T_world_cam = toMatrix(tf.buffer->lookupTransform(world_frame, v.frame_id, header.stamp).transform);
    } catch (const tf2::TransformException& e) {
      refuse(fmt::format("{}: no transform {} -> {}: {}", where, world_frame, v.frame_id, e.what()));
    } catch (const std::runtime_error& e) {
      refuse(fmt::format("{}: {}", where, e.what()));
    }
    instances.push_back(m);
    messages.push_back(std::move(v));
  }
  if (messages.empty()) {
    refuse(fmt::format("no message on {} (the topics are options: --depth-topic, --cloud-topic)", options.topic));
  }
}

BagReader::BagReader(const std::string& path, const BagReaderOptions& options) : impl_(std::make_unique<Impl>()) {
  Impl& b = *impl_;
  b.path = path;
  b.options = options;
  try {
    b.bag.open(path, rosbag::bagmode::Read);
  } catch (const rosbag::BagException& e) {
    refuse(fmt::format("cannot open the bag: {}", e.what()));
  }
  rosbag::View all(b.bag);
  const double duration = all.size() == 0 ? 0.0 : (all.getEndTime() - all.getBeginTime()).toSec();
  const TfGraph tf = readTf(b.bag, duration);
  b.world_frame = options.world_frame;
  if (b.world_frame.empty()) b.world_frame = tf.has("world") || !tf.has("map") ? "world" : "map";
  b.readCameraInfo();
  if (!b.info && !options.clouds) {
    refuse(fmt::format("no sensor_msgs/CameraInfo on {}: a depth image needs its camera (--info-topic)",
                       options.info_topic));
  }
  b.readMessages(tf);
}

BagReader::~BagReader() = default;
BagReader::BagReader(BagReader&&) noexcept = default;
BagReader& BagReader::operator=(BagReader&&) noexcept = default;

const std::vector<BagMessage>& BagReader::messages() const { return impl_->messages; }
const std::optional<plain::CameraInfo>& BagReader::cameraInfo() const { return impl_->info; }
const std::string& BagReader::worldFrame() const { return impl_->world_frame; }

plain::Image BagReader::image(std::size_t k) const {
  return toPlain(std::move(*impl_->instances.at(k).instantiate<sensor_msgs::Image>()));
}

plain::Cloud BagReader::cloud(std::size_t k) const {
  return toPlain(std::move(*impl_->instances.at(k).instantiate<sensor_msgs::PointCloud2>()));
}

}  // namespace facet::rosio
