#pragma once
// Internal to sim: the ground truth's bookkeeping (truth.cpp) that the scenario runner (run.cpp) and
// the comparison (evaluation.cpp) use: who owns which face, what a view's update did to the faces of
// each owner, and how the hypotheses score against the placements present.
#include <facet/sim/run.hpp>
#include <facet/tracker/tracker.hpp>

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "sim/run_internal.hpp"

namespace facet::sim::detail {

// A current face is an owner's when at least this share of its labelled pixels shows that owner's
// scene faces: a patch the reconstruction grew across two things is evidence for neither. (The other
// ground-truth tolerances are truth.cpp's.)
inline constexpr double kOwnerPixelShareMin = 0.7;

// World face → the vote of the surface it came from, kept across views (entries leave with their faces).
using Origins = std::map<brep::FaceId, PixelVote>;

// For the reports' sets: "a" (there now), "a#0 (gone)", "arm", "table".
std::string reportName(const FaceOwner& o, bool present);

// For false removals and notes: "o3 (mug#0)", with the model from the placements so far.
std::string placementName(const FaceOwner& o, const std::vector<PlacedObject>& history);

// The table is always there; an arm only in its own view; an object at the placement it had.
bool presentIn(const FaceOwner& o, const SceneState& state, std::uint32_t view);

// At the end of a run, against the static run's scene: the present objects and the table, no arm.
bool inFinalScene(const FaceOwner& o, const std::vector<PlacedObject>& present);

// The faces of `origins` that are one owner's (share ≥ kOwnerPixelShareMin).
std::map<brep::FaceId, FaceOwner> attributedOnly(const Origins& origins);

// World faces this update merged (into another, or absorbing partners) with a current face of another
// owner: the merged face keeps its own owner, so the bookkeeping says where it could not follow.
std::size_t crossOwnerMerges(const ViewReport& report, const Origins& origins,
                             const std::map<brep::FaceId, PixelVote>& votes);

// Carries the origins over one update: deleted faces leave, merged ones keep theirs, new faces take
// the vote of the added current face they were inserted from (or of the merged face they split off).
void carryOrigins(Origins& origins, const brep::BRep& world_before, const brep::BRep& world_after,
                  const brep::BRep& current, const ViewReport& report, const std::map<brep::FaceId, PixelVote>& votes);

// The view's deletions (merges aside) of faces whose owner is still there: false removals. A
// superseded face is not one when a face the view added is its owner's (the surface lives on there);
// otherwise it is. A face without an origin record cannot be judged; it is listed, not guessed (by η)
// or skipped.
void judgeDeletions(const update::UpdateReport& update, const brep::BRep& world_before, const Origins& origins,
                    const std::vector<brep::FaceId>& added, const std::map<brep::FaceId, PixelVote>& votes,
                    const SceneState& state, std::uint32_t view, const std::vector<PlacedObject>& history,
                    ViewResult& vr);

// Counts per owner (ownerKey) of the view's sets, by the bookkeeping.
std::map<std::string, OwnerTally> tallyOwners(const brep::BRep& world_before, const brep::BRep& world_after,
                                              const scene::Projection& world_projection,
                                              const change::ChangeSet& changes,
                                              const std::map<brep::FaceId, FaceOwner>& before,
                                              const std::map<brep::FaceId, FaceOwner>& after,
                                              const std::map<brep::FaceId, PixelVote>& votes);

// Scores `hypotheses` against the placements present (RecognitionScore); one line per hypothesis.
RecognitionScore scoreRecognition(const std::vector<scene::Hypothesis>& hypotheses,
                                  const std::vector<PlacedObject>& present, const brep::BRep& world,
                                  const scene::CorrespondenceParams& eta, ModelFrames& frames,
                                  std::vector<std::string>& lines);

}  // namespace facet::sim::detail
