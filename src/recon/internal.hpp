#pragma once
// Internal to src/recon: the segmentation handed from the grid segmenter to the face builder, and
// the faces handed from the face builder (faces.cpp, face_polygons.cpp) to the robust build
// (build_robust.cpp) and the reconstruct() driver (reconstruct.cpp).
#include <Eigen/Core>
#include <cstdint>
#include <utility>
#include <vector>

#include "facet/brep/brep.hpp"
#include "facet/brep/geometry.hpp"
#include "facet/recon/cloud.hpp"
#include "facet/recon/reconstruct.hpp"

namespace facet::recon::internal {

/// Plane-fit sums of a set of points: plain ones for the RMS, and weighted by 1/σ(z)² for the fit.
struct PlaneSums {
  double n = 0.0;  // points
  Eigen::Vector3d s = Eigen::Vector3d::Zero();
  Eigen::Matrix3d ss = Eigen::Matrix3d::Zero();
  double w = 0.0;  // sum of weights × points
  Eigen::Vector3d sw = Eigen::Vector3d::Zero();
  Eigen::Matrix3d ssw = Eigen::Matrix3d::Zero();

  void add(const PlaneSums& o) {
    n += o.n;
    s += o.s;
    ss += o.ss;
    w += o.w;
    sw += o.sw;
    ssw += o.ssw;
  }
};

/// A plane fitted to sums, its normal pointing towards the camera (origin).
struct PlaneFit {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double offset_m = 0.0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  double normalised_mse = 0.0;  // mean of (distance / σ(z))²
  double rms_m = 0.0;           // plain RMS distance
  // Standard deviation of the normal's direction about the plane's shorter in-plane axis: for points
  // with noise σ along the normal it is 1 / sqrt(Σ (x_short / σ)²), scaled up by the measured normalised
  // RMS when that exceeds the model. Small, noisy or far fits have wobbly normals; large ones do not.
  double normal_sigma_rad = 0.0;
  bool ok = false;
};
PlaneFit fitPlane(const PlaneSums& sums);
/// Mean of (distance / σ(z))² of the points in `sums` to the plane n·x = offset_m.
double normalisedMseTo(const PlaneSums& sums, const Eigen::Vector3d& n, double offset_m);

struct Segment {
  PlaneFit plane;
  std::uint64_t pixels = 0;
};

struct Segmentation {
  int width = 0;
  int height = 0;
  std::vector<std::int32_t> labels;  // segment index per pixel, -1 for none
  std::vector<Segment> segments;     // sorted by pixel count, largest first
  int dropped_small = 0;
};

Segmentation segmentPlanes(const OrganizedCloud& cloud, const SegmentationParams& params);

inline double sigmaAt(const SegmentationParams& p, double z) { return p.sigma_min_m + p.sigma_k_per_m * z * z; }

// --- Faces from segments (faces.cpp) -----------------------------------------------------------------

// The faces built from the segments, and the segment each comes from (same order).
struct BuiltFaces {
  std::vector<brep::FaceInput> faces;
  std::vector<std::int32_t> segment;

  void add(brep::FaceInput in, std::size_t s) {
    faces.push_back(std::move(in));
    segment.push_back(static_cast<std::int32_t>(s));
  }
};

/// Faces from the segments: border loops traced and split into runs by the label across, then each
/// outer loop with its holes lifted onto the plane; what is left out is counted in `result`.
BuiltFaces buildFaces(const OrganizedCloud& cloud, const Segmentation& seg, const sensor::PinholeCamera& K,
                      const FaceParams& params, ReconstructResult& result);

// --- Face polygons: checks and repair (face_polygons.cpp) --------------------------------------------

/// Removes repeated points and spikes (a → b → a) that simplification can leave.
void cleanRing(std::vector<Eigen::Vector3d>& ring, double tol);
/// A vertex closer than tol to an edge it does not bound: the builder's T-junction split would make
/// the loop touch itself there.
bool nearlyTouches(const brep::Ring2& ring, double tol);
/// Removes vertices that nearly touch an edge they do not bound (tips of slivers); false if the ring
/// got too small.
bool removeNearTouches(brep::Ring2& ring, double tol);
/// Outer and holes simple, holes inside the outer, holes' interiors apart (they may touch).
bool validPolygon(const brep::Polygon2& poly, double touch_tol);
/// Even-odd region of all rings, as strictly simple polygons with holes (Clipper, 1 nm grid).
std::vector<brep::Polygon2> repairPolygon(const brep::Polygon2& poly);
/// Keeps the outer loop and, in order, each hole that still fits with those kept before it.
brep::Polygon2 keepFittingHoles(const brep::Polygon2& piece, double touch_tol);

// --- The robust build (build_robust.cpp) -------------------------------------------------------------

/// Builds the B-Rep; a face that the builder or validate() refuses is dropped and counted, so one bad
/// face never costs the whole view. Decides on the error's code and location, never on its message.
brep::BRep buildRobust(BuiltFaces& built, const brep::BuildParams& bp, bool validate, int& dropped, int& repaired);

}  // namespace facet::recon::internal
