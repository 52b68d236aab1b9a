#pragma once
/// @file
/// Change detection (paper 3.3–3.4): given the world model W, the current view's B-Rep C (both in
/// the world frame) and their projections from the current camera pose, decide for every face
/// whether it was added (A), validated (V), removed (R) or is only occluded (O).
///
/// The sets, with the pixel evidence made explicit. Per world face f, over its `measurable` pixels
/// (f is the front world face, measurable under L, and all four neighbours show f too, so a pixel of
/// pose or reconstruction error at a face's border is not read as evidence), the view shows a surface
/// at f's depth (`same`: f is still there), behind it (`behind`: we look through f), in front of it
/// (`front`: something new hides f) or nothing (`missing`), as φ(C) shows it. Where the caller gives
/// the view's measured depth (the tracker does when it has the cloud), a pixel measured at f's depth is
/// `same` whatever C shows there: the measurement does not depend on how the reconstruction cut the
/// surfaces into faces, nor on what it left out. It is evidence of presence only: `behind` and `front`
/// come from C's reconstructed surfaces alone. Depths agree within
/// δ(z) = `depth_tol_m` + `depth_tol_per_m2` · z² (stereo noise grows with z²); a surface counts as
/// behind f only beyond `through_margin` · δ(z), and the band between is `near_behind`, no evidence
/// either way: a curved object's facet, or a face of a world built at poses a few millimetres off,
/// has measurements just behind its plane where it is still there, and a face that is gone shows what
/// lay behind it, further away.
///
///   through(f)  = behind ≥ `seen_pixels_min` ∧ behind ≥ `seen_through_min` · measurable
///   present(f)  = same   ≥ `seen_pixels_min` ∧ same   ≥ `present_fraction_min` · measurable
///   P(f)        = { g ∈ F_C | η(f, g) } ∪ { g ∈ F_C | g and f share ≥ `seen_pixels_min` pixels at
///                   the same depth (projective association) ∧ their normals agree within η's angle }
///   R = { f ∈ F_W | through(f) }                         removed: positive evidence that f is gone
///   V = { f ∈ F_W | ¬through(f) ∧ (P(f) ≠ ∅ ∨ present(f)) }   validated (by η, by association, by depth)
///   O = F_W \ (R ∪ V)                                    occluded: no decision, f stays
///   A = { g ∈ F_C | g ∉ P(f) for every f ∈ V ∧ ¬explained(g) }
///   explained(g) = g's pixels at the depth of a world face of (V \ S) ∪ O number ≥ `seen_pixels_min`
///                  and ≥ `explained_fraction_min` of g's pixels: a surface W already has (cut into
///                  other patches) is not added again as a duplicate.
///   S = { f ∈ V | P(f) = ∅ ∧ fits_worse(f) ∧ f's pixels at the depth of faces of A ≥
///         `supersede_cover_min` · measurable }                  superseded: replaced by A's faces
///   fits_worse(f) = over f's measurable pixels where the view measured a surface at f's depth and C's
///                  surface agrees with the measurement (≥ `seen_pixels_min` of them), the measurement's
///                  mean distance from f exceeds `supersede_fit_ratio` times its mean distance from C,
///                  plus `supersede_fit_margin_m`, and the measurement lies on both sides of f (its mean
///                  signed distance from f is at most half its mean distance: f crosses the surface;
///                  a face displaced to one side of it, as a pose error displaces a world, does not).
///
/// Where this departs from the paper (section 3.4), and why:
/// - The paper removes f when no g passes η and ϕ(f) holds. On real depth images the same noisy,
///   grazing surface is cut into different patches from frame to frame, η finds no partner for a
///   surface measured exactly where it was, and the paper's rule deletes it: the worst error this
///   component can make. Here removal needs positive evidence that f is gone (seen through), and
///   measurements at f's depth validate f even without an η partner.
/// - η alone cannot tell an old face from a new one of the same shape nearby (the paper's one
///   residual error): a face seen through on `seen_through_min` of its pixels is removed whatever η
///   found; its partners are then not explained by it and count as added.
/// - ϕ(f) (`visible`: same + behind ≥ `seen_pixels_min` and ≥ `seen_fraction_min` of measurable) is
///   still reported; R ⊆ ϕ holds by construction. Holes in the view never delete a face.
/// - The paper compares φ(W) with φ(C) only. Given the view's measured depth, a surface measured at a
///   world face's depth is evidence that the face is there even where the reconstruction left it out
///   of C (grazing walls, small clusters) or cut it differently. The measurement is not used as
///   evidence of absence: with pose error (simulated robot, independent sensor), stray measurements
///   past a world face's slightly misplaced border read as "behind" and deleted faces of objects
///   still there (a variant tried and not kept), so R is decided on C as before and can only shrink
///   with the measurement. The current faces' evidence and the association stay on φ(C).
/// - Superseded faces (S, beyond the paper): a world face that the view measures where it is, but
///   that no current face matches (no η partner, no association), stays in V by depth. When it is a
///   poor plane through a curved or faceted surface (one plane across two facets of a prism, say), the
///   view's faces of that surface, which fit the measurement much better, were explained by it and
///   never added: the world kept the poor face for good. Such a face is replaced: C's faces there
///   count as added (the surface stays in the model) and updateWorld deletes the old face
///   (DeletionRule::kSuperseded). Only with the view's measured depth (which decides the fit), and
///   never the working surface. It deletes no surface: S is decided only where A's faces cover f.
/// - Correspondence is many-to-many: a world face may be explained by several current patches and a
///   current face by several world faces; updateWorld merges each connected group into one face.

