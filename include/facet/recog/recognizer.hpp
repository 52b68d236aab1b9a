#pragma once
/// @file
/// Object recognition from the database B-Reps (the paper's reference [3]): hypotheses h = (model,
/// T_world_model) computed from a scene B-Rep (the world model, or a view's B-Rep in the world frame).
///
/// How it works, in five steps:
/// 1. **Index** (once, in the constructor): per model its symmetry group (the rotations that map the
///    solid onto itself), its faces in 2D (for containment), surface samples (for see-through), and
///    its pairs of neighbouring, non-parallel faces keyed by the angle between their normals and the
///    convexity of the edge, one pair per orbit of the symmetry group.
/// 2. **Candidates from faces**: every pair of neighbouring, non-parallel scene faces (the working
///    surface included, as the partner of a model's bottom face) looks up the model pairs with the
///    same angle and convexity, whose faces are large enough to hold the scene faces. A pair of
///    plane correspondences gives the rotation in closed form and the translation along both
///    normals; the third direction comes from the table (an upright model rests on it) or from the
///    extents of the scene faces along the edge line.
/// 3. **Refinement**: Gauss-Newton over every corresponding face: scene boundary points onto the
///    model planes, and model borders to `boundary_inset_m` outside the scene borders near them (a
///    point inside pulling less the deeper it lies, none beyond `border_reach_m`, and less near a sharp
///    model corner, which the reconstruction rounds). Where the view's measured depth is at hand, a
///    border point where the view lost the face pulls no model border: it measured the face just
///    inside the point and, just beyond it, a surface 1 cm or more in front of the face's plane (an
///    occluding object) or nothing of its grid (the image's edge). Two loose iterations
///    for every candidate order them; seeds that reach the same pose are merged, and one whose matched
///    area is well short of what verification needs is not refined on. Each chosen hypothesis (step 5)
///    is refined on until its steps settle, and keeps that pose where it verifies again with the same
///    faces explained.
/// 4. **Verification**: the placed model must explain the scene (coverage: the share of its
///    non-bottom area that scene faces cover, each grown back by the border its reconstruction lost,
///    `boundary_inset_m`; the scene faces it explains must lie inside its faces),
///    no scene surface may lie inside the placed solid (free-space violation), it may not sink into
///    the table, and where the current view is at hand its surface samples facing the camera (not
///    too obliquely) must not hide surfaces the camera measured behind them (see-through); a placed
///    model the view confirms (measured where it stands, two faces in the scene) needs only
///    `min_coverage_seen` instead of `min_coverage`. Up to three verified
///    hypotheses are kept per scene region (the runners-up), and candidates short only of coverage
///    are kept as blockers (they compete, and are never named).
/// 5. **Selection as a set**: of the verified hypotheses and blockers, the pairwise consistent subset
///    (no scene face explained twice, no two solids in the same space) of the largest total weight,
///    a hypothesis weighing the scene area it explains less the model area the scene contradicts and
///    less `hypothesis_cost_m2`. Solved exactly (branch and bound) within each group of conflicting
///    hypotheses of up to 20, by a greedy choice improved by swaps beyond.
///
/// **Curved models** (a tessellated can, mug or bowl) are indexed like the rest. A reconstructed
/// patch runs over several facets, so a scene face matched to one facet also explains its smooth
/// neighbours (meeting it at less than twice `normal_angle_max_rad`), and refinement pulls no border
/// across a smooth edge. A surface of revolution (revolutionAxis) is placed by its axis. A curved
/// body that is none (a mug: its handle) is turned about its axis once it verifies. The
/// reconstruction gives no face of a handle, so where the view's measured depth is at hand
/// (ViewEvidence::measured_depth) it decides: a turn whose handle the depth supports clearly less
/// than the best turn's is ruled out, and the mug's see-through is read in the depth, not in φ(C).
/// Where another turn left explains the scene about as well (the body hid the handle), the turn is
/// undecided and the placement is a blocker. The same holds for any two verified placements of one
/// model that explain the same faces. A kept mug keeps its turn from view to view.
///
/// Over time (`Recognizer::track`), hypotheses keep their IDs from view to view: a kept hypothesis
/// is refined from its last pose and verified again (its confirmations count up); one that no longer
/// verifies (its faces were removed, or the view sees through it) is dropped. An earlier view
/// accepted it, so a view that does not see it keeps it at `min_coverage_seen`. One well explained
/// (`compete_coverage`) claims its faces, and the search for new objects looks only at the faces
/// left; one below it competes in the set with the new candidates, which may use its faces.

#include <facet/brep/brep.hpp>
#include <facet/brep/database.hpp>
#include <facet/scene/correspondence.hpp>
#include <facet/scene/hypothesis.hpp>
#include <facet/scene/projection.hpp>
#include <facet/sensor/camera.hpp>

#include <nlohmann/json.hpp>

#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <numbers>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace facet::recog {

