#pragma once
/// @file
/// Reconstruction of one view: organized cloud (camera frame) → planar segments on the image grid →
/// a valid B-Rep whose faces point towards the camera. Neighbouring segments that meet in a crease
/// share their border (on the intersection line of the two planes) and their corners (where three
/// planes meet), so they are neighbours in the B-Rep.
///
/// Depth noise grows with distance, so every threshold is a function of depth z (metres):
/// σ(z) = sigma_min_m + sigma_k_per_m · z².

#include <facet/brep/brep.hpp>
#include <facet/recon/cloud.hpp>

#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace facet::recon {

/// Planar segmentation on the image grid (cell-wise plane fits grown into regions, regions merged,
/// then refined per pixel; after CAPE, Proença & Gao 2018, and PEAC, Feng et al. 2014).
struct SegmentationParams {
  int cell_size_px = 8;               ///< side of the square cells that get a plane fit each
  double cell_valid_fraction = 0.75;  ///< a cell needs this share of valid pixels to be fitted
  double sigma_min_m = 0.0008;        ///< depth noise floor σ at z = 0
  double sigma_k_per_m = 0.0025;      ///< quadratic growth of σ with depth (Kinect ≈ 0.0025, ENSENSO less)
  double cell_rms_max_sigma = 2.0;    ///< a cell is planar when its fit RMS ≤ this · σ(z)
  double grow_angle_max_rad = 0.21;   ///< ≈ 12°: cell normal vs region normal while growing
  double grow_dist_max_sigma = 4.0;   ///< cell centre distance to the region plane, in σ(z)
  int min_region_cells = 3;           ///< regions of fewer cells are not used as planes
  double merge_angle_max_rad = 0.14;  ///< ≈ 8°: two regions may merge ...
  double merge_rms_max_sigma =
      2.0;  ///< ... when their joint fit, and each of them on the joint plane, has normalised RMS ≤ this
  double merge_angle_sigma_k = 2.0;   ///< normals may also differ by this many σ of their fits' normal uncertainty ...
  double merge_angle_cap_rad = 0.35;  ///< ... but never by more than this (≈ 20°: creases stay apart)
  int merge_gap_cells =
      2;  ///< regions separated by up to this many cells (missing, non-planar or specks) are merge candidates too
  double pixel_dist_max_sigma = 3.0;     ///< a pixel joins a plane within this · σ(z)
  int min_segment_px = 300;              ///< smaller segments are dropped (counted)
  double strip_max_px = 3000;            ///< a segment below this size ...
  double strip_border_fraction = 0.3;    ///< ... with this share of its pixels on its border is a strip (dissolved)
  int gap_fill_px = 8;                   ///< neighbours grow up to this many pixels into a dissolved strip ...
  double gap_fill_dist_max_sigma = 8.0;  ///< ... taking pixels within this · σ(z) of their plane
  /// Where the holes form a grid (holes of at most this many pixels along a row or a column, between
  /// two measured pixels, make at least 10 % of the measured pixels), they are bridged: they do not
  /// count against a cell's valid share, and where the pixels on both sides lie
  /// on the same plane (each within pixel_dist_max_sigma · σ(z) of it: the depth-discontinuity test
  /// across the gap) the hole takes that plane's label, so a grid of one-pixel holes (depth registered
  /// into another camera by projection, as consumer cameras deliver it) does not cut a surface into
  /// strips. Bridged pixels get no depth: they are never fitted, and coverage does not count them.
  /// 0 turns bridging off.
  int bridge_gap_px = 2;
};

