// Insertion and rebuilding: the added faces A given new IDs, and the new world built from the kept
// (merged) world faces and A, falling back to the unmerged world and to exact vertex sharing where
// a world face would otherwise be lost.
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <set>

#include "facet/core/error.hpp"
#include "update/internal.hpp"

namespace facet::update::detail {
namespace {

// The snap tolerance of exact vertex sharing only (metres).
constexpr double kExactSnap_m = 1e-9;

// Snapping welds added faces to the world, but on a real reconstruction it can also fold thin parts
// of the added faces themselves (their own vertices are already shared exactly). When it dropped
// added faces, exact sharing is tried too and kept if it loses fewer of them (and no world face).
void preferExactSharing(const std::vector<brep::FaceInput>& faces, brep::BuildParams build,
                        const std::set<FaceId>& inserted, Rebuilt& rebuilt) {
  std::vector<std::pair<FaceId, std::string>> exact_dropped;
  build.snap_tol_m = kExactSnap_m;
  brep::BRep exact = brep::BRep::buildDroppingConflicts(faces, build, exact_dropped);
  const bool keeps_world = std::all_of(exact_dropped.begin(), exact_dropped.end(),
                                       [&](const auto& d) { return inserted.contains(d.first); });
  if (keeps_world && exact_dropped.size() < rebuilt.dropped.size()) {
    rebuilt.world = std::move(exact);
    rebuilt.dropped = std::move(exact_dropped);
  }
}

}  // namespace

// A as faces to build, with new IDs.
std::vector<brep::FaceInput> addedFaces(const brep::BRep& current, const change::ChangeSet& changes, FaceId& next_id) {
  std::vector<brep::FaceInput> added;
  for (FaceId g : changes.added) {
    const brep::Face& face = current.face(g);
    brep::FaceInput in;
    in.id = next_id++;
    in.plane = face.plane;
    in.support = face.support;
    in.working_surface = face.working_surface;
    in.outer = current.loopPoints(face.outer);
    for (Index h : face.holes) in.holes.push_back(current.loopPoints(h));
    added.push_back(std::move(in));
  }
  return added;
}

// Builds the new world: kept world faces first (merged ones in place), then split-off pieces, then
// the added faces; on a conflict the later face is left out. If a merge made a *world* face
// conflict, the merges are undone for this view (the unmerged world was valid) so that only added
// faces can be left out. Throws when a world face cannot be kept at all.
Rebuilt rebuild(const brep::BRep& world, const std::vector<brep::FaceInput>& added, double snap_tol_m, Merges& merges,
                DeletionPlan& plan) {
  const std::vector<brep::FaceInput> original = world.faceInputs();
  auto assemble = [&](bool merged) {
    std::vector<brep::FaceInput> faces;
    for (std::size_t i = 0; i < original.size(); ++i) {
      if (merges.keep[i] && !plan.faces.contains(world.faces()[i].id))
        faces.push_back(merged ? merges.inputs[i] : original[i]);
    }
    if (merged) faces.insert(faces.end(), merges.split.begin(), merges.split.end());
    faces.insert(faces.end(), added.begin(), added.end());
    return faces;
  };
  std::set<FaceId> inserted;
  for (const brep::FaceInput& in : added) inserted.insert(*in.id);
  // Attempts, until no world face is lost: merged at the snap tolerance; unmerged at the snap
  // tolerance; unmerged with exact vertex sharing only (welding is not idempotent: a T-junction
  // vertex added last time can weld with a neighbour this time; the unmerged world's vertices are
  // already shared exactly, so this attempt keeps every world face).
  struct Attempt {
    bool merged;
    double snap_m;
  };
  const std::array<Attempt, 3> attempts{Attempt{true, snap_tol_m}, Attempt{false, snap_tol_m},
                                        Attempt{false, kExactSnap_m}};
  brep::BuildParams build = world.params();
  Rebuilt rebuilt;
  for (std::size_t a = 0; a < attempts.size(); ++a) {
    rebuilt.dropped.clear();
    build.snap_tol_m = attempts[a].snap_m;
    rebuilt.world = brep::BRep::buildDroppingConflicts(assemble(attempts[a].merged), build, rebuilt.dropped);
    const auto lost = std::find_if(rebuilt.dropped.begin(), rebuilt.dropped.end(),
                                   [&](const auto& d) { return !inserted.contains(d.first); });
    if (lost == rebuilt.dropped.end()) break;
    if (a + 1 == attempts.size()) {
      throw Error(fmt::format("update: world face {} cannot be kept: {}", lost->first, lost->second));
    }
    undoMerges(merges, plan);
  }
  if (!rebuilt.dropped.empty() && build.snap_tol_m > kExactSnap_m) {
    preferExactSharing(assemble(!merges.merged.empty()), build, inserted, rebuilt);
  }
  return rebuilt;
}

}  // namespace facet::update::detail
