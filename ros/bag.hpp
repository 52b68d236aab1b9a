#pragma once
/// @file
/// A ROS 1 bag as a recorded sequence: `facet track --bag`. Depth images (sensor_msgs/Image, 16UC1 /
/// mono16 or 32FC1) or organized clouds (sensor_msgs/PointCloud2) with sensor_msgs/CameraInfo, and the
/// camera's pose in the world looked up in the bag's /tf and /tf_static at each image's time stamp
/// (interpolated between the samples around it).

#include <facet/recon/cloud.hpp>
#include <facet/sensor/camera.hpp>

#include <Eigen/Geometry>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace facet::rosio {

/// Metres per unit of a 16-bit depth image in a ROS recording unless it says otherwise: millimetres
/// (REP 118). A RealSense SR300's 0.1 mm units written as they are need 0.0001.
inline constexpr double kRep118DepthScale_m = 0.001;

struct BagOptions {
  /// sensor_msgs/Image depth topic (REP 118: 16UC1 millimetres or 32FC1 metres).
  std::string depth_topic = "/camera/depth/image_rect_raw";
  /// sensor_msgs/PointCloud2 topic instead of depth images (organized, camera frame); empty = depth.
  std::string cloud_topic;
  /// sensor_msgs/CameraInfo topic; empty = "camera_info" beside the depth topic
  /// (/camera/depth/image_rect_raw → /camera/depth/camera_info).
  std::string info_topic;
  /// The world frame (REP 105); empty = "world" where the bag's tf has it, else "map".
  std::string world_frame;
  /// The camera's optical frame (REP 103: z forward, x right, y down); empty = each image's frame_id.
  std::string camera_frame;
  /// On every moving link between the world and the camera, a /tf sample must lie within this of the
  /// image's stamp (and samples on both sides of it: tf never extrapolates), else the transform is
  /// "too old" and the bag is refused.
  double max_tf_gap_s = 0.5;
};

struct BagView {
  std::string name;      ///< "frame-000003": the image's position on its topic
  double stamp_s = 0.0;  ///< header.stamp, seconds
  std::string frame_id;  ///< the frame its pose was looked up for
  Eigen::Isometry3d T_world_cam = Eigen::Isometry3d::Identity();
};

/// An open bag: the views' stamps and poses (all looked up when it is opened, so a missing transform
/// is refused before the first view is integrated) and each view's cloud on demand.
class BagSequence {
 public:
  /// Reads the bag's index, camera info and tf. Throws facet::Error (kInvalidFile) naming the bag and,
  /// where it concerns one message, the topic and the time stamp: a bag that cannot be opened, no
  /// message on the image (or cloud) topic, no camera info before the first depth image, a camera info
  /// whose size or K changes, a message of another type than the topic's, a transform that is missing
  /// (naming the frames and what the bag's tf holds) or too old (naming the link and the gap).
  static BagSequence open(const std::filesystem::path& bag, const BagOptions& options = {});
  ~BagSequence();
  BagSequence(BagSequence&&) noexcept;
  BagSequence& operator=(BagSequence&&) noexcept;

  const std::vector<BagView>& views() const;
  /// The camera of the camera info topic (with its first message's size and K), when the bag has one.
  const std::optional<sensor::PinholeCamera>& camera() const;
  /// View k's organized cloud in the camera frame (a depth image back-projected with `camera`; a
  /// PointCloud2 checked to have its size unless `camera` is default-constructed).
  /// Throws facet::Error (kInvalidFile) naming the topic and the stamp for an image it cannot read
  /// (an unknown encoding, a size other than the camera's).
  /// `depth_scale_m`: metres per unit of a 16-bit image (REP 118's millimetres: kRep118DepthScale_m).
  recon::OrganizedCloud cloud(std::size_t k, const sensor::PinholeCamera& camera, double depth_scale_m) const;
  /// "<bag> (depth <topic>, <n> images, world frame <w>)", for a report.
  std::string describe() const;

 private:
  BagSequence();
  static BagSequence openBag(const std::filesystem::path& bag, const BagOptions& options);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace facet::rosio