/// Faces from segments: borders traced on the pixel grid, lifted onto the planes, simplified.
struct FaceParams {
  double simplify_tol_m = 0.003;       ///< Douglas–Peucker tolerance in metres at z = 0 ...
  double simplify_tol_per_m = 0.004;   ///< ... growing linearly with depth
  double crease_angle_min_rad = 0.17;  ///< ≈ 10°: flatter junctions are not put on an intersection line
  double crease_gap_m = 0.01;          ///< a border is a crease when both sides reach the intersection
  double crease_gap_per_m2 = 0.01;     ///<   line within crease_gap_m + crease_gap_per_m2 · z² ...
  double crease_fraction_min = 0.8;    ///< ... at this share of its pixels
  double corner_dist_max_m = 0.03;     ///< a three-plane corner farther than this from its pixel ray is refused
  double min_area_m2 = 0.0008;         ///< smaller faces are dropped (counted)
  double min_hole_area_m2 = 0.0002;    ///< smaller holes (speckles of missing pixels) are filled
  /// A segment whose plane the camera sees at more than this angle (between its normal and the ray to
  /// its centroid) is dropped (counted in dropped_grazing): what a depth camera returns there is
  /// mostly the mixed pixels of a depth jump, a surface that is not there. π/2: off (the default; the
  /// simulated N10 measures nothing beyond its incidence limit anyway). calib/tracker_sr300.json sets
  /// 75° for depth registered into another camera, whose jump edges smear into slanted strips.
  double max_incidence_rad = 1.5707963267948966;
  /// BuildParams::snap_tol_m for the builder. Shared vertices are computed once and are bit-identical, so
  /// this only has to absorb the rounding of repaired faces (1 nm); larger values let the builder's
  /// T-junction split fold thin parts of a loop onto each other.
  double snap_tol_m = 1e-8;
};

/// The working surface (table): its plane and extent, known in advance, in the world frame.
struct TableConfig {
  brep::Plane plane_world;                    ///< normal pointing up, out of the table
  std::vector<Eigen::Vector3d> extent_world;  ///< polygon of the table top (≥ 3 points in the plane)
  double normal_tol_rad = 0.087;              ///< ≈ 5°
  /// A face within this distance of the plane is working surface (never removed). The plane's own
  /// uncertainty (hand-eye, sensor bias) is a few millimetres; a wider band makes thin objects and a
  /// bowl's inner floor 1 cm up part of the table for good (2 cm before the curved objects came in).
  double offset_tol_m = 0.008;
};

struct ReconstructParams {
  SegmentationParams segmentation;
  FaceParams faces;
  DepthLimits limits;
  /// Check the B-Rep with validate() and drop faces that violate an invariant (costs a little time).
  bool validate = true;
};

/// What the reconstruction measured per face.
struct FaceStats {
  brep::FaceId id = brep::kNoFace;
  std::uint64_t pixel_count = 0;  ///< pixels of the segment (= Face::support)
  double rms_m = 0.0;             ///< RMS distance of the segment's points to the face plane
  double mean_depth_m = 0.0;
  std::size_t neighbours = 0;  ///< faces it shares an edge with
  bool working_surface = false;
};

struct ReconstructResult {
  brep::BRep brep;               ///< camera frame unless reconstruct got T_world_cam
  std::vector<FaceStats> stats;  ///< one per face, in brep.faces() order
  /// Face ID per pixel (row-major, width × height); brep::kNoFace where no face.
  std::vector<brep::FaceId> labels;
  int width = 0;
  int height = 0;
  int dropped_small = 0;  ///< segments below min_segment_px or faces below min_area_m2
  /// Share of the pixels with depth (within the depth limits) that lie on a face of the B-Rep, 0..1.
  double coverage = 0.0;
  std::uint64_t measured_px = 0;  ///< pixels with depth within the limits
  std::uint64_t bridged_px = 0;   ///< pixels without depth that took a face's label (bridge_gap_px)
  int dropped_invalid = 0;        ///< faces that could not be made valid
  int dropped_grazing = 0;        ///< segments seen beyond FaceParams::max_incidence_rad
  int repaired_faces = 0;         ///< faces whose simplified border crossed itself, split into simple pieces
  int corner_fallbacks = 0;       ///< corners not put on a plane intersection (too far from their ray)
  double segment_ms = 0.0;        ///< time of segmentation
  double faces_ms = 0.0;          ///< time of tracing, lifting, building and validating
};

/// Reconstructs a view. `cloud_cam` in the camera frame; with T_world_cam the B-Rep is returned in
/// the world frame (and the table config, given in the world frame, is matched there); without it the
/// B-Rep stays in the camera frame and a table config is taken to be in the camera frame too.
/// Throws facet::Error on a bad cloud (see checkCloud) or bad parameters.
ReconstructResult reconstruct(const OrganizedCloud& cloud_cam, const ReconstructParams& params = {},
                              const std::optional<TableConfig>& table = std::nullopt,
                              const std::optional<Eigen::Isometry3d>& T_world_cam = std::nullopt);

/// The parameters as a one-line-per-field text for reports.
std::string describe(const ReconstructParams& params);

}  // namespace facet::recon
