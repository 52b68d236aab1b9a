// Handling changes (paper 3.5): merge V with its partners, insert A, keep O, delete R by a policy.
#include "facet/update/update.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <deque>
#include <numeric>
#include <set>

#include "facet/brep/geometry.hpp"
#include "facet/brep/io.hpp"
#include "facet/core/error.hpp"

namespace facet::update {

const char* toString(DeletionPolicy p) {
  switch (p) {
    case DeletionPolicy::kPaper: return "paper";
    case DeletionPolicy::kRemovedOnly: return "removed-only";
    case DeletionPolicy::kRings: return "rings";
    case DeletionPolicy::kAging: return "aging";
  }
  return "unknown";
}

DeletionPolicy deletionPolicyFromString(const std::string& name) {
  for (DeletionPolicy p : {DeletionPolicy::kPaper, DeletionPolicy::kRemovedOnly, DeletionPolicy::kRings,
                           DeletionPolicy::kAging}) {
    if (name == toString(p)) return p;
  }
  throw Error(fmt::format("unknown deletion policy '{}' (paper, removed-only, rings, aging)", name));
}

std::vector<brep::FaceId> facesOfHypothesis(const brep::BRep& world, const brep::BRep& model_in_world,
                                            const change::CorrespondenceParams& eta) {
  std::vector<brep::FaceId> out;
  for (const auto& f : world.faces()) {
    if (f.working_surface) continue;
    for (const auto& m : model_in_world.faces()) {
      if (change::correspond(f, world, m, model_in_world, eta)) {
        out.push_back(f.id);
        break;
      }
    }
  }
  return out;
}

namespace {

using brep::FaceId;
using brep::Index;

// --- Deletion ------------------------------------------------------------------------------------

struct DeletionPlan {
  std::map<FaceId, Deletion> faces;  // face -> first rule that deleted it
  std::set<std::uint32_t> dropped_hypotheses;

