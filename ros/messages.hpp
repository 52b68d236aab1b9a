#pragma once
/// @file
/// What facet's ROS layer needs from a ROS message's contents (plain.hpp), without ROS, so that a
/// ROS 2 port reuses it unchanged: a depth image's bytes as sensor_msgs/Image carries them into an organized cloud, a
/// sensor_msgs/CameraInfo's K into a pinhole camera, an organized sensor_msgs/PointCloud2 into a
/// cloud, and the world model into coloured triangle lists (what visualization_msgs/Marker draws).

#include <facet/brep/brep.hpp>
#include <facet/recon/cloud.hpp>
#include <facet/sensor/camera.hpp>
#include <facet/tracker/tracker.hpp>

#include <Eigen/Geometry>
#include <array>
#include <vector>

#include "plain.hpp"

namespace facet::rosio {

/// The depth image back-projected with `camera` (which must have the image's size): 16UC1 / mono16
/// with `depth_scale_m` metres per unit (0 = nothing measured; REP 118's millimetres are 0.001),
/// 32FC1 in metres (0 or NaN = nothing measured). Throws facet::Error (kInvalidArgument) naming the
/// encoding, or the sizes, for an image it cannot read: another encoding, a step shorter than a row,
/// a buffer shorter than height × step, a size other than the camera's.
recon::OrganizedCloud cloudFromImage(const plain::Image& image, const sensor::PinholeCamera& camera,
                                     double depth_scale_m);

/// Whether cloudFromImage reads images of this encoding; throws facet::Error naming it otherwise.
void checkDepthEncoding(const std::string& encoding);

/// A sensor_msgs/CameraInfo: K (row-major 3 × 3) and the image size. Throws facet::Error when K is not
/// a pinhole matrix (zero or negative focal length, skew, a last row other than 0 0 1).
sensor::PinholeCamera cameraFromInfo(const std::array<double, 9>& K, std::uint32_t width, std::uint32_t height);

/// The cloud (camera frame, metres; NaN where nothing was measured). Throws facet::Error for an
/// unorganized cloud (height 1), missing x/y/z FLOAT32 fields or a buffer shorter than its size.
recon::OrganizedCloud cloudFromPointCloud(const plain::Cloud& cloud);

/// A row-major 4 × 4 matrix (a tf lookup's) as a pose.
Eigen::Isometry3d isometryFromMatrix(const plain::Matrix4& m);

/// The world's faces for RViz (world frame), each coloured by what the last view decided of it:
/// validated green, added (inserted) blue, occluded grey, the working surface pale, any other face
/// (kept, not seen, merged into) white.
std::vector<plain::FaceMarker> faceMarkers(const brep::BRep& world, const ViewReport& last_view);

}  // namespace facet::rosio
