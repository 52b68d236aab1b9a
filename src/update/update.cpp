// Handling changes (paper 3.5): merge V with its partners, insert A, keep O, delete R by a policy.
// This file owns the order of the steps (updateWorld) and the names of policies and rules; the
// steps live in junction.cpp, deletion.cpp, merge.cpp and rebuild.cpp (declared in internal.hpp).
#include "facet/update/update.hpp"

#include <fmt/format.h>

#include <map>
#include <vector>

#include "facet/core/error.hpp"
#include "facet/core/fault.hpp"
#include "update/internal.hpp"

namespace facet::update {

const char* toString(DeletionPolicy p) {
  switch (p) {
    case DeletionPolicy::kPaper:
      return "paper";
    case DeletionPolicy::kRemovedOnly:
      return "removed-only";
    case DeletionPolicy::kRings:
      return "rings";
    case DeletionPolicy::kAging:
      return "aging";
  }
  return "unknown";
}

DeletionPolicy deletionPolicyFromString(const std::string& name) {
  for (DeletionPolicy p :
       {DeletionPolicy::kPaper, DeletionPolicy::kRemovedOnly, DeletionPolicy::kRings, DeletionPolicy::kAging}) {
    if (name == toString(p)) return p;
  }
  throw Error(fmt::format("unknown deletion policy '{}' (paper, removed-only, rings, aging)", name));
}

const char* toString(DeletionRule rule) {
  switch (rule) {
    case DeletionRule::kRemoved:
      return "R";
    case DeletionRule::kHypothesis:
      return "D_H0";
    case DeletionRule::kHypothesisNeighbour:
      return "D_H1";
    case DeletionRule::kNeighbourClosure:
      return "D_Hbar";
    case DeletionRule::kRing:
      return "ring";
    case DeletionRule::kAging:
      return "aging";
    case DeletionRule::kCompanion:
      return "D_C";
    case DeletionRule::kSuperseded:
      return "superseded";
    case DeletionRule::kMerged:
      return "merged";
  }
  return "unknown";
}

namespace {

using brep::FaceId;

// Every face the changes name is in its model: W for V and R, C for A.
void checkChanges(const brep::BRep& world, const brep::BRep& current, const change::ChangeSet& changes) {
  for (FaceId f : changes.validated) {
    if (world.findFace(f) == brep::kInvalid)
      throw Error(fmt::format("update: validated face {} is not in the world model", f));
  }
  for (FaceId f : changes.removed) {
    if (world.findFace(f) == brep::kInvalid)
      throw Error(fmt::format("update: removed face {} is not in the world model", f));
  }
  for (FaceId g : changes.added) {
    if (current.findFace(g) == brep::kInvalid)
      throw Error(fmt::format("update: added face {} is not in the current view", g));
  }
}

}  // namespace

UpdateResult updateWorld(const brep::BRep& world, const UpdateInputs& in,
                         std::map<FaceId, FaceHistory>& history_inout) {
  checkChanges(world, in.current, in.changes);
  std::map<FaceId, FaceHistory> history = history_inout;  // committed at the end, on success only
  detail::DeletionPlan plan = detail::planDeletions(world, in, history);
  FaceId next_id = world.nextId();
  detail::Merges merges = detail::mergeValidated(world, in.current, in.changes, in.params.snap_tol_m, next_id, plan);
  const std::vector<brep::FaceInput> added = detail::addedFaces(in.current, in.changes, next_id);
  detail::Rebuilt rebuilt = detail::rebuild(world, added, in.params.snap_tol_m, merges, plan);
  if (in.params.validate) {
    const auto violations = rebuilt.world.validate();
    if (!violations.empty()) {
      throw Error(fmt::format("update: the merged world model is invalid: {}", violations.front().message));
    }
  }

  UpdateResult result{std::move(rebuilt.world), {}};
  UpdateReport& report = result.report;
  report.merged = std::move(merges.merged);
  for (const brep::FaceInput& a : added) report.inserted.push_back(*a.id);
  for (const auto& [id, why] : rebuilt.dropped) {
    report.not_inserted.emplace_back(id, why);
    std::erase(report.inserted, id);
  }
  for (FaceId id : report.inserted) history[id] = {.last_validated_time_s = in.time_s, .inserted_with = world.nextId()};
  for (auto& [f, d] : plan.faces) report.deleted.push_back(d);
  report.dropped_hypotheses.assign(plan.dropped_hypotheses.begin(), plan.dropped_hypotheses.end());
  // Only faces of the new world keep a history: deleted faces and faces merged into others leave, so
  // the history stays as large as the world however long the tracker runs.
  std::erase_if(history, [&](const auto& entry) { return result.world.findFace(entry.first) == brep::kInvalid; });
  if (fault::trip(fault::Site::kUpdate))
    throw Error("update: injected fault after the rules ran", ErrorCode::kInvalidModel);
  history_inout = std::move(history);
  return result;
}

}  // namespace facet::update
