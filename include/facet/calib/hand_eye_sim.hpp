#pragma once
/// @file
/// Synthetic hand-eye observations with a known ground truth, for tests, the benchmark and
/// `facet calibrate --simulate`.

#include "facet/calib/hand_eye.hpp"
#include "facet/calib/plate_image.hpp"
#include "facet/robot/reach.hpp"

#include <cstdint>

namespace facet::calib {

struct SimulationParams {
  int num_views = 20;
  double noise_px = 0.2;           ///< σ of Gaussian dot noise
  double outlier_fraction = 0.0;   ///< share of views whose dots are corrupted
  double outlier_shift_px = 30.0;  ///< corrupted views: all dots shifted by this much (random
                                   ///< direction) plus 0.3× that as per-dot scatter
  std::uint64_t seed = 1;
  bool stereo = false;                ///< also simulate the right camera's dots
  double joint_spread_rad = 0.5;      ///< joint configurations: uniform ± this around a viewing pose
  double image_margin_px = 10.0;      ///< all dots at least this far inside the image ...
  double min_visible_fraction = 1.0;  ///< ... or this share of them (the rest marked unseen: the plate
                                      ///< cut by the image border)
  double range_min_m = 0.3;           ///< N10 nominal working range
  double range_max_m = 1.4;
  double incidence_max_rad = 1.0;  ///< plate normal vs viewing ray
  Eigen::Isometry3d T_flange_cam = robot::nominalFlangeCam();
};

/// The simulation behind a rendered image set: stereo, noise-free dots (the images carry the noise),
/// at least `min_visible_fraction` of the plate in both images, dots 2 px inside the border seen.
SimulationParams imageSetSimulation(int num_views, std::uint64_t seed, double min_visible_fraction = 0.6);

/// Draws views at random joint configurations within limits where the whole plate is in view;
/// the plate lies on a table below the viewing pose. Fills ground_truth.
/// Throws facet::Error on bad parameters or when no such configurations are found.
HandEyeObservations simulateObservations(const SimulationParams& params,
                                         const robot::RobotModel& robot = robot::lwr4Nominal(),
                                         const sensor::StereoCamera& camera = sensor::nominalEnsensoN10().camera,
                                         const DotPlate& plate = {});

/// The left (and, where the views have right dots, right) image of every view of simulated
/// observations, rendered at the ground truth's poses: `base`'s grey levels and noise, blur between
/// 0.6 and 1.1 px, the seed per view, and a glare on every fifth view (on the plate's centre).
/// Throws facet::Error without a ground truth.
struct ViewImages {
  GreyImage left;
  GreyImage right;  ///< empty (0 × 0) for a left-only view
};
std::vector<ViewImages> renderObservationImages(const HandEyeObservations& obs, const PlateImageParams& base = {});

/// Noise-free dots of the plate seen from T_base_flange(q) · X (left, and right when `stereo`).
/// Throws facet::Error when a dot is behind the camera.
HandEyeView renderView(const HandEyeObservations& setup, const Eigen::VectorXd& q_rad,
                       const Eigen::Isometry3d& T_flange_cam, const Eigen::Isometry3d& T_base_plate, bool stereo);

}  // namespace facet::calib
