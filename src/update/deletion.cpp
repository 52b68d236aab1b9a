// The deletion rules (paper 3.5 and beyond): D_H0 and D_H1 by hypotheses, the neighbour closure
// D_H̄j, rings, aging and the companions D_C, and the policy that picks among them. Each rule steps
// to a neighbour only through the junctions deletionCrosses() accepts (see DeletionPolicy).
#include <fmt/format.h>

#include <algorithm>
#include <deque>
#include <limits>
#include <optional>

#include "facet/core/error.hpp"
#include "update/internal.hpp"

namespace facet::update {

std::vector<brep::FaceId> facesOfHypothesis(const brep::BRep& world, const brep::BRep& model_in_world,
                                            const scene::CorrespondenceParams& eta) {
  std::vector<brep::FaceId> out;
  for (const auto& f : world.faces()) {
    if (f.working_surface) continue;
    for (const auto& m : model_in_world.faces()) {
      if (scene::correspond(f, world, m, model_in_world, eta)) {
        out.push_back(f.id);
        break;
      }
    }
  }
  return out;
}

}  // namespace facet::update

namespace facet::update::detail {
namespace {

// Hops from `seeds` to every face through junctions that `step` accepts, never entering a blocked
// face, at most `max_rings` hops (-1: no limit); -1 where not reached. `keep(g, hops)` refuses to
// enter g at that many hops.
template <typename Step, typename Keep>
std::vector<int> hops(const brep::BRep& world, const std::vector<Index>& seeds, const std::vector<bool>& blocked,
                      int max_rings, Junctions& junctions, Step step, Keep keep) {
  std::vector<int> ring(world.faces().size(), -1);
  std::deque<Index> queue;
  for (Index s : seeds) {
    if (ring[static_cast<std::size_t>(s)] < 0) {
      ring[static_cast<std::size_t>(s)] = 0;
      queue.push_back(s);
    }
  }
  while (!queue.empty()) {
    const Index f = queue.front();
    queue.pop_front();
    const int r = ring[static_cast<std::size_t>(f)];
    if (max_rings >= 0 && r >= max_rings) continue;
    for (Index g : junctions.candidates(f)) {
      const auto gi = static_cast<std::size_t>(g);
      if (blocked[gi] || ring[gi] >= 0 || keep(g, r + 1)) continue;
      const std::optional<Junction> j = junctions.between(f, g);
      if (!j || !step(*j)) continue;
      ring[gi] = r + 1;
      queue.push_back(g);
    }
  }
  return ring;
}

// A deletion never crosses a concave crease (there a solid rests or leans against another), faces
// with opposed normals (two walls facing each other) or a touch at a point (a face of one solid
// ending on another's edge): none is an edge of one solid. Other junctions are crossed as the
// paper's closure does. Blocking points too keeps a few arm and facet fragments of removed things in
// the evaluation (5 scenes × 3 seeds, N10: 2 more ghost faces) and saves touching neighbours.
bool deletionCrosses(Junction j) { return j != Junction::kConcave && j != Junction::kOpposed && j != Junction::kPoint; }

// Faces reachable from `seeds` by the deletion rule (closure and rings): through junctions that are
// not concave (shared edges, or gaps up to gap_m for faces the reconstruction left unconnected), never
// into a blocked face (the working surface, faces just validated), nor into a face the presence
// evidence reaches no later than the deletion would (`presence`: hops from the validated faces).
std::vector<Index> closure(const brep::BRep& world, const std::vector<Index>& seeds, const std::vector<bool>& blocked,
                           int max_rings, Junctions& junctions, const std::vector<int>& presence) {
  const std::vector<int> ring =
      hops(world, seeds, blocked, max_rings, junctions, deletionCrosses, [&](Index g, int at) {
        const int p = presence[static_cast<std::size_t>(g)];
        return p >= 0 && p <= at;
      });
  std::vector<Index> out;
  for (std::size_t f = 0; f < ring.size(); ++f) {
    if (ring[f] >= 0) out.push_back(static_cast<Index>(f));
  }
  return out;
}

// The faces a deletion never enters: the working surface and the faces just validated.
std::vector<bool> blockedFaces(const brep::BRep& world, const change::ChangeSet& changes) {
  std::vector<bool> blocked(world.faces().size(), false);
  for (std::size_t f = 0; f < world.faces().size(); ++f) blocked[f] = world.faces()[f].working_surface;
  for (FaceId v : changes.validated) blocked[static_cast<std::size_t>(world.findFace(v))] = true;
  return blocked;
}

// Presence evidence: hops from the faces this view validated (the table aside), through the same
// junctions a deletion crosses, never through the working surface or a face that is going (R, or a
// face of a hypothesis that lost one to R).
std::vector<int> presenceHops(const brep::BRep& world, const change::ChangeSet& changes,
                              const std::vector<Index>& removed, const std::vector<bool>& going, Junctions& junctions) {
  std::vector<bool> blocked = going;
  for (std::size_t f = 0; f < world.faces().size(); ++f) blocked[f] = blocked[f] || world.faces()[f].working_surface;
  for (Index r : removed) blocked[static_cast<std::size_t>(r)] = true;
  std::vector<Index> seeds;
  for (FaceId v : changes.validated) {
    const Index i = world.findFace(v);
    if (!blocked[static_cast<std::size_t>(i)]) seeds.push_back(i);
  }
  return hops(world, seeds, blocked, -1, junctions, deletionCrosses, [](Index, int) { return false; });
}

// R as indices into W, without the working surface: the table stays.
std::vector<Index> removedFaces(const brep::BRep& world, const change::ChangeSet& changes) {
  std::vector<Index> removed;
  for (FaceId r : changes.removed) {
    const Index i = world.findFace(r);
    if (!world.faces()[static_cast<std::size_t>(i)].working_surface) removed.push_back(i);
  }
  return removed;
}

FaceId idOf(const brep::BRep& world, Index i) { return world.faces()[static_cast<std::size_t>(i)].id; }

// Aging: a face in R is dropped once it was missed for aging_views views or aging_seconds.
void deleteByAging(const brep::BRep& world, const std::vector<Index>& removed, const UpdateInputs& in,
                   std::map<FaceId, FaceHistory>& history, DeletionPlan& plan) {
  for (Index r : removed) {
    const FaceId id = idOf(world, r);
    FaceHistory& h = history[id];
    ++h.missed_views;
    const bool old_views = h.missed_views >= static_cast<std::uint32_t>(std::max(1, in.params.aging_views));
    const bool old_time = in.params.aging_seconds > 0 && in.time_s - h.last_validated_time_s >= in.params.aging_seconds;
    if (old_views || old_time) plan.add(id, DeletionRule::kAging);
  }
}

// The hypotheses that lost a face to R (D_H0) and their faces f(h).
struct HitHypotheses {
  std::vector<std::pair<std::uint32_t, std::vector<FaceId>>> faces;  // hypothesis id, f(h)
  std::vector<bool> claimed;                                         // indexed like W: in f(h) of a hit hypothesis
  std::vector<bool> present;  // indexed like W: in f(h) of a hypothesis that lost no face (and not claimed)
};

HitHypotheses hitHypotheses(const brep::BRep& world, const std::vector<Index>& removed, const UpdateInputs& in) {
  HitHypotheses out{{}, std::vector<bool>(world.faces().size(), false), std::vector<bool>(world.faces().size(), false)};
  for (const scene::Hypothesis& h : in.hypotheses) {
    const brep::ObjectModel* model = in.database.find(h.model);
    if (model == nullptr)
      throw Error(fmt::format("hypothesis {}: model '{}' is not in the object database", h.id, h.model));
    auto faces = facesOfHypothesis(world, model->brep.transformed(h.T_world_model), in.changes.params.eta);
    const bool hit = std::any_of(removed.begin(), removed.end(), [&](Index r) {
      return std::find(faces.begin(), faces.end(), idOf(world, r)) != faces.end();
    });
    for (FaceId f : faces) (hit ? out.claimed : out.present)[static_cast<std::size_t>(world.findFace(f))] = true;
    if (hit) out.faces.emplace_back(h.id, std::move(faces));
  }
  for (std::size_t f = 0; f < out.present.size(); ++f) out.present[f] = out.present[f] && !out.claimed[f];
  return out;
}

// D_H0 and D_H1: a removed face of a hypothesis takes the hypothesis' faces and their neighbours,
// but not a neighbour that another hypothesis, one that lost no face, explains, nor one across a
// junction where another solid begins, nor one the presence evidence reaches in one hop.
void deleteByHypotheses(const brep::BRep& world, const HitHypotheses& hits, const std::vector<bool>& blocked,
                        const std::vector<int>& presence, Junctions& junctions, DeletionPlan& plan) {
  for (const auto& [h, faces] : hits.faces) {
    plan.dropped_hypotheses.insert(h);
    for (FaceId f : faces) plan.add(f, DeletionRule::kHypothesis, h);
  }
  for (const auto& [h, faces] : hits.faces) {
    for (FaceId f : faces) {
      const Index fi = world.findFace(f);
      for (Index g : world.adjacency()[static_cast<std::size_t>(fi)]) {
        const auto gi = static_cast<std::size_t>(g);
        if (blocked[gi] || hits.claimed[gi] || hits.present[gi]) continue;
        if (presence[gi] >= 0 && presence[gi] <= 1) continue;
        const std::optional<Junction> j = junctions.between(fi, g);
        if (j && deletionCrosses(*j)) plan.add(idOf(world, g), DeletionRule::kHypothesisNeighbour, h);
      }
    }
  }
}

// D_H̄j: the rest of R (not claimed by a hypothesis) deletes its neighbours transitively, the table
// taken out of the graph, and so are the faces a present hypothesis explains.
void deleteByNeighbourClosure(const brep::BRep& world, const std::vector<Index>& removed, const HitHypotheses& hits,
                              const std::vector<bool>& blocked, const std::vector<int>& presence, Junctions& junctions,
                              DeletionPlan& plan) {
  std::vector<Index> seeds;
  for (Index r : removed) {
    if (!hits.claimed[static_cast<std::size_t>(r)]) seeds.push_back(r);
  }
  std::vector<bool> closed = blocked;
  for (std::size_t f = 0; f < closed.size(); ++f) closed[f] = closed[f] || hits.present[f];
  for (Index f : closure(world, seeds, closed, -1, junctions, presence))
    plan.add(idOf(world, f), DeletionRule::kNeighbourClosure);
}

// A face reaching down to the working surface (within kCompanionClearance_m of its plane) stands on
// it; true too when the world has no working surface to tell.
bool standsOnTable(const brep::BRep& world, const brep::Face& f) {
  bool table = false;
  for (const brep::Face& t : world.faces()) {
    if (!t.working_surface) continue;
    table = true;
    double lowest = std::numeric_limits<double>::infinity();
    for (const auto& p : world.loopPoints(f.outer)) lowest = std::min(lowest, t.plane.signedDistance(p));
    if (lowest <= kCompanionClearance_m) return true;
  }
  return !table;
}

// A face's bounding box (its outer loop).
Eigen::AlignedBox3d boxOf(const brep::BRep& world, const brep::Face& f) {
  Eigen::AlignedBox3d box;
  for (const auto& p : world.loopPoints(f.outer)) box.extend(p);
  return box;
}

// The distance between two boxes (0 where they overlap).
double boxDistance(const Eigen::AlignedBox3d& a, const Eigen::AlignedBox3d& b) {
  return (a.min() - b.max()).cwiseMax(b.min() - a.max()).cwiseMax(0.0).norm();
}

// D_C, companions: a face a deletion leaves behind although it came into the world with the deleted
// face (the same update inserted both, within companion_reach_m) and no view has validated it since;
// a fragment of the same transient thing (an arm's face the reconstruction left unconnected, over
// the table's edge where no view can see through it). It goes once a view has looked at it and
// measured nothing there, this view or an earlier one since it was inserted: a real surface a view
// looks at is mostly measured and validated, and one validated once is never a companion. Nor is a
// face that meets a face staying in the world (it is part of what stays: without this the consumer
// camera's holes at grazing incidence deleted a u_block's top, inserted beside a removed bowl's
// faces), or one reaching down to the table (it stands there): "measured nothing" is weak evidence,
// a grazing or dark surface returns nothing. Faces of present hypotheses, validated faces and the
// table are never touched.
void deleteCompanions(const brep::BRep& world, const UpdateInputs& in, const std::vector<bool>& blocked,
                      const HitHypotheses& hits, Junctions& junctions, std::map<FaceId, FaceHistory>& history,
                      DeletionPlan& plan) {
  if (!(in.params.companion_reach_m > 0)) return;
  const auto& faces = world.faces();
  // The faces that can be companions at all: inserted by an update, validated by no view since.
  struct Candidate {
    std::size_t index;
    FaceHistory* history;
    Eigen::AlignedBox3d box;
  };
  std::vector<Candidate> candidates;
  for (std::size_t u = 0; u < faces.size(); ++u) {
    const auto it = history.find(faces[u].id);
    if (it != history.end() && it->second.inserted_with != 0 && !it->second.confirmed)
      candidates.push_back({u, &it->second, boxOf(world, faces[u])});
  }
  if (candidates.empty()) return;
  // This view's evidence: looked at (enough measurable pixels) and measured nothing on nearly all.
  if (in.changes.world.size() == faces.size()) {
    for (const Candidate& c : candidates) {
      const change::WorldEvidence& e = in.changes.world[c.index];
      if (e.id == faces[c.index].id && e.nothing_measured) c.history->seen_nothing = true;
    }
  }
  const auto spared = [&](std::size_t u) { return blocked[u] || hits.present[u] || plan.faces.contains(faces[u].id); };
  // Orphans: candidates inserted with a face that goes now, within reach of it.
  for (const auto& [id, deletion] : plan.faces) {
    const auto hr = history.find(id);
    if (hr == history.end() || hr->second.inserted_with == 0) continue;
    const Eigen::AlignedBox3d box = boxOf(world, faces[static_cast<std::size_t>(world.findFace(id))]);
    for (const Candidate& c : candidates) {
      if (c.history->inserted_with == hr->second.inserted_with && !spared(c.index) &&
          boxDistance(c.box, box) <= in.params.companion_reach_m)
        c.history->orphaned = true;
    }
  }
  const auto meetsWhatStays = [&](std::size_t u) {
    for (Index g : junctions.candidates(static_cast<Index>(u))) {
      if (!plan.faces.contains(faces[static_cast<std::size_t>(g)].id) && junctions.between(static_cast<Index>(u), g))
        return true;
    }
    return false;
  };
  std::vector<FaceId> companions;
  for (const Candidate& c : candidates) {
    if (!c.history->orphaned || !c.history->seen_nothing || spared(c.index)) continue;
    if (!standsOnTable(world, faces[c.index]) && !meetsWhatStays(c.index)) companions.push_back(faces[c.index].id);
  }
  for (FaceId id : companions) plan.add(id, DeletionRule::kCompanion);
}

}  // namespace

// The faces the policy deletes; updates the aging history of R and V.
DeletionPlan planDeletions(const brep::BRep& world, const UpdateInputs& in, std::map<FaceId, FaceHistory>& history) {
  DeletionPlan plan;
  const std::vector<bool> blocked = blockedFaces(world, in.changes);
  const std::vector<Index> removed = removedFaces(world, in.changes);
  Junctions junctions(world, in.params.closure_gap_m);
  switch (in.params.policy) {
    case DeletionPolicy::kRemovedOnly:
      for (Index r : removed) plan.add(idOf(world, r), DeletionRule::kRemoved);
      break;
    case DeletionPolicy::kRings: {
      for (Index r : removed) plan.add(idOf(world, r), DeletionRule::kRemoved);
      const std::vector<int> presence =
          presenceHops(world, in.changes, removed, std::vector<bool>(world.faces().size(), false), junctions);
      for (Index f : closure(world, removed, blocked, in.params.rings, junctions, presence)) {
        plan.add(idOf(world, f), DeletionRule::kRing);
      }
      break;
    }
    case DeletionPolicy::kAging:
      deleteByAging(world, removed, in, history, plan);
      break;
    case DeletionPolicy::kPaper: {
      const HitHypotheses hits = hitHypotheses(world, removed, in);
      // Only the deletions that R seeds read the presence hops: none without R (a static view).
      const std::vector<int> presence = removed.empty()
                                            ? std::vector<int>(world.faces().size(), -1)
                                            : presenceHops(world, in.changes, removed, hits.claimed, junctions);
      deleteByHypotheses(world, hits, blocked, presence, junctions, plan);
      deleteByNeighbourClosure(world, removed, hits, blocked, presence, junctions, plan);
      deleteCompanions(world, in, blocked, hits, junctions, history, plan);
      break;
    }
  }
  // Whatever the policy: a superseded face's surface lives on in the added faces that replace it.
  for (FaceId s : in.changes.superseded) plan.add(s, DeletionRule::kSuperseded);
  for (FaceId v : in.changes.validated) {
    FaceHistory& h = history[v];
    h.last_validated_time_s = in.time_s;
    h.missed_views = 0;
    h.confirmed = true;
  }
  return plan;
}

}  // namespace facet::update::detail
