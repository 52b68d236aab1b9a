#pragma once
/// @file
/// The ROS 1 side of `facet track --bag` (C++17, see plain.hpp): a bag's messages and its tf, in
/// plain types. Errors are std::runtime_error with a message that names the topic and the time stamp;
/// bag.hpp's BagSequence turns them into facet::Error.

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "plain.hpp"

namespace facet::rosio {

struct BagReaderOptions {
  std::string topic;         ///< the image (or cloud) topic
  bool clouds = false;       ///< sensor_msgs/PointCloud2 on `topic` instead of sensor_msgs/Image
  std::string info_topic;    ///< sensor_msgs/CameraInfo
  std::string world_frame;   ///< empty: "world" where the bag's tf has it, else "map"
  std::string camera_frame;  ///< empty: each message's frame_id
  double max_tf_gap_s = 0.5;
};

/// One image (or cloud) message of the topic, with its camera's pose.
struct BagMessage {
  double stamp_s = 0.0;
  std::string frame_id;                                                        ///< the frame its pose was looked up for
  std::string encoding;                                                        ///< an image's (empty for a cloud)
  plain::Matrix4 T_world_cam{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};  ///< row-major
};

class BagReader {
 public:
  /// Opens the bag, reads its tf, camera info and the topic's index, and looks every message's pose
  /// up at its stamp (interpolated by tf2). Throws std::runtime_error naming what is wrong.
  explicit BagReader(const std::string& path, const BagReaderOptions& options);
  ~BagReader();
  BagReader(BagReader&&) noexcept;
  BagReader& operator=(BagReader&&) noexcept;

  const std::vector<BagMessage>& messages() const;
  /// The camera info (the first message; one that changes later is refused when the bag is opened).
  const std::optional<plain::CameraInfo>& cameraInfo() const;
  const std::string& worldFrame() const;
  /// Message k's contents (the topic's type).
  plain::Image image(std::size_t k) const;
  plain::Cloud cloud(std::size_t k) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace facet::rosio