#include <facet/brep/brep.hpp>
#include <facet/scene/correspondence.hpp>
#include <facet/scene/projection.hpp>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <memory>
#include <numbers>
#include <span>
#include <string>
#include <vector>

namespace facet::core {
class Worker;
}

namespace facet::change {

namespace detail {
/// A detector's second thread for its pixel pass, made on first use (none on a single-core
/// machine); a copy of a detector makes its own.
class LazyWorker {
 public:
  LazyWorker();
  ~LazyWorker();
  LazyWorker(const LazyWorker&);
  LazyWorker& operator=(const LazyWorker&);
  core::Worker* get();

 private:
  std::unique_ptr<core::Worker> worker_;
  bool tried_ = false;
};
}  // namespace detail

struct VisibilityParams {
  double depth_tol_m = 0.005;           ///< δ0 of the depth agreement
  double depth_tol_per_m2 = 0.005;      ///< k of δ0 + k·z²
  int seen_pixels_min = 30;             ///< fewest pixels that count as evidence of anything
  double seen_fraction_min = 0.3;       ///< ϕ: share of measurable pixels where the view reached f's depth
  double seen_through_min = 0.5;        ///< R: share of measurable pixels seen through
  double present_fraction_min = 0.3;    ///< V by depth: share of measurable pixels measured at f's depth
  double explained_fraction_min = 0.5;  ///< not A: share of g's pixels at the depth of a kept world face
  /// A pixel is `behind` (seen through) only when the view's surface lies more than through_margin · δ(z)
  /// behind f; between δ(z) and that it is `near_behind`, evidence of nothing.
  double through_margin = 1.5;
  /// S: the measurement's mean distance from a partnerless world face over that from C's surface,
  /// beyond which (and beyond `supersede_fit_margin_m` more) C's faces describe the surface better.
  double supersede_fit_ratio = 2.0;
  double supersede_fit_margin_m = 0.0005;
  /// S: share of f's measurable pixels that the added faces must cover at f's depth.
  double supersede_cover_min = 0.6;
  /// Beyond the paper: δ(z) widened by this many 1σ of the view's pose uncertainty in depth,
  /// σ_t + σ_θ · z (ChangeDetector::setPoseUncertainty; the tracker gives its registration's 1σ, or
  /// the registration prior where it corrected nothing), and S's margin by the same at 1 m. A view
  /// whose pose is known to a centimetre cannot see through a face by a centimetre. 0: δ(z) as the
  /// paper (the simulation's default; a robot whose reported pose is off by centimetres, as the real
  /// APC shelf sequence's, needs 2: calib/tracker_sr300.json).
  double pose_sigma_k = 0.0;
};

struct ChangeParams {
  scene::CorrespondenceParams eta;
  VisibilityParams phi;
};

/// Pixel evidence for one world face f (counts over the pixels where f is the front world face).
/// Fewest measurable pixels a view must show of a face before its "nothing measured" counts (four of
/// the N10's dropout blobs: a small face lost in one is not taken for gone).
inline constexpr std::uint32_t kNothingMeasuredPixelsMin = 200;
/// Share of those pixels that must show nothing (no surface in C, nothing measured at the face's depth).
inline constexpr double kNothingMeasuredShare = 0.9;

struct WorldEvidence {
  brep::FaceId id = brep::kNoFace;
  std::uint32_t pixels = 0;      ///< front world face, measurable or not
  std::uint32_t measurable = 0;  ///< ... interior (4 neighbours show f) and measurable under L
  std::uint32_t same = 0;        ///< ... and C shows a surface at f's depth
  std::uint32_t behind = 0;  ///< ... and C shows a surface behind f by more than through_margin · δ (seen through)
  std::uint32_t near_behind = 0;  ///< ... and C's surface lies behind f by δ to through_margin · δ: neither
  std::uint32_t front = 0;        ///< ... and C shows a surface in front of f (occluded by something new)
  std::uint32_t missing = 0;      ///< ... and C shows nothing
  /// ... and the view measured a surface at f's depth where C's surface agrees with the measurement
  /// too: the pixels, and the sums of the measurement's distances from f and from C there (metres).
  std::uint32_t fit_pixels = 0;
  double fit_world_m = 0.0;
  double fit_world_signed_m = 0.0;  ///< ... the measurement's signed distances from f (camera z)
  double fit_current_m = 0.0;
  bool visible = false;     ///< ϕ(f, C, T, L)
  bool through = false;     ///< through(f): seen through on enough pixels (f ∈ R)
  bool present = false;     ///< present(f): measured at its depth on enough pixels
  bool superseded = false;  ///< f ∈ S (then also in V): replaced by faces of A
  /// The view looked at f and measured nothing there: at least kNothingMeasuredPixelsMin measurable
  /// pixels, and on kNothingMeasuredShare of them no surface in C and nothing at f's depth. What the
  /// update's companion rule (D_C) reads; weak evidence alone (a dark or grazing surface returns nothing).
  bool nothing_measured = false;
  std::vector<brep::FaceId> partners;  ///< P(f): faces g of C with η(f, g) or associated by pixels
};

/// Pixel evidence for one current face g (over the pixels where g is C's front face).
struct CurrentEvidence {
  brep::FaceId id = brep::kNoFace;
  std::uint32_t pixels = 0;
  std::uint32_t same = 0;       ///< W shows a surface at g's depth
  std::uint32_t before = 0;     ///< W's surface lies behind g: g is in front of the world (new)
  std::uint32_t beyond = 0;     ///< W's surface lies in front of g: we see through W there
  std::uint32_t missing = 0;    ///< W shows nothing
  std::uint32_t same_kept = 0;  ///< of `same`, pixels whose world face is kept (V or O)
};

struct ChangeSet {
  std::vector<brep::FaceId> added;       ///< A ⊆ F_C
  std::vector<brep::FaceId> validated;   ///< V ⊆ F_W
  std::vector<brep::FaceId> removed;     ///< R ⊆ F_W
  std::vector<brep::FaceId> occluded;    ///< O ⊆ F_W
  std::vector<brep::FaceId> superseded;  ///< S ⊆ V: faces that A's faces replace (updateWorld deletes them)
  /// Faces of C that are neither in A nor a partner of V: W has their surface already (explained(g)).
  std::vector<brep::FaceId> explained;
  /// For each validated face with partners, the faces of C that explain it (P(f)); faces validated
  /// by depth alone have no entry.
  std::vector<std::pair<brep::FaceId, std::vector<brep::FaceId>>> partners;
  std::vector<WorldEvidence> world;      ///< indexed like W.faces()
  std::vector<CurrentEvidence> current;  ///< indexed like C.faces()
  ChangeParams params;