  void add(FaceId f, const char* rule, std::optional<std::uint32_t> h = std::nullopt) {
    faces.emplace(f, Deletion{f, rule, h});
  }
};

// Shortest distance between the outer boundaries of two faces (vertex to segment, both ways).
double boundaryGap(const brep::BRep& world, const brep::Face& a, const brep::Face& b) {
  const auto pa = world.loopPoints(a.outer);
  const auto pb = world.loopPoints(b.outer);
  auto to = [](const std::vector<Eigen::Vector3d>& pts, const std::vector<Eigen::Vector3d>& ring) {
    double best = std::numeric_limits<double>::infinity();
    for (const auto& p : pts) {
      for (std::size_t i = 0; i < ring.size(); ++i) {
        const Eigen::Vector3d& s0 = ring[i];
        const Eigen::Vector3d d = ring[(i + 1) % ring.size()] - s0;
        const double t = std::clamp((p - s0).dot(d) / std::max(d.squaredNorm(), 1e-30), 0.0, 1.0);
        best = std::min(best, (s0 + t * d - p).norm());
      }
    }
    return best;
  };
  return std::min(to(pa, pb), to(pb, pa));
}

// Faces reachable from `seeds` through neighbours, never entering a blocked face (the working
// surface, faces just validated), at most `max_rings` steps away (-1: no limit). With gap_m > 0 a
// face whose boundary comes within gap_m counts as a neighbour too: a reconstruction does not
// always put a crease on a shared edge, and an arm's faces left unconnected would otherwise stay.
std::vector<Index> closure(const brep::BRep& world, const std::vector<Index>& seeds, const std::vector<bool>& blocked,
                           int max_rings, double gap_m) {
  std::vector<int> ring(world.faces().size(), -1);
  std::deque<Index> queue;
  for (Index s : seeds) {
    if (ring[static_cast<std::size_t>(s)] < 0) {
      ring[static_cast<std::size_t>(s)] = 0;
      queue.push_back(s);
    }
  }
  std::vector<Index> out;
  auto visit = [&](Index g, int r) {
    if (blocked[static_cast<std::size_t>(g)] || ring[static_cast<std::size_t>(g)] >= 0) return;
    ring[static_cast<std::size_t>(g)] = r + 1;
    queue.push_back(g);
  };
  while (!queue.empty()) {
    const Index f = queue.front();
    queue.pop_front();
    out.push_back(f);
    const int r = ring[static_cast<std::size_t>(f)];
    if (max_rings >= 0 && r >= max_rings) continue;
    for (Index g : world.adjacency()[static_cast<std::size_t>(f)]) visit(g, r);
    if (gap_m <= 0) continue;
    const brep::Face& face = world.faces()[static_cast<std::size_t>(f)];
    for (std::size_t g = 0; g < world.faces().size(); ++g) {
      const brep::Face& other = world.faces()[g];
      if (blocked[g] || ring[g] >= 0) continue;
      if ((other.centroid - face.centroid).norm() > 2.0 * std::sqrt(std::max(face.area_m2, other.area_m2)) + gap_m + 0.5) continue;
      if (boundaryGap(world, face, other) <= gap_m) visit(static_cast<Index>(g), r);
    }
  }
  return out;
}

DeletionPlan planDeletions(const brep::BRep& world, const change::ChangeSet& changes,
                           const std::vector<Hypothesis>& hypotheses, const brep::ObjectDatabase& database,
                           const UpdateParams& params, const change::CorrespondenceParams& eta,
                           std::map<FaceId, FaceHistory>& history, std::uint32_t view, double time_s) {
  DeletionPlan plan;
  std::vector<bool> blocked(world.faces().size(), false);
  for (std::size_t f = 0; f < world.faces().size(); ++f) blocked[f] = world.faces()[f].working_surface;
  for (FaceId v : changes.validated) blocked[static_cast<std::size_t>(world.findFace(v))] = true;
  std::vector<Index> removed;
  for (FaceId r : changes.removed) {
    const Index i = world.findFace(r);
    if (!world.faces()[static_cast<std::size_t>(i)].working_surface) removed.push_back(i);  // the table stays
  }

  switch (params.policy) {
    case DeletionPolicy::kRemovedOnly:
      for (Index r : removed) plan.add(world.faces()[static_cast<std::size_t>(r)].id, "R");
      break;
    case DeletionPolicy::kRings:
      for (Index r : removed) plan.add(world.faces()[static_cast<std::size_t>(r)].id, "R");
      for (Index f : closure(world, removed, blocked, params.rings, params.closure_gap_m)) plan.add(world.faces()[static_cast<std::size_t>(f)].id, "ring");
      break;
    case DeletionPolicy::kAging:
      for (Index r : removed) {
        const FaceId id = world.faces()[static_cast<std::size_t>(r)].id;
        FaceHistory& h = history[id];
        ++h.missed_views;
        const bool old_views = h.missed_views >= static_cast<std::uint32_t>(std::max(1, params.aging_views));
        const bool old_time = params.aging_seconds > 0 && time_s - h.last_validated_time_s >= params.aging_seconds;
        if (old_views || old_time) plan.add(id, "aging");
      }
      break;
    case DeletionPolicy::kPaper: {
      // D_H0 and D_H1: a removed face of a hypothesis takes the hypothesis' faces and their neighbours.
      std::vector<bool> claimed(world.faces().size(), false);
      for (const Hypothesis& h : hypotheses) {
        const brep::ObjectModel* model = database.find(h.model);
        if (model == nullptr) throw Error(fmt::format("hypothesis {}: model '{}' is not in the object database", h.id, h.model));
        const auto faces = facesOfHypothesis(world, model->brep.transformed(h.T_world_model), eta);
        const bool hit = std::any_of(removed.begin(), removed.end(), [&](Index r) {
          return std::find(faces.begin(), faces.end(), world.faces()[static_cast<std::size_t>(r)].id) != faces.end();
        });
        if (!hit) continue;
        plan.dropped_hypotheses.insert(h.id);
        for (FaceId f : faces) {
          plan.add(f, "D_H0", h.id);
          claimed[static_cast<std::size_t>(world.findFace(f))] = true;
        }
        for (FaceId f : faces) {
          for (Index g : world.adjacency()[static_cast<std::size_t>(world.findFace(f))]) {
            if (!blocked[static_cast<std::size_t>(g)]) plan.add(world.faces()[static_cast<std::size_t>(g)].id, "D_H1", h.id);
          }
        }
      }
      // D_H̄j: the rest of R deletes its neighbours transitively, the table taken out of the graph.
      std::vector<Index> seeds;
      for (Index r : removed) {
        if (!claimed[static_cast<std::size_t>(r)]) seeds.push_back(r);
      }
      for (Index f : closure(world, seeds, blocked, -1, params.closure_gap_m)) plan.add(world.faces()[static_cast<std::size_t>(f)].id, "D_Hbar");
      break;
    }
  }
  for (FaceId v : changes.validated) {
    FaceHistory& h = history[v];
    h.last_validated_view = view;
    h.last_validated_time_s = time_s;
    h.missed_views = 0;
  }
  return plan;
}

// --- Merging -------------------------------------------------------------------------------------

brep::Polygon2 toFramePolygon(const brep::PlaneFrame& frame, const brep::BRep& model, const brep::Face& f) {
  brep::Polygon2 p;
  for (const auto& q : model.loopPoints(f.outer)) p.outer.push_back(frame.toPlane(q));
  if (brep::signedArea(p.outer) < 0) std::reverse(p.outer.begin(), p.outer.end());
  for (Index h : f.holes) {
    brep::Ring2 ring;
    for (const auto& q : model.loopPoints(h)) ring.push_back(frame.toPlane(q));
    if (brep::signedArea(ring) > 0) std::reverse(ring.begin(), ring.end());
    p.holes.push_back(std::move(ring));
  }
  return p;
}

// Lifts a ring of the merged polygon onto the plane, putting points that lie within `snap_m` of an
// old vertex back onto that vertex, so corners shared with neighbouring faces stay shared.
std::vector<Eigen::Vector3d> lift(const brep::Ring2& ring, const brep::PlaneFrame& frame, const brep::Plane& plane,
                                  const std::vector<Eigen::Vector3d>& old_vertices, double snap_m, double planarity_m) {
  std::vector<Eigen::Vector3d> out;
  out.reserve(ring.size());
  for (const auto& q : ring) {
    Eigen::Vector3d p = frame.toWorld(q);
    double best = snap_m;
    for (const auto& v : old_vertices) {
      const double d = (v - p).norm();
      if (d < best && std::abs(plane.signedDistance(v)) < 0.5 * planarity_m) {
        best = d;
        p = v;
      }
    }
    out.push_back(p);
  }
  return out;
}

struct Groups {  // union-find over world faces that share a partner
  std::vector<std::size_t> parent;
  explicit Groups(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  std::size_t find(std::size_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void unite(std::size_t a, std::size_t b) { parent[find(a)] = find(b); }
};

}  // namespace

UpdateResult updateWorld(const brep::BRep& world, const brep::BRep& current, const change::ChangeSet& changes,
                         const std::vector<Hypothesis>& hypotheses, const brep::ObjectDatabase& database,
                         const UpdateParams& params, const change::CorrespondenceParams& eta,
                         std::map<FaceId, FaceHistory>& history_inout, std::uint32_t view, double time_s) {
  for (FaceId f : changes.validated) {
    if (world.findFace(f) == brep::kInvalid) throw Error(fmt::format("update: validated face {} is not in the world model", f));
  }
  for (FaceId f : changes.removed) {
    if (world.findFace(f) == brep::kInvalid) throw Error(fmt::format("update: removed face {} is not in the world model", f));
  }
  for (FaceId g : changes.added) {
    if (current.findFace(g) == brep::kInvalid) throw Error(fmt::format("update: added face {} is not in the current view", g));
  }
  std::map<FaceId, FaceHistory> history = history_inout;
  UpdateResult result;
  DeletionPlan plan = planDeletions(world, changes, hypotheses, database, params, eta, history, view, time_s);

  // Validated faces sharing a partner become one face (the view saw one surface where the world had
  // several pieces), then each group is united with its partners in the support-weighted plane.
  const std::size_t nw = world.faces().size();
  Groups groups(nw);
  std::map<FaceId, std::size_t> first_world_of_partner;
  std::vector<std::vector<FaceId>> partners(nw);
  for (const auto& [f, gs] : changes.partners) {
    const auto i = static_cast<std::size_t>(world.findFace(f));
    partners[i] = gs;
    for (FaceId g : gs) {
      auto [it, fresh] = first_world_of_partner.emplace(g, i);
      if (!fresh) groups.unite(i, it->second);
    }
  }
  std::map<std::size_t, std::vector<std::size_t>> members;
  for (const auto& [f, gs] : changes.partners) {
    const auto i = static_cast<std::size_t>(world.findFace(f));
    if (!plan.faces.contains(f)) members[groups.find(i)].push_back(i);
  }

  std::vector<brep::FaceInput> inputs = world.faceInputs();
  std::vector<bool> keep(nw, true);
  std::vector<brep::FaceInput> extra;
  FaceId next_id = world.nextId();
  for (const auto& [root, list] : members) {
    double weight = 0;
    Eigen::Vector3d n = Eigen::Vector3d::Zero(), c = Eigen::Vector3d::Zero();
    std::vector<const brep::Face*> world_faces, current_faces;
    std::set<FaceId> seen;
    for (std::size_t i : list) {
      world_faces.push_back(&world.faces()[i]);
      for (FaceId g : partners[i]) {
        if (seen.insert(g).second) current_faces.push_back(&current.face(g));
      }
    }
    std::uint64_t support = 0;
    for (const brep::Face* f : world_faces) {
      const double w = static_cast<double>(std::max<std::uint64_t>(f->support, 1));
      n += w * f->plane.normal;
      c += w * f->centroid;
      weight += w;
      support += f->support;
    }
    for (const brep::Face* g : current_faces) {
      const double w = static_cast<double>(std::max<std::uint64_t>(g->support, 1));
      n += w * (g->plane.normal.dot(world_faces.front()->plane.normal) >= 0 ? 1.0 : -1.0) * g->plane.normal;
      c += w * g->centroid;
      weight += w;
      support += g->support;
    }
    const brep::Plane plane{n.normalized(), n.normalized().dot(c / weight)};
    const brep::PlaneFrame frame = brep::PlaneFrame::of(plane, c / weight);
    std::vector<brep::Polygon2> polygons;
    std::vector<Eigen::Vector3d> old_vertices;
    for (const brep::Face* f : world_faces) {
      polygons.push_back(toFramePolygon(frame, world, *f));
      for (const auto& p : world.loopPoints(f->outer)) old_vertices.push_back(p);
      for (Index h : f->holes) {
        for (const auto& p : world.loopPoints(h)) old_vertices.push_back(p);
      }
    }
    for (const brep::Face* g : current_faces) polygons.push_back(toFramePolygon(frame, current, *g));
    std::vector<brep::Polygon2> united = brep::unite(polygons);
    if (united.empty()) continue;
    std::sort(united.begin(), united.end(),
              [](const brep::Polygon2& a, const brep::Polygon2& b) { return brep::area(a) > brep::area(b); });
    const auto lifted = [&](const brep::Ring2& ring) {
      return lift(ring, frame, plane, old_vertices, params.snap_tol_m * 5, world.params().planarity_tol_m);
    };
    // The first face of the group keeps its ID and takes the largest piece; more pieces (rare: the
    // partners did not connect) become faces of their own.
    const std::size_t keeper = list.front();
    for (std::size_t piece = 0; piece < united.size(); ++piece) {
      brep::FaceInput in = inputs[keeper];
      in.plane = plane;
      in.support = support;
      in.working_surface = std::any_of(world_faces.begin(), world_faces.end(), [](const brep::Face* f) { return f->working_surface; });
      in.outer = lifted(united[piece].outer);
      in.holes.clear();
      for (const auto& h : united[piece].holes) in.holes.push_back(lifted(h));
      try {
        (void)brep::BRep::build({in}, world.params());
      } catch (const Error&) {
        continue;  // the union could not be made a valid face: keep the world's face as it was
      }
      if (piece == 0) {
        inputs[keeper] = std::move(in);
      } else {
        in.id = next_id++;
        extra.push_back(std::move(in));
      }
    }
    result.merged.push_back(world.faces()[keeper].id);
    for (std::size_t i : list) {
      if (i != keeper) {
        keep[i] = false;
        plan.add(world.faces()[i].id, "merged");
      }
    }
  }

  // Kept world faces first (merged ones in place), then split-off pieces, then the added faces: on
  // a conflict the later face is left out. If a merge made a *world* face conflict, the merges are
  // undone for this view (the unmerged world was valid) so that only added faces can be left out.
  const std::vector<brep::FaceInput> original = world.faceInputs();
  auto assemble = [&](bool merged) {
    std::vector<brep::FaceInput> faces;
    for (std::size_t i = 0; i < nw; ++i) {
      if (keep[i] && !plan.faces.contains(world.faces()[i].id)) faces.push_back(merged ? inputs[i] : original[i]);
    }
    if (merged) faces.insert(faces.end(), extra.begin(), extra.end());
    return faces;
  };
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
    result.inserted.push_back(*in.id);
    added.push_back(std::move(in));
  }
  brep::BuildParams build = world.params();
  build.snap_tol_m = params.snap_tol_m;
  const std::set<FaceId> inserted(result.inserted.begin(), result.inserted.end());
  std::vector<std::pair<FaceId, std::string>> dropped;
  // Attempts, until no world face is lost: merged at the snap tolerance; unmerged at the snap
  // tolerance; unmerged with exact vertex sharing only (welding is not idempotent: a T-junction
  // vertex added last time can weld with a neighbour this time; the unmerged world's vertices are
  // already shared exactly, so this attempt keeps every world face).
  struct Attempt {
    bool merged;
    double snap_m;
  };
  const std::array<Attempt, 3> attempts{Attempt{true, params.snap_tol_m}, Attempt{false, params.snap_tol_m},
                                        Attempt{false, 1e-9}};
  for (std::size_t a = 0; a < attempts.size(); ++a) {
    std::vector<brep::FaceInput> faces = assemble(attempts[a].merged);
    faces.insert(faces.end(), added.begin(), added.end());
    dropped.clear();
    build.snap_tol_m = attempts[a].snap_m;
    result.world = brep::BRep::buildDroppingConflicts(faces, build, dropped);
    const auto lost = std::find_if(dropped.begin(), dropped.end(), [&](const auto& d) { return !inserted.contains(d.first); });
    if (lost == dropped.end()) break;
    if (a + 1 == attempts.size()) {
      throw Error(fmt::format("update: world face {} cannot be kept: {}", lost->first, lost->second));
    }
    result.merged.clear();
    for (auto it = plan.faces.begin(); it != plan.faces.end();) {
      it = it->second.rule == "merged" ? plan.faces.erase(it) : std::next(it);
    }
    std::fill(keep.begin(), keep.end(), true);
  }
  // Snapping welds added faces to the world, but on a real reconstruction it can also fold thin parts
  // of the added faces themselves (their own vertices are already shared exactly). When it dropped
  // added faces, exact sharing is tried too and kept if it loses fewer of them (and no world face).
  if (!dropped.empty() && build.snap_tol_m > 1e-9) {
    std::vector<brep::FaceInput> faces = assemble(!result.merged.empty());
    faces.insert(faces.end(), added.begin(), added.end());
    std::vector<std::pair<FaceId, std::string>> exact_dropped;
    build.snap_tol_m = 1e-9;
    brep::BRep exact = brep::BRep::buildDroppingConflicts(faces, build, exact_dropped);
    const bool keeps_world = std::all_of(exact_dropped.begin(), exact_dropped.end(),
                                         [&](const auto& d) { return inserted.contains(d.first); });
    if (keeps_world && exact_dropped.size() < dropped.size()) {
      result.world = std::move(exact);
      dropped = std::move(exact_dropped);
    }
  }
  for (const auto& [id, why] : dropped) {
    result.not_inserted.emplace_back(id, why);
    std::erase(result.inserted, id);
  }
  if (params.validate) {
    const auto violations = result.world.validate();
    if (!violations.empty()) {
      throw Error(fmt::format("update: the merged world model is invalid: {}", violations.front().message));
    }
  }
  for (auto& [f, d] : plan.faces) result.deleted.push_back(d);
  result.dropped_hypotheses.assign(plan.dropped_hypotheses.begin(), plan.dropped_hypotheses.end());
  // Only faces of the new world keep a history: deleted faces and faces merged into others leave, so
  // the history stays as large as the world however long the tracker runs.
  std::erase_if(history, [&](const auto& entry) { return result.world.findFace(entry.first) == brep::kInvalid; });
  history_inout = std::move(history);
  return result;
}

}  // namespace facet::update
