#pragma once
/// @file
/// Handling changes (paper 3.5): merge V and A into the world model, keep O, delete R by a policy.

#include <facet/brep/brep.hpp>
#include <facet/brep/database.hpp>
#include <facet/change/change.hpp>
#include <facet/scene/hypothesis.hpp>

#include <map>
#include <optional>
#include <string>
#include <vector>

namespace facet::update {

/// The deletion rules delete an object whole and never a present neighbour (paper 3.5: "if a single
/// face of an object is missing, the complete object should be removed"). Objects touch, stack and
/// rest on the table, so neighbouring faces (a shared edge, or boundaries within closure_gap_m) are
/// not always one solid. D_H1, the neighbour closure D_H̄j and the rings therefore step from a face
/// to a neighbour only
/// - not across a concave crease (Junction::kConcave), between faces with opposed normals
///   (kOpposed) or where one face only touches the other at a point (kPoint): none is an edge of one
///   solid. Where a solid rests or leans against another (an object touching a taller one, one
///   stacked on another) the faces meet so, as objects meet the table (the paper's reason to take
///   the working surface out of the graph). A removed object's own faces beyond one of its concave
///   creases are still reached around its convex rims;
/// - never into a face this view validated (it is demonstrably there), nor into a face that the
///   validated faces reach, by the same junctions, in no more hops than the deletion would: the
///   nearer evidence decides, and a tie keeps the face (a face kept wrongly is seen again and deleted
///   later; a face deleted wrongly is a false removal, the worst error);
/// - with hypotheses, never into a face of a hypothesis that lost no face to R (a present object).
/// D_H0, the faces of a hypothesis that lost one to R, are deleted whole as in the paper. Beyond the
/// paper, D_C (companions, UpdateParams::companion_reach_m) takes the loose pieces of a deleted thing
/// that no deletion reaches and no view can see through.
/// Limit: objects touching with coplanar faces (equal heights, flush walls) meet flat, like one
/// surface in two pieces; without a validated face or a hypothesis beyond, the closure crosses.
enum class DeletionPolicy {
  kPaper,        ///< by hypotheses (D_H0 + D_H1), else by neighbour closure (D_H̄j) up to the table
  kRemovedOnly,  ///< delete exactly R
  kRings,        ///< R plus its neighbours up to `rings` rings away (table excluded)
  kAging,        ///< R is not deleted at once: a face not validated for `aging_views` views (or
                 ///< `aging_seconds`) while it should have been visible is dropped
};

const char* toString(DeletionPolicy p);
DeletionPolicy deletionPolicyFromString(const std::string& name);  ///< "paper", "removed-only", "rings", "aging"

struct UpdateParams {
  DeletionPolicy policy = DeletionPolicy::kPaper;
  int rings = 1;
  int aging_views = 3;
  double aging_seconds = 0.0;  ///< 0: views only
  /// Neighbour closure (and rings) also step to faces whose boundary comes within this distance
  /// (metres), for faces the reconstruction left unconnected; 0: shared edges only, as the paper.
  /// Across a gap a crease needs the boundaries to run alongside for more than 5 mm + 2 · gap (else
  /// the faces touch at a point); no step crosses a concave crease (see DeletionPolicy).
  double closure_gap_m = 0.005;
  /// Companions (DeletionRule::kCompanion, policy paper only): a face inserted in the same update as a
  /// face that is deleted later, lying within this distance of it (metres, between their bounding
  /// boxes), and validated by no view since it was inserted, is that face's companion; it is deleted
  /// once a view has measured nothing of it (change::WorldEvidence::nothing_measured: looked at and
  /// measured nothing on nearly all its pixels), that view or an earlier one since it was inserted. A face that
  /// reaches down to the working surface (within kCompanionClearance_m) is never a companion. 0: off.
  double companion_reach_m = 0.08;
  /// Snap tolerance when inserting added faces and rebuilding adjacency, metres.
  double snap_tol_m = 2e-3;
  /// Check validate() after every update (throws, leaving the world as it was, on a violation).
  bool validate = true;
};

/// A face reaching down to within this height of the working surface stands on it: never a companion.
inline constexpr double kCompanionClearance_m = 0.02;

/// The rule by which a face left the world model (paper 3.5).
enum class DeletionRule {
  kRemoved,              ///< "R": in R (policies removed-only and rings)
  kHypothesis,           ///< "D_H0": a face of a hypothesis that lost a face to R
  kHypothesisNeighbour,  ///< "D_H1": a neighbour of such a face
  kNeighbourClosure,     ///< "D_Hbar": reached from the rest of R through neighbours (D_H̄j)
  kRing,                 ///< "ring": within `rings` rings of R
  kAging,                ///< "aging": in R for `aging_views` views (or `aging_seconds`)
  kCompanion,            ///< "D_C": a companion of a deleted face, looked at and measured nowhere
  kSuperseded,           ///< "superseded": in S, replaced by the view's faces that fit its surface better
  kMerged,               ///< "merged": merged into another face (its surface lives on there)
};
/// The names above, as reports and files print them.
const char* toString(DeletionRule rule);

/// Why a face left the world model.
struct Deletion {
  brep::FaceId face = brep::kNoFace;
  DeletionRule rule = DeletionRule::kRemoved;
  std::optional<std::uint32_t> hypothesis;  ///< the hypothesis, for D_H0 and D_H1
};

/// What an update did, apart from the new world (a ViewReport keeps this).
struct UpdateReport {
  std::vector<Deletion> deleted;
  std::vector<brep::FaceId> merged;    ///< world faces that absorbed a partner
  std::vector<brep::FaceId> inserted;  ///< IDs given to added faces
  std::vector<std::uint32_t> dropped_hypotheses;
  /// Added faces left out because they overlap a face of the world (a duplicate surface), and why.
  std::vector<std::pair<brep::FaceId, std::string>> not_inserted;
};

struct UpdateResult {
  brep::BRep world;
  UpdateReport report;
};

/// Per-face bookkeeping kept across views (aging).
struct FaceHistory {
  double last_validated_time_s = 0.0;
  std::uint32_t missed_views = 0;  ///< views in which the face was in R without being deleted
  /// The update that inserted the face (the world's next ID when it began); 0: not known (a face of
  /// the first world, or one made by merging).
  brep::FaceId inserted_with = 0;
  bool confirmed = false;     ///< validated by a view since it was inserted
  bool orphaned = false;      ///< a face inserted with it, within companion_reach_m, was deleted
  bool seen_nothing = false;  ///< a view since then looked at it and measured nothing there
};

/// How two neighbouring faces of the world meet, judged where they meet (their shared edges, or the
/// stretch where their boundaries come within the gap): the direction from the contact into each
/// face against the other's normal.
enum class Junction {
  kConvex,   ///< each face bends away behind the other: an outer crease of one solid
  kFlat,     ///< normals within 10° and planes within 3 mm: one surface in two pieces
  kConcave,  ///< each face rises in front of the other: a solid resting or leaning against another
  kPoint,    ///< the contact is shorter than 5 mm (+ 2 · gap): one face touches the other at a point
  kOpposed,  ///< normals opposed within 10°: walls of two solids facing each other (no edge of one)
  kOther,    ///< neither (parallel but offset, or a face running past the other)
};
const char* toString(Junction junction);  ///< "convex", "flat", "concave", "point", "opposed", "other"
/// The junction of faces f and g of `world`: along their shared edges if they have any, else where
/// their boundaries come within `gap_m`; nullopt when they do not meet. Throws facet::Error for an
/// unknown face ID.
std::optional<Junction> junctionBetween(const brep::BRep& world, brep::FaceId f, brep::FaceId g, double gap_m);

/// f(h): the world faces that the placed model's faces explain by η.
std::vector<brep::FaceId> facesOfHypothesis(const brep::BRep& world, const brep::BRep& model_in_world,
                                            const scene::CorrespondenceParams& eta);

/// What one update step reads besides the world model W.
struct UpdateInputs {
  const brep::BRep& current;                         ///< C, in the world frame
  const change::ChangeSet& changes;                  ///< classify(W, C, ...); its params.eta finds f(h)
  const std::vector<scene::Hypothesis>& hypotheses;  ///< objects the recogniser believes are there
  const brep::ObjectDatabase& database;              ///< the models the hypotheses name
  UpdateParams params;                               ///< the deletion policy and the snap tolerance
  double time_s = 0.0;                               ///< time of the view, for aging_seconds
};

/// One update step. Pure: returns the new world; `history` is updated in place only on success, so a
/// step that throws leaves W and the history as they were.
UpdateResult updateWorld(const brep::BRep& world, const UpdateInputs& inputs,
                         std::map<brep::FaceId, FaceHistory>& history);

}  // namespace facet::update