  /// {"added": [...], "validated": [...], "removed": [...], "occluded": [...], "superseded": [...], "explained": [...],
  ///  "partners": {...},
  ///  "evidence": {"world": {...}, "current": {...}}, "params": {...}}
  nlohmann::json toJson() const;
};

/// Classifies faces from W, C and their projections φ(W), φ(C) from the same pose (projectPair).
/// Keeps its scratch buffers between calls.
class ChangeDetector {
 public:
  explicit ChangeDetector(const ChangeParams& params = {});
  /// Throws facet::Error on projections of different sizes, projections that do not belong to the
  /// models (a face ID not in the model), or non-finite planes in W or C.
  ChangeSet classify(const brep::BRep& world, const brep::BRep& current, const scene::Projection& world_projection,
                     const scene::Projection& current_projection);
  /// The same into a ChangeSet the caller keeps from view to view: its buffers are reused, so once
  /// the views' sizes have been seen a call allocates nothing on the heap except inside η's polygon
  /// overlap (Clipper). On a throw, `out` is left cleared.
  void classify(const brep::BRep& world, const brep::BRep& current, const scene::Projection& world_projection,
                const scene::Projection& current_projection, ChangeSet& out);
  /// The same with the view's measured depth: camera z in metres per pixel of the projections' grid
  /// (row-major, width × height), NaN or +inf where the sensor measured nothing. A pixel of a world
  /// face measured at its depth counts as `same` whatever φ(C) shows (a surface the reconstruction
  /// left out of C, or cut into other patches, still counts as there); `behind` and `front` stay
  /// φ(C)'s, so the measurement can validate a face but never remove one. An empty span is the
  /// overload above; another size than the projections' throws facet::Error.
  void classify(const brep::BRep& world, const brep::BRep& current, const scene::Projection& world_projection,
                const scene::Projection& current_projection, std::span<const float> measured_depth_m, ChangeSet& out);
  const ChangeParams& params() const { return params_; }
  /// The 1σ of the next views' camera pose (translation, metres; rotation, radians), which widens
  /// δ(z) by phi.pose_sigma_k · (σ_t + σ_θ · z) along the ray, and on a world face's interior also
  /// by its depth slope times the image shift phi.pose_sigma_k · f · (σ_θ + σ_t / z) the pose error
  /// allows (`focal_px` f: a face seen at a grazing angle moves most in depth). Throws facet::Error on
  /// a negative or non-finite value.
  void setPoseUncertainty(double sigma_translation_m, double sigma_rotation_rad, double focal_px);

