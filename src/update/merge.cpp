// Merging: validated world faces that share a partner in the current view become one face, united
// with their partners in the support-weighted plane; the pieces snap back onto the old vertices so
// corners shared with neighbouring faces stay shared.
#include <algorithm>
#include <cmath>
#include <numeric>
#include <set>

#include "facet/brep/geometry.hpp"
#include "facet/core/error.hpp"
#include "update/internal.hpp"

namespace facet::update::detail {
namespace {

// A merged polygon's points snap back onto old vertices within this many snap tolerances.
constexpr double kLiftSnapFactor = 5.0;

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

// Validated world faces that become one face, with the faces of C that explain them.
struct MergeGroup {
  std::vector<std::size_t> members;  // indices into W; the first keeps its ID
  std::vector<FaceId> partners;      // faces of C, each once
};

// Validated faces sharing a partner form a group (the view saw one surface where the world had
// several pieces); faces the plan deletes stay out.
std::vector<MergeGroup> groupByPartner(const brep::BRep& world, const change::ChangeSet& changes,
                                       const DeletionPlan& plan) {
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
  std::vector<MergeGroup> out;
  for (auto& [root, list] : members) {
    MergeGroup group{std::move(list), {}};
    std::set<FaceId> seen;
    for (std::size_t i : group.members) {
      for (FaceId g : partners[i]) {
        if (seen.insert(g).second) group.partners.push_back(g);
      }
    }
    out.push_back(std::move(group));
  }
  return out;
}

// The plane a group is united in: the normals and centroids of its world faces and partners
// averaged, weighted by support (C's normals turned to agree with the first world face's).
struct GroupPlane {
  brep::Plane plane;
  Eigen::Vector3d centroid;
  std::uint64_t support = 0;
};

GroupPlane supportWeightedPlane(const std::vector<const brep::Face*>& world_faces,
                                const std::vector<const brep::Face*>& current_faces) {
  double weight = 0;
  Eigen::Vector3d n = Eigen::Vector3d::Zero(), c = Eigen::Vector3d::Zero();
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
  return {brep::Plane{n.normalized(), n.normalized().dot(c / weight)}, c / weight, support};
}

// The group's world faces and partners united in `frame`, the largest piece first; `old_vertices`
// gets the world faces' vertices, which the pieces snap back onto.
std::vector<brep::Polygon2> uniteInFrame(const brep::BRep& world, const brep::BRep& current,
                                         const std::vector<const brep::Face*>& world_faces,
                                         const std::vector<const brep::Face*>& current_faces,
                                         const brep::PlaneFrame& frame, std::vector<Eigen::Vector3d>& old_vertices) {
  std::vector<brep::Polygon2> polygons;
  for (const brep::Face* f : world_faces) {
    polygons.push_back(toFramePolygon(frame, world, *f));
    for (const auto& p : world.loopPoints(f->outer)) old_vertices.push_back(p);
    for (Index h : f->holes) {
      for (const auto& p : world.loopPoints(h)) old_vertices.push_back(p);
    }
  }
  for (const brep::Face* g : current_faces) polygons.push_back(toFramePolygon(frame, current, *g));
  std::vector<brep::Polygon2> united = brep::unite(polygons);
  std::sort(united.begin(), united.end(),
            [](const brep::Polygon2& a, const brep::Polygon2& b) { return brep::area(a) > brep::area(b); });
  return united;
}

// Unites one group with its partners in the support-weighted plane. The first face of the group
// keeps its ID and takes the largest piece; more pieces (rare: the partners did not connect) become
// faces of their own. The others of the group leave the world ("merged").
void mergeGroup(const brep::BRep& world, const brep::BRep& current, const MergeGroup& group, double snap_tol_m,
                Merges& merges, FaceId& next_id, DeletionPlan& plan) {
  std::vector<const brep::Face*> world_faces, current_faces;
  for (std::size_t i : group.members) world_faces.push_back(&world.faces()[i]);
  for (FaceId g : group.partners) current_faces.push_back(&current.face(g));
  const GroupPlane gp = supportWeightedPlane(world_faces, current_faces);
  const brep::PlaneFrame frame = brep::PlaneFrame::of(gp.plane, gp.centroid);
  std::vector<Eigen::Vector3d> old_vertices;
  const std::vector<brep::Polygon2> united =
      uniteInFrame(world, current, world_faces, current_faces, frame, old_vertices);
  if (united.empty()) return;
  const auto lifted = [&](const brep::Ring2& ring) {
    return lift(ring, frame, gp.plane, old_vertices, snap_tol_m * kLiftSnapFactor, world.params().planarity_tol_m);
  };
  const bool working_surface =
      std::any_of(world_faces.begin(), world_faces.end(), [](const brep::Face* f) { return f->working_surface; });
  const std::size_t keeper = group.members.front();
  for (std::size_t piece = 0; piece < united.size(); ++piece) {
    brep::FaceInput in = merges.inputs[keeper];
    in.plane = gp.plane;
    in.support = gp.support;
    in.working_surface = working_surface;
    in.outer = lifted(united[piece].outer);
    in.holes.clear();
    for (const auto& h : united[piece].holes) in.holes.push_back(lifted(h));
    try {
      (void)brep::BRep::build({in}, world.params());
    } catch (const Error&) {
      continue;  // the union could not be made a valid face: keep the world's face as it was
    }
    if (piece == 0) {
      merges.inputs[keeper] = std::move(in);
    } else {
      in.id = next_id++;
      merges.split.push_back(std::move(in));
    }
  }
  merges.merged.push_back(world.faces()[keeper].id);
  for (std::size_t i : group.members) {
    if (i != keeper) {
      merges.keep[i] = false;
      plan.add(world.faces()[i].id, DeletionRule::kMerged);
    }
  }
}

}  // namespace

// V merged with its partners, group by group.
Merges mergeValidated(const brep::BRep& world, const brep::BRep& current, const change::ChangeSet& changes,
                      double snap_tol_m, FaceId& next_id, DeletionPlan& plan) {
  Merges merges{world.faceInputs(), std::vector<bool>(world.faces().size(), true), {}, {}};
  for (const MergeGroup& group : groupByPartner(world, changes, plan)) {
    mergeGroup(world, current, group, snap_tol_m, merges, next_id, plan);
  }
  return merges;
}

// The merges undone, for a view whose merged world would lose a world face.
void undoMerges(Merges& merges, DeletionPlan& plan) {
  merges.merged.clear();
  std::erase_if(plan.faces, [](const auto& entry) { return entry.second.rule == DeletionRule::kMerged; });
  std::fill(merges.keep.begin(), merges.keep.end(), true);
}

}  // namespace facet::update::detail
