#pragma once
/// @file
/// View-to-world registration: refines the camera pose a robot reports for a view by aligning the
/// view's B-Rep C (planar faces) to the world model W, before classification. The paper has no such
/// step; it assumes exact poses. On a robot the LWR 4's encoders, its DH model and the hand-eye X are
/// off by fractions of a degree and a few millimetres, which is what the classifier's thresholds
/// (5 mm depth tolerance, η's 1 cm) cannot absorb: a face measured where it was would be called
/// removed.
///
/// How it works, in two steps:
/// 1. **Consensus over plane correspondences.** Pairs (c, w) of a current and a world face whose
///    normals agree within `search_angle_deg` and whose planes and extents come within
///    `search_distance_m` are the candidates. Three pairs with independent normals give a rigid
///    transform in closed form (rotation from the normals, translation from the three plane offsets);
///    each such hypothesis, and the reported pose itself, is scored by the area of current faces it
///    lays onto a world face (normal within `inlier_angle_deg`, plane within `inlier_distance_m`,
///    the faces overlapping). Faces that changed (an object moved, removed or added) do not agree
///    with one another's motion, so the static scene decides.
/// 2. **Robust Gauss-Newton** from the best hypothesis within the bound: points sampled inside each
///    current face are associated with the world face that contains them and lies nearest along
///    its normal (candidates only), and the camera pose perturbation ξ (rotation, translation, camera
///    frame) minimises the Cauchy-weighted point-to-plane distances plus a prior ξᵀ Σ⁻¹ ξ (Σ from
///    `prior_*`: how far reported poses are expected to be off). The prior keeps the directions the
///    faces do not determine (a view of the table alone fixes only its height and tilt) at the
///    reported pose, and its covariance gives the reported uncertainty.
///
/// A view is **refused** (RegistrationResult::refused says why; SceneTracker::integrate throws
/// facet::Error with ErrorCode::kRefused and leaves the world untouched) when the correction it
/// needs exceeds the bound (`max_translation_m`, `max_rotation_deg`): either the refined correction
/// itself, or a hypothesis beyond the bound that lays at least twice the area of the best one within
/// it onto the world (the view fits the world, but only somewhere the robot cannot have been off by).
/// A view that shares no surface with the world (a new part of the table, an empty world) keeps
/// its reported pose.

#include <facet/brep/brep.hpp>

#include <nlohmann/json.hpp>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>

namespace facet::registration {

struct RegistrationParams {
  bool enabled = true;  ///< off: the tracker integrates at the reported pose, as the paper
  /// The bound: a view needing a larger camera correction is refused.
  double max_translation_m = 0.02;
  double max_rotation_deg = 2.0;
  /// The prior (1σ per axis, camera frame): how far a reported pose is expected to be off.
  double prior_translation_m = 0.01;
  double prior_rotation_deg = 1.0;
  /// Candidate pairs: normals within this angle, planes and extents within this distance.
  double search_angle_deg = 12.0;
  double search_distance_m = 0.15;
  /// A current face agrees with a world face under a hypothesis within these.
  double inlier_angle_deg = 2.0;
  double inlier_distance_m = 0.006;
  /// Faces smaller than this take no part (their planes are too uncertain).
  double min_face_area_m2 = 0.001;
  int hypotheses = 128;           ///< triples drawn for the consensus
  int iterations = 10;            ///< Gauss-Newton steps at most
  double robust_scale_m = 0.002;  ///< Cauchy scale of the point-to-plane distances
  /// Per-face plane noise the fit assumes before it has residuals of its own.
  double plane_sigma_m = 0.0005;
  std::uint64_t seed = 1;  ///< the consensus draws (reproducible)
  /// For the tracker, where it has the view's measured depth: a correction is kept only where the
  /// measurement agrees (within the change detector's δ(z)) with the world's depth on at least as many
  /// pixels at the corrected pose as at the reported one; otherwise the view is integrated at the
  /// reported pose and counted as known only to the prior. A fit of fragmented faces can lock onto a
  /// wrong match with a small 1σ (seen on the real APC sequence, 5° off); the depth cannot be fooled so.
  bool verify_depth = false;

  /// Throws facet::Error (kInvalidArgument) naming the field on a negative, non-finite or
  /// out-of-range value.
  void check() const;
};

/// Per axis of the camera frame: rotation about x, y, z (rad), then translation along x, y, z (m).
using Vector6d = Eigen::Matrix<double, 6, 1>;

struct RegistrationResult {
  bool used = false;  ///< registration ran (enabled)
  /// The corrected camera pose: T_world_cam_corrected = correction * T_world_cam_reported, and a point
  /// x of the view (world frame) goes to correction * x. Identity when refused or not used.
  Eigen::Isometry3d correction = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_world_cam = Eigen::Isometry3d::Identity();  ///< the pose the view is integrated at
  double translation_m = 0.0;                                     ///< how far the camera moved
  double rotation_deg = 0.0;                                      ///< how far it turned
  Vector6d sigma = Vector6d::Zero();                              ///< 1σ of the camera pose after the fit (rad, m)
  int constrained_axes = 0;       ///< axes the faces determine better than the prior (0..6)
  std::size_t current_faces = 0;  ///< current faces large enough to take part
  std::size_t matched_faces = 0;  ///< of those: lying on a world face after the fit
  double current_area_m2 = 0.0;
  double matched_area_m2 = 0.0;
  double reported_area_m2 = 0.0;  ///< area the reported pose lays onto the world (the consensus score)
  double rms_m = 0.0;             ///< point-to-plane residual of the matched samples
  int hypotheses_scored = 0;
  int iterations = 0;
  double ms = 0.0;
  /// The fit did not lay more of the view onto the world than the reported pose (or wandered beyond
  /// the bound without fitting clearly better there): the reported pose was kept.
  bool kept_reported = false;
  std::optional<std::string> refused;  ///< why the view was refused
  nlohmann::json toJson() const;       ///< one JSON object; the tracker's report embeds it
};

/// Registers the view `current` (world frame, placed with the reported `T_world_cam`) to `world`.
/// Never throws on a view that does not fit (the result says so); throws facet::Error on invalid
/// params or a non-rigid pose.
RegistrationResult registerView(const brep::BRep& world, const brep::BRep& current,
                                const Eigen::Isometry3d& T_world_cam, const RegistrationParams& params);

}  // namespace facet::registration