 private:
  // The steps of classify, in order.
  /// One pass over the pixels: the evidence of every face, and the same-depth pixels of face pairs.
  void countPixels(const brep::BRep& world, const brep::BRep& current, const scene::Projection& world_projection,
                   const scene::Projection& current_projection, std::span<const float> measured_depth_m,
                   ChangeSet& out);
  /// P(f) by η on geometry.
  void pairByGeometry(const brep::BRep& world, const brep::BRep& current, ChangeSet& out);
  /// P(f) by projective association.
  void pairByPixels(const brep::BRep& world, const brep::BRep& current, ChangeSet& out);
  /// R, V and O from the world evidence (sets visible, through, present).
  void decideWorldSets(ChangeSet& out);
  /// A and the explained faces of C, once V is known.
  void decideCurrentSets(ChangeSet& out) const;
  /// S (see above): candidates by their fit, which explain no face of C while A is decided
  /// (decideCurrentSets); kept where A's faces then cover them.
  void decideSuperseded(const brep::BRep& world, ChangeSet& out);

  /// Empties every list of `out`, keeping capacity (the partner lists go to spare_lists_).
  void clear(ChangeSet& out);
  void addPartner(std::uint32_t world_index, std::uint32_t current_index, const brep::BRep& current, ChangeSet& out);
  std::uint32_t seenPixelsMin() const;
  void buildCellIndex(const brep::BRep& world);
  template <typename F>
  void forEachCandidate(const brep::BRep& current, const brep::Face& g, F&& visit);

  ChangeParams params_;
  double cos_normal_;
  std::vector<std::uint32_t> world_table_;  // face ID -> index
  std::vector<std::uint32_t> current_table_;
  std::vector<bool> added_mark_;      // decideSuperseded: per face of C, in A
  std::vector<std::uint32_t> cover_;  // ... per world face, its pixels at the depth of A's faces
  std::vector<std::pair<std::int64_t, std::uint32_t>> cells_;  // (grid cell, world face), sorted
  std::vector<double> world_radius_;
  std::vector<std::uint64_t> stamp_;
  std::uint64_t stamp_value_ = 0;
  /// Projective association: (world index << 32 | current index, pixels at the same depth).
  std::vector<std::pair<std::uint64_t, std::uint32_t>> pairs_;
  std::vector<std::uint32_t> pair_slot_;                         // world index -> its last entry in pairs_
  std::vector<std::vector<std::uint32_t>> partners_of_current_;  // current index -> world indices (never shrinks)
  std::vector<std::vector<brep::FaceId>> spare_lists_;           // ChangeSet::partners' lists kept for the next view
  // The pixel pass on two threads: the second counts the lower half of the rows into these.
  std::vector<WorldEvidence> world_half_;
  std::vector<CurrentEvidence> current_half_;
  std::vector<std::pair<std::uint64_t, std::uint32_t>> pairs_half_;
  std::vector<std::uint32_t> pair_slot_half_;
  detail::LazyWorker worker_;
  double pose_sigma_t_m_ = 0.0, pose_sigma_rad_ = 0.0, pose_focal_px_ = 0.0;
};

/// Overlay for a person (src/change/overlay.cpp): validated green, added blue, removed red, occluded grey,
/// shaded by depth; every face outlined dark, and a legend with the set sizes in the top-left corner.
/// With `background_rgb` (the view's colour image, 3 bytes per pixel, the projections' size) the sets
/// are blended half over it and it shows unchanged where no surface is; a background of another size
/// throws facet::Error naming the file.
void writeOverlayPng(const ChangeSet& changes, const scene::Projection& world_projection,
                     const scene::Projection& current_projection, const std::filesystem::path& path,
                     const std::vector<std::uint8_t>* background_rgb = nullptr);

}  // namespace facet::change
