// The ground truth's bookkeeping, never η or the classifier's parameters: who owns each current face
// (pixel votes), where each world face came from across updates, which deletions were false, the
// owner tallies a view's expectations are checked against, and the recognition score.
#include "facet/sim/run.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <optional>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "facet/tracker/tracker.hpp"
#include "sim/run_internal.hpp"
#include "sim/truth.hpp"

namespace facet::sim {
namespace {

using detail::kOwnerPixelShareMin;
using detail::Origins;

// Ground-truth tolerances: the simulation's own, fixed, and stricter than the classifier's, so the
// truth the tests judge by does not move with the ChangeParams under test. The share of a face's
// pixels that makes it an owner's (kOwnerPixelShareMin) is in truth.hpp: the comparison uses it too.
//
// An expectation about a set holds for at least this share of the owner's faces the view decides on:
// one face of five in R is not an object found removed.
constexpr double kExpectedShareMin = 0.5;
// A world face is one the view decides on when at least this many of its pixels in φ(W) are
// measurable; below it (a sliver, a grazing wall) O is a fair answer. The classifier asks for
// 30 pixels of evidence by default; this is more than three times that.
constexpr std::size_t kInViewPixelsMin = 100;
// A new world face is the added current face it was inserted from when their normals agree within
// 2.6° and their centroids within 5 mm (updateWorld inserts C's loops as they are, up to snapping);
// otherwise a piece split off a merged face when in that face's plane within 2 mm.
constexpr double kSameNormalCosMin = 0.999;
constexpr double kInsertedCentroidMax_m = 0.005;
constexpr double kSplitPlaneDistanceMax_m = 0.002;
// Recognition scoring: a hypothesis within 5 mm and 3° of a placement of its model is right; a
// placement is recognisable once the world η-matches 30 % of its non-bottom area (the simulated
// recogniser asks for 25 %, the facet one for a coverage of 25 %: a little slack for either).
constexpr double kRightTranslationMax_m = 0.005;
constexpr double kRightRotationMax_rad = 3.0 * std::numbers::pi / 180.0;
constexpr double kRecognisableAreaMin = 0.3;

bool samePlacement(const FaceOwner& a, const FaceOwner& b) {
  return a.kind == b.kind && a.object == b.object && a.version == b.version;
}

// "table", "arm", or the object id: what an expectation names (every version of an object).
std::string ownerKey(const FaceOwner& o) {
  switch (o.kind) {
    case FaceOwner::Kind::kTable:
      return "table";
    case FaceOwner::Kind::kArm:
      return "arm";
    case FaceOwner::Kind::kObject:
      break;
  }
  return o.object;
}

// The added current face `f` (new in the world) was inserted from, if any.
const PixelVote* insertedFrom(const brep::Face& f, const brep::BRep& current, const change::ChangeSet& changes,
                              const std::map<brep::FaceId, PixelVote>& votes) {
  const PixelVote* best = nullptr;
  double best_m = kInsertedCentroidMax_m;
  for (brep::FaceId g : changes.added) {
    const brep::Face& c = current.face(g);
    const auto it = votes.find(g);
    if (it == votes.end() || f.plane.normal.dot(c.plane.normal) < kSameNormalCosMin) continue;
    const double d_m = (f.centroid - c.centroid).norm();
    if (d_m < best_m) best = &it->second, best_m = d_m;
  }
  return best;
}

// The merged world face `f` (new in the world) was split off, if any.
const PixelVote* splitFrom(const brep::Face& f, const brep::BRep& world_before, const update::UpdateReport& update,
                           const Origins& origins) {
  const PixelVote* best = nullptr;
  for (brep::FaceId m : update.merged) {
    const auto it = origins.find(m);
    if (it == origins.end() || world_before.findFace(m) == brep::kInvalid) continue;
    const brep::Face& w = world_before.face(m);
    if (f.plane.normal.dot(w.plane.normal) >= kSameNormalCosMin &&
        std::abs(w.plane.signedDistance(f.centroid)) < kSplitPlaneDistanceMax_m)
      best = &it->second;
  }
  return best;
}

}  // namespace

bool PixelVote::attributed() const { return share >= kOwnerPixelShareMin; }

std::map<brep::FaceId, PixelVote> voteOwners(const std::vector<brep::FaceId>& labels,
                                             const std::vector<brep::FaceId>& truth_faces,
                                             const std::map<brep::FaceId, FaceOwner>& owner_of) {
  std::map<brep::FaceId, PixelVote> out;
  if (labels.size() != truth_faces.size()) return out;
  std::map<brep::FaceId, std::map<brep::FaceId, std::size_t>> votes;  // current face → scene face → pixels
  for (std::size_t k = 0; k < labels.size(); ++k) {
    if (labels[k] != brep::kNoFace && truth_faces[k] != brep::kNoFace) ++votes[labels[k]][truth_faces[k]];
  }
  for (const auto& [g, by_scene_face] : votes) {
    // Sum the scene faces' votes per owner (an object's facets all vote for the object).
    std::map<std::tuple<int, std::string, std::uint32_t>, std::size_t> by_owner;
    std::size_t pixels = 0;
    for (const auto& [sf, count] : by_scene_face) {
      const auto it = owner_of.find(sf);
      if (it == owner_of.end()) continue;
      by_owner[{static_cast<int>(it->second.kind), it->second.object, it->second.version}] += count;
      pixels += count;
    }
    if (by_owner.empty()) continue;
    const auto best = std::max_element(by_owner.begin(), by_owner.end(),
                                       [](const auto& a, const auto& b) { return a.second < b.second; });
    PixelVote v;
    v.owner.kind = static_cast<FaceOwner::Kind>(std::get<0>(best->first));
    v.owner.object = std::get<1>(best->first);
    v.owner.version = std::get<2>(best->first);
    v.share = static_cast<double>(best->second) / static_cast<double>(pixels);
    v.pixels = pixels;
    out[g] = v;
  }
  return out;
}

std::string detail::reportName(const FaceOwner& o, bool present) {
  if (o.kind != FaceOwner::Kind::kObject || present) return ownerKey(o);
  return fmt::format("{}#{} (gone)", o.object, o.version);
}

std::string detail::placementName(const FaceOwner& o, const std::vector<PlacedObject>& history) {
  if (o.kind != FaceOwner::Kind::kObject) return ownerKey(o);
  std::string model = "?";
  for (const auto& h : history) {
    if (h.object == o.object && h.version == o.version) model = h.model;
  }
  return fmt::format("{} ({}#{})", o.object, model, o.version);
}

bool detail::presentIn(const FaceOwner& o, const SceneState& state, std::uint32_t view) {
  switch (o.kind) {
    case FaceOwner::Kind::kTable:
      return true;
    case FaceOwner::Kind::kArm:
      return state.arm.has_value() && o.version == view;
    case FaceOwner::Kind::kObject:
      break;
  }
  return std::any_of(state.objects.begin(), state.objects.end(),
                     [&](const SceneObject& x) { return x.id == o.object && x.version == o.version; });
}

bool detail::inFinalScene(const FaceOwner& o, const std::vector<PlacedObject>& present) {
  if (o.kind != FaceOwner::Kind::kObject) return o.kind == FaceOwner::Kind::kTable;
  return std::any_of(present.begin(), present.end(),
                     [&](const PlacedObject& p) { return p.object == o.object && p.version == o.version; });
}

std::map<brep::FaceId, FaceOwner> detail::attributedOnly(const Origins& origins) {
  std::map<brep::FaceId, FaceOwner> out;
  for (const auto& [id, v] : origins) {
    if (v.attributed()) out.emplace(id, v.owner);
  }
  return out;
}

std::size_t detail::crossOwnerMerges(const ViewReport& report, const Origins& origins,
                                     const std::map<brep::FaceId, PixelVote>& votes) {
  std::set<brep::FaceId> merged(report.update.merged.begin(), report.update.merged.end());
  for (const auto& d : report.update.deleted) {
    if (d.rule == update::DeletionRule::kMerged) merged.insert(d.face);
  }
  std::size_t n = 0;
  for (const auto& [f, partners] : report.changes.partners) {
    const auto it = origins.find(f);
    if (!merged.contains(f) || it == origins.end() || !it->second.attributed()) continue;
    const bool other = std::any_of(partners.begin(), partners.end(), [&](brep::FaceId g) {
      const auto v = votes.find(g);
      return v != votes.end() && v->second.attributed() && !samePlacement(v->second.owner, it->second.owner);
    });
    n += other ? 1 : 0;
  }
  return n;
}

void detail::carryOrigins(Origins& origins, const brep::BRep& world_before, const brep::BRep& world_after,
                          const brep::BRep& current, const ViewReport& report,
                          const std::map<brep::FaceId, PixelVote>& votes) {
  for (const auto& d : report.update.deleted) origins.erase(d.face);
  for (const auto& f : world_after.faces()) {
    if (world_before.findFace(f.id) != brep::kInvalid) continue;
    const PixelVote* from = insertedFrom(f, current, report.changes, votes);
    if (!from) from = splitFrom(f, world_before, report.update, origins);
    if (from) origins[f.id] = *from;
  }
  std::erase_if(origins, [&](const auto& entry) { return world_after.findFace(entry.first) == brep::kInvalid; });
}

void detail::judgeDeletions(const update::UpdateReport& update, const brep::BRep& world_before, const Origins& origins,
                            const std::vector<brep::FaceId>& added, const std::map<brep::FaceId, PixelVote>& votes,
                            const SceneState& state, std::uint32_t view, const std::vector<PlacedObject>& history,
                            ViewResult& vr) {
  const auto added_by = [&](const FaceOwner& owner) {
    return std::any_of(added.begin(), added.end(), [&](brep::FaceId g) {
      const auto it = votes.find(g);
      return it != votes.end() && it->second.attributed() && it->second.owner.kind == owner.kind &&
             it->second.owner.object == owner.object && it->second.owner.version == owner.version;
    });
  };
  for (const auto& d : update.deleted) {
    if (d.rule == update::DeletionRule::kMerged) continue;  // its surface lives on in the face it was merged into
    if (world_before.findFace(d.face) == brep::kInvalid) continue;
    const auto it = origins.find(d.face);
    if (it == origins.end()) {
      vr.unrecorded_deletions.push_back(d.face);
      continue;
    }
    const PixelVote& o = it->second;
    if (d.rule == update::DeletionRule::kSuperseded && added_by(o.owner)) continue;
    if (presentIn(o.owner, state, view))
      vr.false_removals.push_back({d.face, placementName(o.owner, history), update::toString(d.rule),
                                   world_before.face(d.face).area_m2, o.share});
  }
}

std::map<std::string, OwnerTally> detail::tallyOwners(const brep::BRep& world_before, const brep::BRep& world_after,
                                                      const scene::Projection& world_projection,
                                                      const change::ChangeSet& changes,
                                                      const std::map<brep::FaceId, FaceOwner>& before,
                                                      const std::map<brep::FaceId, FaceOwner>& after,
                                                      const std::map<brep::FaceId, PixelVote>& votes) {
  std::map<brep::FaceId, std::size_t> measurable;
  for (std::size_t k = 0; k < world_projection.face_id.size(); ++k) {
    if (world_projection.face_id[k] != brep::kNoFace && world_projection.measurable(k))
      ++measurable[world_projection.face_id[k]];
  }
  const std::set<brep::FaceId> R(changes.removed.begin(), changes.removed.end());
  const std::set<brep::FaceId> V(changes.validated.begin(), changes.validated.end());
  const std::set<brep::FaceId> A(changes.added.begin(), changes.added.end());
  const std::set<brep::FaceId> explained(changes.explained.begin(), changes.explained.end());
  std::map<std::string, OwnerTally> tally;
  for (const auto& f : world_before.faces()) {
    const auto it = before.find(f.id);
    if (it == before.end()) continue;
    OwnerTally& t = tally[ownerKey(it->second)];
    t.removed += R.contains(f.id) ? 1 : 0;
    if (measurable[f.id] < kInViewPixelsMin) continue;
    ++t.in_view;
    t.in_view_removed += R.contains(f.id) ? 1 : 0;
    t.in_view_validated += V.contains(f.id) ? 1 : 0;
    t.in_view_occluded += !R.contains(f.id) && !V.contains(f.id) ? 1 : 0;  // O = F_W \ (R ∪ V)
  }
  for (const auto& [g, vote] : votes) {
    if (!vote.attributed()) continue;
    OwnerTally& t = tally[ownerKey(vote.owner)];
    ++t.current;
    t.added += A.contains(g) ? 1 : 0;
    t.explained += explained.contains(g) ? 1 : 0;
  }
  for (const auto& f : world_after.faces()) {
    if (const auto it = after.find(f.id); it != after.end()) ++tally[ownerKey(it->second)].after;
  }
  return tally;
}

namespace {

bool enough(std::size_t n, std::size_t of) {
  return of > 0 && static_cast<double>(n) >= kExpectedShareMin * static_cast<double>(of);
}

// "'a': expected in R, but R holds 1 of its 4 faces in view (V 0, O 3; 50 % needed)"; empty when
// the share is met.
std::string worldShareFailure(const std::string& who, char set, std::size_t in_set, const OwnerTally& t) {
  if (enough(in_set, t.in_view)) return {};
  if (t.in_view == 0)
    return fmt::format("'{}': expected in {}, but no face of it is in view (>= {} measurable pixels in phi(W))", who,
                       set, kInViewPixelsMin);
  std::string others;
  for (const auto& [name, n] :
       {std::pair{'R', t.in_view_removed}, std::pair{'V', t.in_view_validated}, std::pair{'O', t.in_view_occluded}}) {
    if (name != set) others += fmt::format("{}{} {}", others.empty() ? "" : ", ", name, n);
  }
  return fmt::format("'{}': expected in {}, but {} holds {} of its {} faces in view ({}; {:.0f} % needed)", who, set,
                     set, in_set, t.in_view, others, 100 * kExpectedShareMin);
}

// The same for A, over the owner's current faces.
std::string addedShareFailure(const std::string& who, const OwnerTally& t) {
  if (enough(t.added, t.current)) return {};
  if (t.current == 0)
    return fmt::format("'{}': expected in A, but no current face is its (>= {:.0f} % of a face's pixels)", who,
                       100 * kOwnerPixelShareMin);
  return fmt::format(
      "'{}': expected in A, but A holds {} of its {} current faces (explained by W {}, partners of V {}; {:.0f} % "
      "needed)",
      who, t.added, t.current, t.explained, t.current - t.added - t.explained, 100 * kExpectedShareMin);
}

}  // namespace

std::vector<std::string> checkExpectation(const Expectation& e, const std::map<std::string, OwnerTally>& tally) {
  std::vector<std::string> failures;
  auto fail = [&](std::string s) {
    if (!s.empty()) failures.push_back(std::move(s));
  };
  auto of = [&](const std::string& who) {
    const auto it = tally.find(who);
    return it == tally.end() ? OwnerTally{} : it->second;
  };
  auto noneInR = [&](const std::string& who, const char* expected, const OwnerTally& t) {
    if (t.removed > 0) fail(fmt::format("'{}': expected {}, but {} of its faces are in R", who, expected, t.removed));
  };
  auto left = [&](const std::string& who, const char* expected, const OwnerTally& t) {
    if (t.after == 0) fail(fmt::format("'{}': {}, but no face of it is in the world after the update", who, expected));
  };
  for (const auto& o : e.removed) {
    const OwnerTally t = of(o);
    fail(worldShareFailure(o, 'R', t.in_view_removed, t));
    if (t.after > 0) fail(fmt::format("'{}': removed, but {} of its faces are left in the world", o, t.after));
  }
  for (const auto& o : e.occluded) {
    const OwnerTally t = of(o);
    fail(worldShareFailure(o, 'O', t.in_view_occluded, t));
    noneInR(o, "occluded", t);
    left(o, "occluded", t);
  }
  for (const auto& o : e.validated) {
    const OwnerTally t = of(o);
    fail(worldShareFailure(o, 'V', t.in_view_validated, t));
    noneInR(o, "validated", t);
    left(o, "validated", t);
  }
  for (const auto& o : e.added) {
    const OwnerTally t = of(o);
    fail(addedShareFailure(o, t));
    left(o, "added", t);
  }
  if (e.arm_added) {
    const OwnerTally t = of("arm");
    fail(addedShareFailure("arm", t));
    left("arm", "added", t);
  }
  if (e.arm_gone && of("arm").after > 0)
    fail(fmt::format("'arm': gone, but {} of its faces are left in the world", of("arm").after));
  return failures;
}

const detail::ModelFrame* detail::ModelFrames::find(const std::string& model) {
  if (const auto it = frames_.find(model); it != frames_.end()) return &it->second;
  const brep::ObjectModel* m = database_.find(model);
  if (!m) return nullptr;
  ModelFrame f;
  f.symmetries = recog::symmetryGroup(m->brep);
  for (const auto& v : m->brep.vertices()) f.reference += v.position;
  if (!m->brep.vertices().empty()) f.reference /= static_cast<double>(m->brep.vertices().size());
  return &frames_.emplace(model, std::move(f)).first->second;
}

RecognitionScore detail::scoreRecognition(const std::vector<scene::Hypothesis>& hypotheses,
                                          const std::vector<PlacedObject>& present, const brep::BRep& world,
                                          const scene::CorrespondenceParams& eta, ModelFrames& frames,
                                          std::vector<std::string>& lines) {
  constexpr double kDeg = 180.0 / std::numbers::pi;
  RecognitionScore score;
  score.hypotheses = hypotheses.size();
  score.present = present.size();
  std::vector<bool> recognisable(present.size()), claimed(present.size());
  for (std::size_t i = 0; i < present.size(); ++i) {
    const ObjectMatch m = matchObject(present[i], world, eta);
    recognisable[i] = m.total_area_m2 > 0 && m.matched_area_m2 >= kRecognisableAreaMin * m.total_area_m2;
    score.recognisable += recognisable[i] ? 1 : 0;
    score.recognisable_curved += recognisable[i] && frames.curved(present[i].model) ? 1 : 0;
    score.present_curved += frames.curved(present[i].model) ? 1 : 0;
  }
  for (const auto& h : hypotheses) {
    const ModelFrame* frame = frames.find(h.model);
    std::optional<std::size_t> best, nearest;
    recog::PoseError best_e, nearest_e;
    for (std::size_t i = 0; frame && i < present.size(); ++i) {
      if (present[i].model != h.model) continue;
      const recog::PoseError e =
          recog::poseError(h.T_world_model, present[i].T_world_object, frame->symmetries, frame->reference);
      if (!nearest || e.translation_m < nearest_e.translation_m) nearest = i, nearest_e = e;
      if (claimed[i] || e.translation_m > kRightTranslationMax_m || e.rotation_rad > kRightRotationMax_rad) continue;
      if (!best || e.translation_m < best_e.translation_m) best = i, best_e = e;
    }
    if (best) {
      claimed[*best] = true;
      ++score.right;
      score.translation_error_sum_m += best_e.translation_m;
      score.rotation_error_sum_rad += best_e.rotation_rad;
      lines.push_back(fmt::format("{} {}: right, {:.1f} mm {:.1f} deg ({}{})", h.id, h.model,
                                  1e3 * best_e.translation_m, kDeg * best_e.rotation_rad, present[*best].object,
                                  recognisable[*best] ? "" : ", not yet recognisable"));
    } else if (nearest) {
      lines.push_back(fmt::format("{} {}: wrong, nearest {} at {:.1f} mm {:.1f} deg{}", h.id, h.model,
                                  present[*nearest].object, 1e3 * nearest_e.translation_m,
                                  kDeg * nearest_e.rotation_rad, claimed[*nearest] ? " (found by another)" : ""));
    } else {
      lines.push_back(fmt::format("{} {}: wrong, no placement of that model is there", h.id, h.model));
    }
  }
  for (std::size_t i = 0; i < present.size(); ++i) {
    if (claimed[i]) ++(recognisable[i] ? score.found : score.found_early);
    score.found_curved += claimed[i] && recognisable[i] && frames.curved(present[i].model) ? 1 : 0;
    score.claimed_curved += claimed[i] && frames.curved(present[i].model) ? 1 : 0;
  }
  return score;
}

}  // namespace facet::sim
