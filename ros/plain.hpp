#pragma once
/// @file
/// The boundary between facet (C++20) and ROS 1 (whose message headers do not compile as C++20:
/// they use std::allocator<void>::rebind, which C++20 removed). The translation units that include
/// ROS headers (bag_reader.cpp, node.cpp) are C++17 and see only this header's plain types and the
/// interfaces built on them (bag_reader.hpp, node_core.hpp); facet's side (C++20) converts them.
/// Nothing here includes facet or ROS; the two name helpers at the end serve both sides.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace facet::rosio::plain {

/// A rigid transform as a row-major 4 × 4 matrix.
using Matrix4 = std::array<double, 16>;

/// A sensor_msgs/Image's contents.
struct Image {
  std::string encoding;
  std::uint32_t width = 0, height = 0, step = 0;
  bool big_endian = false;
  std::vector<std::uint8_t> data;
  double stamp_s = 0.0;
  std::string frame_id;
};

/// A sensor_msgs/PointCloud2's contents (x, y, z FLOAT32 offsets; -1 where a field is missing).
struct Cloud {
  std::uint32_t width = 0, height = 0, point_step = 0, row_step = 0;
  bool big_endian = false;
  int x_offset = -1, y_offset = -1, z_offset = -1;
  std::vector<std::uint8_t> data;
  double stamp_s = 0.0;
  std::string frame_id;
};

/// A sensor_msgs/CameraInfo's K (row-major) and size.
struct CameraInfo {
  std::array<double, 9> K{};
  std::uint32_t width = 0, height = 0;
  double stamp_s = 0.0;
};

/// The camera info topic beside an image topic: /camera/depth/image_rect_raw → /camera/depth/camera_info.
inline std::string infoTopicBeside(const std::string& image_topic) {
  const auto slash = image_topic.rfind('/');
  return slash == std::string::npos ? std::string("camera_info") : image_topic.substr(0, slash + 1) + "camera_info";
}

/// A frame ID as tf2 keeps it: without a leading slash.
inline std::string tfFrame(std::string frame) {
  if (!frame.empty() && frame.front() == '/') frame.erase(0, 1);
  return frame;
}

/// One visualization_msgs/Marker (TRIANGLE_LIST) of a world face.
struct FaceMarker {
  std::uint32_t face = 0;
  std::array<float, 4> rgba{1, 1, 1, 1};
  std::vector<std::array<float, 3>> triangle_points;  ///< 3 per triangle
};

}  // namespace facet::rosio::plain
