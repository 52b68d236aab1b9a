#pragma once
/// @file
/// Eye-in-hand calibration of the ENSENSO N10 on the flange of the KUKA LWR 4.
///
/// Unknowns: X = T_flange_cam (camera in the flange frame) and T_base_plate (the dot plate in the
/// robot base). Every view i gives T_base_plate = T_base_flange(q_i) · X · T_cam_plate_i.
/// Pipeline: per-view plate pose from the dots (homography + Gauss–Newton PnP), closed-form
/// AX = XB (Park & Martin 1994), then Ceres minimises the dots' reprojection error in pixels through
/// base → flange → camera with a robust loss; covariance of X from ceres::Covariance.
/// Cameras are sensor::PinholeCamera / sensor::StereoCamera (rectified, no distortion: dots are given
/// in rectified pixels), with both cameras' own intrinsics and the full T_left_right.

#include "facet/robot/kinematics.hpp"
#include "facet/sensor/camera.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace facet::calib {

/// A grid of dots. Dot k = r · cols + c lies at p_plate = ((c − (cols−1)/2)·s, (r − (rows−1)/2)·s, 0):
/// the plate frame is centred on the grid, z is the plate normal. Dark dots on a bright plate; the
/// coded ones (markers) are larger, so that an image of part of the plate says which dots it shows
/// (calib/plate_image.hpp). The defaults are calib/plate.json's.
struct DotPlate {
  int rows = 7;
  int cols = 9;
  double spacing_m = 0.025;
  double dot_diameter_m = 0.009;     ///< plain dots
  double marker_diameter_m = 0.014;  ///< coded dots
  double border_m = 0.020;           ///< bright plate beyond the outer dots' centres
  /// rows strings of cols characters, 'O' a marker, '.' a plain dot; row r of the plate first.
  /// Empty: no code (observation files and simulated dots only; an image cannot be identified).
  std::vector<std::string> code = {"OOO.O.O.O", ".O..O..O.", "OOOO.O.O.", ".OO..O...",
                                   "O....OOOO", "OO.O.OO.O", ".....OO.."};
};

/// Dot positions in the plate frame, in the order above. Throws facet::Error on a bad plate.
std::vector<Eigen::Vector3d> plateDots(const DotPlate& plate);

/// Plate validation beyond plateDots: diameters that fit the pitch, a code of the grid's size made
/// of 'O' and '.'. Throws facet::Error naming the field.
void validatePlate(const DotPlate& plate);

/// One robot pose and what the camera saw there. dots_*_px hold one entry per plate dot, in plate
/// order; dots_right_px may be empty (left camera only). seen_* mark the dots that were found (part
/// of the plate outside the image, hidden or rejected); empty means every dot was seen. An unseen
/// dot's entry is ignored.
struct HandEyeView {
  Eigen::VectorXd q_rad;
  std::vector<Eigen::Vector2d> dots_left_px;
  std::vector<Eigen::Vector2d> dots_right_px;
  std::vector<bool> seen_left;
  std::vector<bool> seen_right;
};

/// Whether dot k counts in `seen` (empty: every dot does).
inline bool dotSeen(const std::vector<bool>& seen, std::size_t k) { return seen.empty() || seen[k]; }

/// Minimum number of seen dots per camera and view (the plate pose needs a homography's worth and more).
inline constexpr std::size_t kMinSeenDots = 6;

/// Known truth of simulated observations (absent for real data).
struct HandEyeGroundTruth {
  Eigen::Isometry3d T_flange_cam = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_base_plate = Eigen::Isometry3d::Identity();
  std::vector<int> corrupted_views;  ///< indices of views whose dots were shifted on purpose
};

struct HandEyeObservations {
  robot::RobotModel robot = robot::lwr4Nominal();
  sensor::StereoCamera camera =
      sensor::nominalEnsensoN10().camera;  ///< nominal N10 until a device calibration replaces it
  DotPlate plate;
  std::vector<HandEyeView> views;
  std::optional<HandEyeGroundTruth> ground_truth;
};

