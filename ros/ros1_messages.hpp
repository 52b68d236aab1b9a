#pragma once
// ROS 1 messages into plain.hpp's types, for the C++17 files that include ROS (bag_reader.cpp,
// node.cpp). Not API. The message is taken by value: a caller that moves it in gives up its buffer
// without a copy.
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/PointField.h>

#include <utility>

#include "plain.hpp"

namespace facet::rosio {

inline plain::Image toPlain(sensor_msgs::Image msg) {
  plain::Image image;
  image.encoding = msg.encoding;
  image.width = msg.width;
  image.height = msg.height;
  image.step = msg.step;
  image.big_endian = msg.is_bigendian != 0;
  image.data = std::move(msg.data);
  image.stamp_s = msg.header.stamp.toSec();
  image.frame_id = msg.header.frame_id;
  return image;
}

/// x, y, z as FLOAT32 (offset -1 where a field is missing or of another type).
inline plain::Cloud toPlain(sensor_msgs::PointCloud2 msg) {
  plain::Cloud c;
  c.width = msg.width;
  c.height = msg.height;
  c.point_step = msg.point_step;
  c.row_step = msg.row_step;
  c.big_endian = msg.is_bigendian != 0;
  for (const auto& f : msg.fields) {
    if (f.datatype != sensor_msgs::PointField::FLOAT32) continue;
    const int offset = static_cast<int>(f.offset);
    if (f.name == "x") c.x_offset = offset;
    if (f.name == "y") c.y_offset = offset;
    if (f.name == "z") c.z_offset = offset;
  }
  c.data = std::move(msg.data);
  c.stamp_s = msg.header.stamp.toSec();
  c.frame_id = msg.header.frame_id;
  return c;
}

}  // namespace facet::rosio
