#pragma once
/// @file
/// A recorded sequence of views, as a robot writes it: one depth image (or organized cloud) and the
/// camera pose the robot reported per view. `facet track` and the tests read sequences through this.
///
/// Layouts (the folder's files decide; frames are taken in the order of their number):
/// - depth images: `frame-NNNNNN.depth.png` (16-bit, 0 = nothing measured; metres per unit given by
///   the caller, e.g. 0.0001 for 0.1 mm) + `frame-NNNNNN.pose.txt` (T_world_cam, four lines of four
///   numbers), optional `frame-NNNNNN.color.png` (the colour image registered to the depth), and
///   `intrinsics.txt` (K, three lines of three numbers) in the folder (the 7-Scenes / APC layout);
/// - clouds: `frame-NNNNNN.pcd` (organized, camera frame, metres) + `frame-NNNNNN.pose.txt`;
/// - a manifest JSON for anything else: {"intrinsics": "K.txt", "depth_scale_m": 0.001, "views":
///   [{"depth": "a.png" | "cloud": "a.pcd", "pose": "a.txt" | 4 × 4 array, "color": "a.rgb.png",
///   "time_s": 1.5}, ...]}, paths relative to the manifest, every key but "views" and each view's
///   measurement and pose optional.

#include <facet/recon/cloud.hpp>
#include <facet/sensor/camera.hpp>

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace facet::sequence {

struct View {
  std::string name;                 ///< "frame-000003" (the file stem), or "view 4" in a manifest
  std::filesystem::path depth;      ///< 16-bit depth PNG, or empty
  std::filesystem::path cloud;      ///< organized PCD cloud, or empty (exactly one of the two is set)
  std::filesystem::path color;      ///< colour PNG of the same frame, or empty
  std::filesystem::path pose_file;  ///< where the pose came from (empty when inline in a manifest)
  Eigen::Isometry3d T_world_cam = Eigen::Isometry3d::Identity();
  std::optional<double> time_s;  ///< the manifest's time stamp, if any
};

struct Sequence {
  std::filesystem::path root;                       ///< the folder, or the manifest file
  std::vector<View> views;                          ///< in order
  std::optional<std::filesystem::path> intrinsics;  ///< intrinsics.txt, or the manifest's
  std::optional<double> depth_scale_m;              ///< the manifest's, if any
};

/// Lists a sequence folder or reads a manifest, and reads and checks every pose (so a bad pose is
/// refused before the first view is integrated). Throws facet::Error (kInvalidFile) naming the file:
/// a folder with no views, a depth image or cloud without its pose file (or a pose without its depth
/// image or cloud), a pose that cannot be read or is not rigid, a manifest entry with neither or both
/// of "depth" and "cloud".
Sequence open(const std::filesystem::path& path);

/// One view's organized cloud in the camera frame: the depth image back-projected with `camera` and
/// `depth_scale_m` (an image of another size than the camera's is refused, naming the file and both
/// sizes), or the PCD cloud. Throws facet::Error (kInvalidFile) naming the file when it cannot be read.
recon::OrganizedCloud loadCloud(const View& view, const sensor::PinholeCamera& camera, double depth_scale_m);

/// The size of a view's depth image or cloud (read from the file's header).
std::pair<int, int> imageSize(const View& view);

}  // namespace facet::sequence
