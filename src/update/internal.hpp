#pragma once
// Internal to src/update: what the steps of one update hand each other. The junction geometry
// (junction.cpp) serves the deletion rules (deletion.cpp), whose plan the merging (merge.cpp) and
// the rebuilding of the world (rebuild.cpp) extend; update.cpp runs them in order.
#include <Eigen/Core>

#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "facet/brep/brep.hpp"
#include "facet/change/change.hpp"
#include "facet/update/update.hpp"

namespace facet::update::detail {

using brep::FaceId;
using brep::Index;

// --- Junctions (junction.cpp) ------------------------------------------------------------------------

// Per pair of neighbouring faces (indices, smaller first), the edges they share.
using SharedEdges = std::map<std::pair<Index, Index>, std::vector<Eigen::Vector3d>>;

// Junctions of the world's faces, computed once per update and kept as the closure asks.
class Junctions {
 public:
  Junctions(const brep::BRep& world, double gap_m);

  // How f and g meet: along their shared edges if they have any, else across the gap; nullopt when
  // they do not meet within the gap.
  std::optional<Junction> between(Index f, Index g);

  // The faces that meet f within the gap (shared edges first), candidates only: between() decides.
  std::vector<Index> candidates(Index f) const;

 private:
  const brep::Face& face(Index i) const { return world_.faces()[static_cast<std::size_t>(i)]; }
  bool near(Index f, Index g) const;
  const brep::BRep& world_;
  double gap_m_;
  SharedEdges shared_;
  std::map<std::pair<Index, Index>, std::optional<Junction>> cache_;
};

// --- Deletion (deletion.cpp) -------------------------------------------------------------------------

struct DeletionPlan {
  std::map<FaceId, Deletion> faces;  // face -> first rule that deleted it
  std::set<std::uint32_t> dropped_hypotheses;

  void add(FaceId f, DeletionRule rule, std::optional<std::uint32_t> h = std::nullopt) {
    faces.emplace(f, Deletion{f, rule, h});
  }
};

// The faces the policy deletes; updates the aging history of R and V.
DeletionPlan planDeletions(const brep::BRep& world, const UpdateInputs& in, std::map<FaceId, FaceHistory>& history);

// --- Merging (merge.cpp) -----------------------------------------------------------------------------

// W's faces after the merges.
struct Merges {
  std::vector<brep::FaceInput> inputs;  // W's faces, a group's union in place of its first face
  std::vector<bool> keep;               // false: merged into the first face of its group
  std::vector<brep::FaceInput> split;   // further pieces of a union, faces of their own (new IDs)
  std::vector<FaceId> merged;           // the first faces of the groups
};

// V merged with its partners, group by group.
Merges mergeValidated(const brep::BRep& world, const brep::BRep& current, const change::ChangeSet& changes,
                      double snap_tol_m, FaceId& next_id, DeletionPlan& plan);

// The merges undone, for a view whose merged world would lose a world face.
void undoMerges(Merges& merges, DeletionPlan& plan);

// --- Insertion and rebuilding (rebuild.cpp) ----------------------------------------------------------

// A as faces to build, with new IDs.
std::vector<brep::FaceInput> addedFaces(const brep::BRep& current, const change::ChangeSet& changes, FaceId& next_id);

struct Rebuilt {
  brep::BRep world;
  std::vector<std::pair<FaceId, std::string>> dropped;  // added faces left out, and why
};

// Builds the new world: kept world faces first (merged ones in place), then split-off pieces, then
// the added faces; on a conflict the later face is left out. If a merge made a *world* face
// conflict, the merges are undone for this view (the unmerged world was valid) so that only added
// faces can be left out. Throws when a world face cannot be kept at all.
Rebuilt rebuild(const brep::BRep& world, const std::vector<brep::FaceInput>& added, double snap_tol_m, Merges& merges,
                DeletionPlan& plan);

}  // namespace facet::update::detail