struct RecognizerParams {
  double normal_angle_max_rad = 6.0 * std::numbers::pi / 180.0;  ///< corresponding planes' normals
  double plane_distance_max_m = 0.008;  ///< scene boundary points from the placed model plane (RMS)
  double neighbour_gap_m = 0.02;        ///< scene faces whose boundaries come this close form a seed pair
  double min_pair_angle_rad = 20.0 * std::numbers::pi / 180.0;  ///< seed pairs: normals at least this far apart
  /// Explained share of the model's non-bottom area, the scene faces grown back by boundary_inset_m
  /// (0.25 before they were grown admitted a wrong model in bench_recog's clutter5).
  double min_coverage = 0.27;
  /// The coverage that suffices where the current view confirms the placed model: it measured at
  /// least kSeenSamples of its camera-facing surface samples where the model puts them (about 5 cm²),
  /// saw through it nowhere beyond max_see_through, and two of its faces (the table not counted) are
  /// in the scene. Free space measured around and behind the object rules out what a larger wrong
  /// model would need, so less of its surface must be in the scene. Without a view, or where the
  /// view does not see the object, min_coverage holds. Chosen from `facet eval` (see
  /// docs/decisions.md): 0.17 recognises occluded objects and those the consumer camera leaves
  /// little of; one face alone at this coverage is where wrong models came in.
  double min_coverage_seen = 0.17;
  /// Recognizer::follow: a kept hypothesis whose coverage is below this (0.1 more where it does not
  /// rest on the table) competes in the set with the view's new candidates, which may be seeded from
  /// its faces; one at or above it claims its faces before the search. A wrong model that fits part
  /// of an object (two steps on a U-block's side) is then replaced once the views have measured
  /// enough of the object for the right model to explain its faces better. Chosen from `facet eval
  /// --explore` (see docs/decisions.md): each hypothesis below it costs one search over its faces.
  double compete_coverage = 0.4;
  double max_rms_m = 0.003;         ///< RMS of scene border points from the placed model planes
  int min_faces = 2;                ///< model faces with scene support (the table counts for the
                                    ///< bottom); one more for a model not resting on the table
  double min_face_area_m2 = 4e-4;   ///< scene faces smaller than this do not seed candidates
  double max_outside = 0.2;         ///< share of an explained scene face that may lie outside its model face
  double boundary_inset_m = 0.003;  ///< how far reconstructed face borders lie inside the true ones
  double border_reach_m = 0.012;    ///< scene border points this close inside a model border pull it
                                    ///< (falling to nothing at this depth); also the length over which
                                    ///< a right-angled model corner is taken as rounded
  double inside_tol_m = 0.01;       ///< a scene point this deep inside the placed solid violates free space
  double max_violation = 0.05;      ///< violating scene area over the model's non-bottom area
  double table_tol_m = 0.01;        ///< an upright model whose bottom is this far off the table is rejected
  double see_through_tol_m = 0.02;  ///< measured this far behind the placed model: seen through it
  double max_see_through = 0.04;    ///< share of the placed model's pixels that may be seen through
  /// Surface samples seen more obliquely than this are not looked up for see-through: the
  /// reconstruction drops walls seen that obliquely, and φ(C) then shows what lies behind them.
  double see_through_incidence_max_rad = 70.0 * std::numbers::pi / 180.0;
  /// What a hypothesis must explain beyond its contradicted area to join the chosen set: two small
  /// wrong models that split one object's faces then weigh less than the one right model.
  double hypothesis_cost_m2 = 0.002;
  int max_candidates = 20000;  ///< candidate poses per call (the best seeds first)
  /// Views that must have seen a hypothesis (Recognition::views) before the tracker deletes by it: a
  /// hypothesis from one view can be a wrong model on an object's visible part.
  int confirm_views = 2;
  bool use_table = true;  ///< use the working surface as a prior (upright models rest on it)
};

/// How well a placed model is supported; every field reads in units a person knows.
struct Score {
  /// Explained share of the model's non-bottom area, 0..1, each scene face grown back by
  /// boundary_inset_m (the border its reconstruction lost).
  double coverage = 0.0;
  double explained_area_m2 = 0.0;  ///< scene area on the model's faces as measured (the set's weight)
  int explained_model_faces = 0;   ///< model faces with scene support
  double violation = 0.0;          ///< scene area inside the placed solid over the model's non-bottom area
  double see_through = -1.0;       ///< share of its rendered pixels seen through; -1 without a view
  /// Its camera-facing surface samples that the view measured where it puts them (0 without a view);
  /// from kSeenSamples on, the view confirms it (min_coverage_seen, and a view it counts in track).
  int seen_samples = 0;
  double rms_m = 0.0;     ///< RMS of scene points from their model planes after refinement
  bool on_table = false;  ///< upright and resting on the working surface
};

/// One recognised object.
struct Recognition {
  scene::Hypothesis hypothesis;  ///< id, model, T_world_model (what the update reads)
  Score score;
  std::vector<brep::FaceId> explained_faces;  ///< scene faces the placed model explains, sorted
  /// Views in which it was found or seen again (track): a view counts when it measured the placed
  /// model's surface where the hypothesis puts it (see-through support); confirmed from two on.
  int views = 1;
};

