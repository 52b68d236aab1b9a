// The reconstruct() driver: the cloud checked, segmented (segment.cpp), turned into faces
// (faces.cpp), marked as working surface where it lies in the table, moved into the world frame,
// built robustly (build_robust.cpp), and the per-pixel labels and per-face statistics filled in.
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>

#include "facet/brep/geometry.hpp"
#include "facet/core/error.hpp"
#include "facet/core/fault.hpp"
#include "facet/recon/reconstruct.hpp"
#include "recon/internal.hpp"

namespace facet::recon {
namespace {

using internal::BuiltFaces;
using Vec3 = Eigen::Vector3d;

// Marks as working surface the faces in the table's plane (within its tolerances) whose segment's
// centroid lies inside the table's extent (or all of them when it has none).
void markWorkingSurfaces(BuiltFaces& built, const internal::Segmentation& seg, const TableConfig& table,
                         const std::optional<Eigen::Isometry3d>& T_world_cam) {
  // The table in the camera frame, and its extent in its own plane frame.
  const Eigen::Isometry3d T_cam_world = T_world_cam ? T_world_cam->inverse() : Eigen::Isometry3d::Identity();
  const Vec3 n_cam = (T_cam_world.linear() * table.plane_world.normal).normalized();
  const double d_cam = table.plane_world.offset_m + n_cam.dot(T_cam_world.translation());
  brep::Polygon2 extent;
  const Vec3 anchor = table.extent_world.empty() ? Vec3(d_cam * n_cam) : Vec3(T_cam_world * table.extent_world.front());
  const brep::PlaneFrame frame = brep::PlaneFrame::of({n_cam, d_cam}, anchor);
  for (const Vec3& x : table.extent_world) extent.outer.push_back(frame.toPlane(T_cam_world * x));
  for (auto& f : built.faces) {
    const double cosang = f.plane->normal.dot(n_cam);
    if (cosang < std::cos(table.normal_tol_rad) || std::abs(f.plane->offset_m - d_cam) > table.offset_tol_m) {
      continue;
    }
    const internal::Segment& s = seg.segments[static_cast<std::size_t>(built.segment[*f.id])];
    f.working_surface = extent.outer.size() < 3 || brep::contains(extent, frame.toPlane(s.plane.centroid));
  }
}

// Moves the faces' loops and planes: p' = T * p.
void transformFaces(std::vector<brep::FaceInput>& faces, const Eigen::Isometry3d& T) {
  for (auto& f : faces) {
    for (auto& p : f.outer) p = T * p;
    for (auto& hole : f.holes) {
      for (auto& p : hole) p = T * p;
    }
    if (f.plane) {
      const Vec3 n = T.linear() * f.plane->normal;
      f.plane = brep::Plane{n, f.plane->offset_m + n.dot(T.translation())};
    }
  }
}

// The face ID of each pixel (that of the first face of its segment), the share of the measured pixels
// on a face, and the statistics of each face of the built B-Rep.
void labelsAndStats(const OrganizedCloud& cloud, const internal::Segmentation& seg, const BuiltFaces& built,
                    ReconstructResult& res) {
  const std::vector<brep::FaceInput>& faces = built.faces;
  res.labels.assign(seg.labels.size(), brep::kNoFace);
  std::vector<brep::FaceId> seg_face(seg.segments.size(), brep::kNoFace);
  for (std::size_t k = 0; k < faces.size(); ++k) {
    auto& slot = seg_face[static_cast<std::size_t>(built.segment[k])];
    if (slot == brep::kNoFace) slot = *faces[k].id;
  }
  std::uint64_t measured = 0, on_face = 0, bridged = 0;
  for (std::size_t i = 0; i < seg.labels.size(); ++i) {
    if (seg.labels[i] >= 0) res.labels[i] = seg_face[static_cast<std::size_t>(seg.labels[i])];
    const bool has_depth = OrganizedCloud::valid(cloud.points[i]);
    measured += has_depth ? 1 : 0;
    if (res.labels[i] != brep::kNoFace) (has_depth ? on_face : bridged) += 1;
  }
  res.measured_px = measured;
  res.bridged_px = bridged;
  res.coverage = measured > 0 ? static_cast<double>(on_face) / static_cast<double>(measured) : 0.0;
  for (std::size_t f = 0; f < res.brep.faces().size(); ++f) {
    const brep::Face& face = res.brep.faces()[f];
    const auto k = static_cast<std::size_t>(
        std::find_if(faces.begin(), faces.end(), [&](const brep::FaceInput& in) { return *in.id == face.id; }) -
        faces.begin());
    const internal::Segment& s = seg.segments[static_cast<std::size_t>(built.segment[k])];
    FaceStats st;
    st.id = face.id;
    st.pixel_count = s.pixels;
    st.rms_m = s.plane.rms_m;
    st.mean_depth_m = s.plane.centroid.z();
    st.neighbours = res.brep.adjacency()[f].size();
    st.working_surface = face.working_surface;
    res.stats.push_back(st);
  }
}

}  // namespace

ReconstructResult reconstruct(const OrganizedCloud& cloud_cam, const ReconstructParams& params,
                              const std::optional<TableConfig>& table,
                              const std::optional<Eigen::Isometry3d>& T_world_cam) {
  using Clock = std::chrono::steady_clock;
  checkCloud(cloud_cam, params.limits);
  if (params.segmentation.min_segment_px < 1 || !(params.faces.snap_tol_m > 0)) {
    throw Error("reconstruct: min_segment_px must be ≥ 1 and snap_tol_m > 0");
  }
  const sensor::PinholeCamera K = cloud_cam.intrinsics ? *cloud_cam.intrinsics : estimateIntrinsics(cloud_cam);
  ReconstructResult res;
  res.width = cloud_cam.width;
  res.height = cloud_cam.height;
  const auto t0 = Clock::now();
  const internal::Segmentation seg = internal::segmentPlanes(cloud_cam, params.segmentation);
  const auto t1 = Clock::now();
  if (fault::trip(fault::Site::kReconstruction))
    throw Error("reconstruct: injected fault after segmentation", ErrorCode::kDiverged);
  res.dropped_small = seg.dropped_small;
  BuiltFaces built = internal::buildFaces(cloud_cam, seg, K, params.faces, res);
  for (std::size_t k = 0; k < built.faces.size(); ++k) built.faces[k].id = static_cast<brep::FaceId>(k);
  if (table) markWorkingSurfaces(built, seg, *table, T_world_cam);
  // Built in the frame it is returned in: a loop that is only just valid could fold if the finished
  // B-Rep were moved afterwards (seen once in a 10,000-view soak), so the builder checks it there.
  if (T_world_cam) transformFaces(built.faces, *T_world_cam);
  brep::BuildParams bp;
  bp.snap_tol_m = params.faces.snap_tol_m;
  res.brep = internal::buildRobust(built, bp, params.validate, res.dropped_invalid, res.repaired_faces);
  labelsAndStats(cloud_cam, seg, built, res);
  const auto t2 = Clock::now();
  res.segment_ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
  res.faces_ms = std::chrono::duration<double, std::milli>(t2 - t1).count();
  return res;
}

std::string describe(const ReconstructParams& p) {
  const SegmentationParams& s = p.segmentation;
  const FaceParams& f = p.faces;
  return fmt::format(
      "segmentation: cell_size_px={} cell_valid_fraction={} sigma(z)={}+{}*z^2 m cell_rms_max_sigma={} "
      "grow_angle_max_rad={} grow_dist_max_sigma={} min_region_cells={} merge_angle_max_rad={} "
      "merge_rms_max_sigma={} merge_angle_sigma_k={} merge_angle_cap_rad={} merge_gap_cells={} pixel_dist_max_sigma={} "
      "min_segment_px={} strip_max_px={} strip_border_fraction={} "
      "gap_fill_px={} gap_fill_dist_max_sigma={} bridge_gap_px={}\n"
      "faces: simplify_tol={}+{}*z m crease_angle_min_rad={} crease_gap={}+{}*z^2 m crease_fraction_min={} "
      "corner_dist_max_m={} min_area_m2={} min_hole_area_m2={} max_incidence_rad={} snap_tol_m={}\n"
      "limits: depth ({}, {}] m, validate={}\n",
      s.cell_size_px, s.cell_valid_fraction, s.sigma_min_m, s.sigma_k_per_m, s.cell_rms_max_sigma, s.grow_angle_max_rad,
      s.grow_dist_max_sigma, s.min_region_cells, s.merge_angle_max_rad, s.merge_rms_max_sigma, s.merge_angle_sigma_k,
      s.merge_angle_cap_rad, s.merge_gap_cells, s.pixel_dist_max_sigma, s.min_segment_px, s.strip_max_px,
      s.strip_border_fraction, s.gap_fill_px, s.gap_fill_dist_max_sigma, s.bridge_gap_px, f.simplify_tol_m,
      f.simplify_tol_per_m, f.crease_angle_min_rad, f.crease_gap_m, f.crease_gap_per_m2, f.crease_fraction_min,
      f.corner_dist_max_m, f.min_area_m2, f.min_hole_area_m2, f.max_incidence_rad, f.snap_tol_m, p.limits.depth_min_m,
      p.limits.depth_max_m, p.validate);
}

}  // namespace facet::recon
