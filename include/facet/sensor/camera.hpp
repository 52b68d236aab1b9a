#pragma once
/// @file
/// The stereo depth camera and its measurement limits L (paper 3.4).
///
/// Camera frame: x right, y down, z forward (optical axis), metres. Pixel coordinates follow OpenCV:
/// the centre of pixel (i, j) is at (u, v) = (i, j), and p_cam projects to u = fx x / z + cx,
/// v = fy y / z + cy. Poses are `Eigen::Isometry3d T_world_cam`, mapping camera-frame points into the
/// world frame (p_world = T_world_cam * p_cam).

#include <Eigen/Geometry>
#include <filesystem>
#include <numbers>
#include <string>

namespace facet::sensor {

/// The one pinhole model of facet (no distortion: images are rectified). Every module that needs
/// intrinsics (reconstruction, projection, change detection, simulation, calibration) uses this type;
/// fill it by field name (`{.width = 752, .height = 480, .fx = ...}`), never by position.
/// The nominal ENSENSO N10 values are nominalEnsensoN10() (= calib/ensenso_n10.json).
struct PinholeCamera {
  int width = 0;  ///< image size the intrinsics belong to, pixels
  int height = 0;
  double fx = 0.0;  ///< focal lengths, pixels
  double fy = 0.0;
  double cx = 0.0;  ///< principal point, pixels (OpenCV convention: pixel centres at integers)
  double cy = 0.0;

  /// Throws facet::Error naming the bad field (size or focal length not positive, non-finite values).
  void check() const;
  /// The same camera with images `factor` times the size (width and height rounded, at least 1 px;
  /// focal lengths scaled; the principal point moved so pixel centres stay at integers): e.g. the
  /// view planner's quarter-size images. Throws facet::Error on a factor that is not positive.
  PinholeCamera scaled(double factor) const;
  bool operator==(const PinholeCamera&) const = default;
};

/// The stereo pair. The left camera is the reference (depth images and clouds are in its frame).
/// T_left_right maps right-camera points into the left camera's frame. The projector's stereo check
/// (SensorLimits::stereo_check) treats the pair as rectified: the right camera is the left one moved
/// by baseline_m() along its +x axis, which is what the N10's rectified images are; the hand-eye
/// calibration uses both cameras' own intrinsics and the full T_left_right.
struct StereoCamera {
  PinholeCamera left;
  PinholeCamera right;
  Eigen::Isometry3d T_left_right = Eigen::Isometry3d(Eigen::Translation3d(0.1, 0.0, 0.0));

  /// Distance between the two optical centres, metres.
  double baseline_m() const { return T_left_right.translation().norm(); }
  /// A rectified pair whose right camera has the left camera's intrinsics.
  static StereoCamera rectified(const PinholeCamera& camera, double baseline_m);
  /// Both cameras scaled (PinholeCamera::scaled), the same T_left_right.
  StereoCamera scaled(double factor) const;
  /// Throws facet::Error naming the bad field: either camera, a non-rigid T_left_right, or a
  /// baseline that is not positive.
  void check() const;
};

/// What makes a surface unmeasurable.
struct SensorLimits {
  double range_min_m = 0.3;  ///< depth (z) below which nothing is measured
  double range_max_m = 1.4;  ///< depth (z) beyond which nothing is measured
  /// Largest angle between the surface normal and the viewing ray that pattern stereo still measures.
  double incidence_max_rad = 60.0 * std::numbers::pi / 180.0;
  /// A point counts only where the right camera sees it too (no stereo shadow).
  bool stereo_check = true;
  /// Depth tolerance of the stereo check, metres at 1 m, growing with z².
  double stereo_depth_tol_m = 0.004;
  /// A face with fewer measurable pixels than this counts as not perceivable.
  int min_face_pixels = 30;

  void check() const;
};

/// Camera + limits as loaded from a calibration file (calib/ensenso_n10.json).
struct SensorConfig {
  StereoCamera camera;
  SensorLimits limits;
  bool nominal = true;  ///< values are the documented nominal ones, not a device calibration
  std::string model;
};

/// Loads a sensor file; throws facet::Error naming the file and field on a bad file.
SensorConfig loadSensorConfig(const std::filesystem::path& path);
/// The nominal ENSENSO N10 (the same values as calib/ensenso_n10.json).
SensorConfig nominalEnsensoN10();

/// Pose of a camera at `eye` looking at `target`, image x to the right of the view direction and
/// image y as close to world -z as possible (world z up; world y up when looking straight down).
Eigen::Isometry3d lookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target);

/// Throws facet::Error when T is not a rigid transform (orthonormal rotation, det +1, finite).
void checkRigid(const Eigen::Isometry3d& T, const char* name);

}  // namespace facet::sensor