enum class RobustLoss { kNone, kHuber, kCauchy };

struct HandEyeParams {
  RobustLoss loss = RobustLoss::kCauchy;
  double loss_scale_px = 1.0;           ///< residual (px) where the robust loss starts to bend
  bool use_right_camera = true;         ///< add the right camera's dots where a view has them
  bool estimate_joint_offsets = false;  ///< also refine zero offsets of joints 2..6 (1 and 7 are
                                        ///< not observable apart from the plate pose and X)
  double outlier_rms_min_px = 1.0;      ///< a view is an outlier when its RMS exceeds both this ...
  double outlier_rms_factor = 5.0;      ///< ... and this times the median view RMS
  int max_iterations = 100;
  bool compute_covariance = true;
};

struct HandEyeResult {
  Eigen::Isometry3d T_flange_cam = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_base_plate = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_flange_cam_closed_form = Eigen::Isometry3d::Identity();  ///< Park–Martin start
  /// Covariance of X in its tangent space, order (rx, ry, rz, tx, ty, tz): rotation as a small
  /// rotation vector δ with R = exp(δ)·R̂ (rad), translation in m; scaled by the residual variance.
  Eigen::Matrix<double, 6, 6> covariance_T_flange_cam = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Vector3d sigma_rot_deg = Eigen::Vector3d::Zero();   ///< 1-σ per axis
  Eigen::Vector3d sigma_trans_mm = Eigen::Vector3d::Zero();  ///< 1-σ per axis
  double sigma_rot_total_deg = 0.0;                          ///< sqrt(trace): RMS size of the rotation error
  double sigma_trans_total_mm = 0.0;                         ///< sqrt(trace): RMS size of the translation error
  bool covariance_valid = false;
  Eigen::VectorXd joint_offsets_rad;    ///< refined zero offsets (zeros unless estimated)
  std::vector<double> rms_px_per_view;  ///< after refinement, every view (outliers included)
  std::vector<int> outlier_views;
  double rms_px = 0.0;  ///< over inlier views
  int num_views = 0;
  int iterations = 0;
  double solve_time_ms = 0.0;  ///< whole calibrateHandEye call
};

/// Throws facet::Error naming the first problem: too few views, wrong joint count, joint outside
/// its limits, dot count not matching the plate, non-finite seen dots, fewer than kMinSeenDots seen
/// dots, bad plate or intrinsics.
void validateObservations(const HandEyeObservations& obs);

/// Pose of the plate in the camera, T_cam_plate, from ≥ 4 dots: normalised DLT homography,
/// decomposition, then Gauss–Newton on the reprojection error. With `seen`, only those dots count.
Eigen::Isometry3d estimatePlatePose(const sensor::PinholeCamera& camera, const std::vector<Eigen::Vector3d>& p_plate,
                                    const std::vector<Eigen::Vector2d>& dots_px, const std::vector<bool>& seen = {});

/// Closed-form AX = XB after Park & Martin, "Robot sensor calibration: solving AX = XB on the
/// Euclidean group", IEEE T-RA 10(5), 1994, over all view pairs. Returns X = T_flange_cam.
/// Throws facet::Error with fewer than 3 views or when the relative rotations' axes are all parallel.
Eigen::Isometry3d solveAxXbParkMartin(const std::vector<Eigen::Isometry3d>& T_base_flange,
                                      const std::vector<Eigen::Isometry3d>& T_cam_plate);

/// The whole pipeline. Throws facet::Error on bad input (see validateObservations) or degeneracy.
HandEyeResult calibrateHandEye(const HandEyeObservations& obs, const HandEyeParams& params = {});

/// Pixel position of p_cam, or nullopt behind the camera.
std::optional<Eigen::Vector2d> project(const sensor::PinholeCamera& camera, const Eigen::Vector3d& p_cam);

/// Angle of R_a⁻¹·R_b in degrees, and |t_a − t_b| in millimetres.
double rotationErrorDeg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b);
double translationErrorMm(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b);

}  // namespace facet::calib