/// The current view, where it is at hand: its B-Rep's projection φ(C) from the view's pose, and the
/// (left) camera it was made with, of φ(C)'s size. The see-through check looks up the placed model's
/// surface samples in it.
struct ViewEvidence {
  const scene::Projection* current = nullptr;
  sensor::PinholeCamera camera;
  Eigen::Isometry3d T_world_cam = Eigen::Isometry3d::Identity();
  /// The view's measured depth (camera z per pixel of `camera`'s grid, row-major, NaN where nothing
  /// was measured), or empty. Where at hand, it decides a curved body's turn (a mug's handle) that the
  /// reconstruction left no face of: the turn whose surface the camera measured, and did not see
  /// through, wins. And it tells refinement where the view lost a scene face to an occluding object
  /// (step 3), with or without `current`: `current` null and the depth at hand is a view whose φ(C)
  /// was not rendered (see-through and confirmation then stay off).
  std::span<const float> measured_depth;
};

/// Surface samples a view must measure on a placed model to confirm it (about 5 cm² of surface).
inline constexpr int kSeenSamples = 8;

/// The rotations (with translations) that map a closed model onto itself, identity first.
std::vector<Eigen::Isometry3d> symmetryGroup(const brep::BRep& model);

struct PoseError {
  double translation_m = 0.0;  ///< distance of the model's reference point (its vertex centroid)
  double rotation_rad = 0.0;   ///< smallest rotation angle over the symmetry group
};
/// A rotation symmetry of this angle or finer (order 32 or more) is a tessellated circle: the model
/// is a surface of revolution (a can, a bowl), whose turn about its axis no view can tell. A
/// 28-sided prism is still a polyhedron.
inline constexpr double kRevolutionAngleMax_rad = 2.0 * std::numbers::pi / 32.0;
/// The axis (model frame) of a surface of revolution: that of a symmetry turning by
/// kRevolutionAngleMax_rad or less; none for any other model.
std::optional<Eigen::Vector3d> revolutionAxis(const std::vector<Eigen::Isometry3d>& symmetries);

/// Pose error modulo symmetry: min over S of the difference between `estimate` and truth·S; for a
/// surface of revolution (revolutionAxis), the angle between the placed axes instead.
PoseError poseError(const Eigen::Isometry3d& estimate, const Eigen::Isometry3d& truth,
                    const std::vector<Eigen::Isometry3d>& symmetries, const Eigen::Vector3d& reference);

/// Recognition output file (`facet recognize --out`): the hypotheses format of
/// scene::loadHypotheses with, per entry, "score" (coverage), "views", "explained_faces" and
/// "details" (every Score field).
nlohmann::json recognitionsToJson(const std::vector<Recognition>& recognitions);
std::vector<scene::Hypothesis> hypothesesOf(const std::vector<Recognition>& recognitions);

class Recognizer {
 public:
  /// Indexes `database`. Throws facet::Error: kInvalidArgument for an empty database or invalid
  /// params; kInvalidModel naming the model for one that fails validate() or is not closed (every
  /// edge shared by two faces).
  explicit Recognizer(const brep::ObjectDatabase& database, RecognizerParams params = {});
  ~Recognizer();
  Recognizer(Recognizer&&) noexcept;
  Recognizer& operator=(Recognizer&&) noexcept;

  /// Hypotheses for `scene` (world frame), best first; IDs 1, 2, ... in that order. `table` is the
  /// working surface (normal up); when empty, a scene face marked working_surface is used, if any.
  /// Throws facet::Error (kInvalidModel) for a scene that fails validate().
  std::vector<Recognition> recognize(const brep::BRep& scene, const std::optional<brep::Plane>& table = {},
                                     const ViewEvidence* view = nullptr) const;

  /// Like recognize, keeping hypotheses across calls: kept ones keep their IDs and count views.
  std::vector<Recognition> track(const brep::BRep& scene, const std::optional<brep::Plane>& table = {},
                                 const ViewEvidence* view = nullptr);
  /// The step behind track, without state: `previous` refined from their poses and verified on
  /// `scene` (kept ones keep their IDs, views + 1), then new ones with IDs from `next_id`, which it
  /// advances. The tracker calls this so that a failed view leaves its hypotheses as they were.
  std::vector<Recognition> follow(const std::vector<Recognition>& previous, std::uint32_t& next_id,
                                  const brep::BRep& scene, const std::optional<brep::Plane>& table = {},
                                  const ViewEvidence* view = nullptr) const;
  /// The hypotheses track() holds (after its last call).
  const std::vector<Recognition>& tracked() const { return tracked_; }
  void reset() { tracked_.clear(); }

  const brep::ObjectDatabase& database() const;
  const RecognizerParams& params() const { return params_; }
  /// The symmetry group of a model of the database (identity first); throws for an unknown name.
  const std::vector<Eigen::Isometry3d>& symmetries(const std::string& model) const;
  /// The model's reference point for poseError (vertex centroid, fixed by every symmetry).
  Eigen::Vector3d referencePoint(const std::string& model) const;

 private:
  struct Index;
  std::unique_ptr<Index> index_;
  RecognizerParams params_;
  std::vector<Recognition> tracked_;
  std::uint32_t next_id_ = 1;
};

}  // namespace facet::recog
