#pragma once
/// @file
/// Change detection (paper 3.3–3.4): given the world model W, the current view's B-Rep C (both in
/// the world frame) and their projections from the current camera pose, decide for every face
/// whether it was added (A), validated (V), removed (R) or is only occluded (O).
///
/// Rules, as implemented:
/// - η(f, g): normals within `normal_angle_max_rad`, each face's centroid within
///   `plane_distance_max_m` of the other's plane, and the polygons, put into f's plane, overlapping
///   by at least `overlap_min` of the *smaller* face's area, so a face may be explained by several
///   smaller patches (a partial view split in two) and a patch by a larger face.
/// - ϕ(f): f is the front world face and measurable under L on `measurable` interior pixels (all
///   four neighbours show f too, so a pixel of pose or reconstruction error at a face's border is
///   not read as evidence); of those, C shows a
///   surface at f's depth (`same`), behind it (`behind`: we look through f), in front of it (`front`:
///   something new hides f) or nothing (`missing`). ϕ = 1 when `same + behind` ≥ `seen_pixels_min`
///   and ≥ `seen_fraction_min` of the measurable pixels: f is declared visible only on positive
///   evidence that the line of sight reached its depth, so holes in the view never delete a face.
///   A face half seen through and half hidden is therefore visible (and, unmatched, removed): we
///   looked through half of it, and faces are deleted whole.
/// - Beyond the paper (its one residual error: an old face kept because a new object's face had
///   the same normal and area): a world face whose measurable pixels are seen through on at least
///   `seen_through_reject` of them (and `seen_pixels_min` pixels) cannot be where W says, whatever
///   η found; its partners are dropped, it goes to R, and the partners count as added.
/// Depths agree within `depth_tol_m + depth_tol_per_m2 · z²` (stereo noise grows with z²).

#include <facet/brep/brep.hpp>
#include <facet/gpu/projection.hpp>

#include <filesystem>
#include <string>
#include <vector>

namespace facet::change {

struct CorrespondenceParams {
  double normal_angle_max_rad = 5.0 * 3.14159265358979323846 / 180.0;
  double plane_distance_max_m = 0.01;
  double overlap_min = 0.5;  ///< intersection area over the smaller face's area
};

struct VisibilityParams {
  double depth_tol_m = 0.005;       ///< δ0 of the depth agreement
  double depth_tol_per_m2 = 0.005;  ///< k of δ0 + k·z²
  int seen_pixels_min = 30;
  double seen_fraction_min = 0.3;
  double seen_through_reject = 0.25;
};

struct ChangeParams {
  CorrespondenceParams eta;
  VisibilityParams phi;
};

/// Reads parameters from JSON ({"eta": {...}, "phi": {...}}, any field optional, angles in degrees
/// as `normal_angle_max_deg`); throws facet::Error naming the file and field.
ChangeParams loadChangeParams(const std::filesystem::path& path);
std::string toJson(const ChangeParams& params);

/// Pixel evidence for one world face f (counts over the pixels where f is the front world face).
struct WorldEvidence {
  brep::FaceId id = brep::kNoFace;
  std::uint32_t pixels = 0;      ///< front world face, measurable or not
  std::uint32_t measurable = 0;  ///< ... interior (4 neighbours show f) and measurable under L
  std::uint32_t same = 0;        ///< ... and C shows a surface at f's depth
  std::uint32_t behind = 0;      ///< ... and C shows a surface behind f (seen through)
  std::uint32_t front = 0;       ///< ... and C shows a surface in front of f (occluded by something new)
  std::uint32_t missing = 0;     ///< ... and C shows nothing
  bool visible = false;          ///< ϕ(f, C, T, L)
  std::vector<brep::FaceId> partners;  ///< faces g of C with η(f, g), before the seen-through rule
};

/// Pixel evidence for one current face g (over the pixels where g is C's front face).
struct CurrentEvidence {
  brep::FaceId id = brep::kNoFace;
  std::uint32_t pixels = 0;
  std::uint32_t same = 0;    ///< W shows a surface at g's depth
  std::uint32_t before = 0;  ///< W's surface lies behind g: g is in front of the world (new)
  std::uint32_t beyond = 0;  ///< W's surface lies in front of g: we see through W there
  std::uint32_t missing = 0; ///< W shows nothing
};

struct ChangeSet {
  std::vector<brep::FaceId> added;      ///< A ⊆ F_C
  std::vector<brep::FaceId> validated;  ///< V ⊆ F_W
  std::vector<brep::FaceId> removed;    ///< R ⊆ F_W
  std::vector<brep::FaceId> occluded;   ///< O ⊆ F_W
  /// For each validated face, the faces of C that explain it.
  std::vector<std::pair<brep::FaceId, std::vector<brep::FaceId>>> partners;
  std::vector<WorldEvidence> world;      ///< indexed like W.faces()
  std::vector<CurrentEvidence> current;  ///< indexed like C.faces()
  ChangeParams params;

  /// {"added": [...], "validated": [...], "removed": [...], "occluded": [...], "partners": {...},
  ///  "evidence": {"world": {...}, "current": {...}}, "params": {...}}
  std::string toJson() const;
};

/// η(f, g) on geometry alone.
bool correspond(const brep::Face& f, const brep::BRep& world, const brep::Face& g, const brep::BRep& current,
                const CorrespondenceParams& params);

/// Classifies faces from W, C and their projections φ(W), φ(C) from the same pose (projectPair).
/// Keeps its scratch buffers between calls: after the first view a call allocates only its result.
class ChangeDetector {
 public:
  explicit ChangeDetector(const ChangeParams& params = {});
  /// Throws facet::Error on projections of different sizes, projections that do not belong to the
  /// models (a face ID not in the model), or non-finite planes in W or C.
  ChangeSet classify(const brep::BRep& world, const brep::BRep& current, const gpu::Projection& world_projection,
                     const gpu::Projection& current_projection);
  const ChangeParams& params() const { return params_; }

 private:
  void buildCellIndex(const brep::BRep& world);
  template <typename F>
  void forEachCandidate(const brep::BRep& current, const brep::Face& g, F&& visit);

  ChangeParams params_;
  double cos_normal_;
  std::vector<std::uint32_t> world_table_;    // face ID -> index
  std::vector<std::uint32_t> current_table_;
  std::vector<std::pair<std::int64_t, std::uint32_t>> cells_;  // (grid cell, world face), sorted
  std::vector<double> world_radius_;
  std::vector<std::uint64_t> stamp_;
  std::uint64_t stamp_value_ = 0;
};

/// Overlay for a person: validated green, added blue, removed red, occluded grey, over the depth.
void writeOverlayPng(const ChangeSet& changes, const gpu::Projection& world_projection,
                     const gpu::Projection& current_projection, const std::filesystem::path& path);

}  // namespace facet::change
