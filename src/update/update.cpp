// Handling changes (paper 3.5): merge V with its partners, insert A, keep O, delete R by a policy.
#include "facet/update/update.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <limits>
#include <numbers>
#include <numeric>
#include <optional>
#include <set>

#include "facet/brep/geometry.hpp"
#include "facet/brep/io.hpp"
#include "facet/core/error.hpp"
#include "facet/core/fault.hpp"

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

const char* toString(DeletionRule rule) {
  switch (rule) {
    case DeletionRule::kRemoved: return "R";
    case DeletionRule::kHypothesis: return "D_H0";
    case DeletionRule::kHypothesisNeighbour: return "D_H1";
    case DeletionRule::kNeighbourClosure: return "D_Hbar";
    case DeletionRule::kRing: return "ring";
    case DeletionRule::kAging: return "aging";
    case DeletionRule::kCompanion: return "D_C";
    case DeletionRule::kSuperseded: return "superseded";
    case DeletionRule::kMerged: return "merged";
  }
  return "unknown";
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

// Two faces whose centroids lie farther apart than 2·√(larger area) + gap + this cannot come within
// the gap: the slack covers elongated faces, whose extent exceeds 2·√area (metres).
constexpr double kClosureCentroidSlack_m = 0.5;
// Two faces meet along a crease only if their contact is at least this long (metres); across a gap
// it must be longer by 2 · gap, the stretch a mere touch at a point already gives.
constexpr double kCreaseLengthMin_m = 0.005;
// Boundaries are sampled this densely when a gap contact is measured (metres).
constexpr double kContactSample_m = 0.002;
// How far into a face the side of a contact is probed (metres; at most a quarter of its size).
constexpr double kIntoFaceStep_m = 0.005;
// Normals within this angle are one surface (flat), faces bending by less are neither convex nor concave.
constexpr double kJunctionAngle_rad = 10.0 * std::numbers::pi / 180.0;
// Parallel faces farther apart than this (plus what their tilt explains) are not one surface (metres).
constexpr double kFlatOffsetMax_m = 0.003;
// A merged polygon's points snap back onto old vertices within this many snap tolerances.
constexpr double kLiftSnapFactor = 5.0;
// The snap tolerance of exact vertex sharing only (metres).
constexpr double kExactSnap_m = 1e-9;

// Every face the changes name is in its model: W for V and R, C for A.
void checkChanges(const brep::BRep& world, const brep::BRep& current, const change::ChangeSet& changes) {
  for (FaceId f : changes.validated) {
    if (world.findFace(f) == brep::kInvalid) throw Error(fmt::format("update: validated face {} is not in the world model", f));
  }
  for (FaceId f : changes.removed) {
    if (world.findFace(f) == brep::kInvalid) throw Error(fmt::format("update: removed face {} is not in the world model", f));
  }
  for (FaceId g : changes.added) {
    if (current.findFace(g) == brep::kInvalid) throw Error(fmt::format("update: added face {} is not in the current view", g));
  }
}

// --- Deletion ------------------------------------------------------------------------------------

struct DeletionPlan {
  std::map<FaceId, Deletion> faces;  // face -> first rule that deleted it
  std::set<std::uint32_t> dropped_hypotheses;

  void add(FaceId f, DeletionRule rule, std::optional<std::uint32_t> h = std::nullopt) {
    faces.emplace(f, Deletion{f, rule, h});
  }
};

// Where two faces meet: along a shared edge (twinned half-edges) or across a gap. `length_m` is
// the extent of the contact, `mid` its middle and `dir` its direction.
struct Contact {
  double length_m = 0.0;
  Eigen::Vector3d mid = Eigen::Vector3d::Zero();
  Eigen::Vector3d dir = Eigen::Vector3d::UnitX();
};

// The contact of points lying on both boundaries: its extent along the farthest pair of them.
Contact contactOf(const std::vector<Eigen::Vector3d>& points) {
  Contact c;
  if (points.empty()) return c;
  std::size_t a = 0, b = 0;
  double best = -1.0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    for (std::size_t j = i + 1; j < points.size(); ++j) {
      const double d = (points[i] - points[j]).squaredNorm();
      if (d > best) best = d, a = i, b = j;
    }
  }
  c.length_m = std::sqrt(std::max(best, 0.0));
  c.mid = 0.5 * (points[a] + points[b]);
  if (c.length_m > 0) c.dir = (points[b] - points[a]) / c.length_m;
  return c;
}

// Points of f's outer boundary (sampled every kContactSample_m) within gap_m of g's, and the other
// way round: the stretch along which the reconstruction left the two unconnected. Its length is the
// shorter of the two longest stretches: along a crease both boundaries run alongside, where one face only
// touches the other's boundary at a point (a T-contact) each stretch is about 2 · gap_m long.
// nullopt when no point comes within gap_m.
// Every loop of a face (outer first, then the holes) as points: an inner wall meets its top face
// along a hole's border.
std::vector<std::vector<Eigen::Vector3d>> loopsOf(const brep::BRep& world, const brep::Face& f) {
  std::vector<std::vector<Eigen::Vector3d>> loops{world.loopPoints(f.outer)};
  for (brep::Index h : f.holes) loops.push_back(world.loopPoints(h));
  return loops;
}

// The segments of `loops` (closed rings) that come within `reach_m` of `box`: the only ones that can
// bring a point of the box within reach_m, so the nearest of them decides "within the gap" exactly as
// the nearest of all would.
struct Segment3 {
  Eigen::Vector3d s0, d;
};
std::vector<Segment3> segmentsNear(const std::vector<std::vector<Eigen::Vector3d>>& loops, const Eigen::AlignedBox3d& box,
                                   double reach_m) {
  Eigen::AlignedBox3d grown = box;
  grown.min().array() -= reach_m;
  grown.max().array() += reach_m;
  std::vector<Segment3> out;
  for (const auto& ring : loops) {
    for (std::size_t i = 0; i < ring.size(); ++i) {
      const Eigen::Vector3d& a = ring[i];
      const Eigen::Vector3d& b = ring[(i + 1) % ring.size()];
      Eigen::AlignedBox3d sb(a);
      sb.extend(b);
      if (sb.intersects(grown)) out.push_back({a, b - a});
    }
  }
  return out;
}

Eigen::AlignedBox3d boxOfLoops(const std::vector<std::vector<Eigen::Vector3d>>& loops) {
  Eigen::AlignedBox3d box;
  for (const auto& ring : loops) {
    for (const auto& p : ring) box.extend(p);
  }
  return box;
}

std::optional<Contact> gapContact(const brep::BRep& world, const brep::Face& f, const brep::Face& g, double gap_m) {
  const auto lf = loopsOf(world, f);
  const auto lg = loopsOf(world, g);
  const Eigen::AlignedBox3d box_f = boxOfLoops(lf), box_g = boxOfLoops(lg);
  if (box_f.exteriorDistance(box_g) > gap_m) return std::nullopt;  // no point of one within the gap of the other
  // The same point-to-segment distance as brep::distanceToRing, over the segments that can matter.
  const auto distance = [](const Eigen::Vector3d& p, const std::vector<Segment3>& segments) {
    double d = std::numeric_limits<double>::infinity();
    for (const Segment3& sg : segments) {
      const double t = std::clamp((p - sg.s0).dot(sg.d) / std::max(sg.d.squaredNorm(), 1e-30), 0.0, 1.0);
      d = std::min(d, (sg.s0 + t * sg.d - p).norm());
    }
    return d;
  };
  // The longest run of consecutive boundary samples within the gap, over the loops of one face: two
  // faces touching at two separate points (both ends of a T) make two short runs, not one long contact.
  auto sample = [&](const std::vector<std::vector<Eigen::Vector3d>>& loops, const std::vector<Segment3>& other) {
    std::vector<Eigen::Vector3d> run, longest;
    for (const auto& ring : loops) {
      run.clear();
      for (std::size_t i = 0; i < ring.size(); ++i) {
        const Eigen::Vector3d& s0 = ring[i];
        const Eigen::Vector3d d = ring[(i + 1) % ring.size()] - s0;
        const int steps = std::max(1, static_cast<int>(std::ceil(d.norm() / kContactSample_m)));
        for (int k = 0; k < steps; ++k) {
          const Eigen::Vector3d p = s0 + (static_cast<double>(k) / steps) * d;
          if (distance(p, other) <= gap_m) {
            run.push_back(p);
            if (run.size() > longest.size()) longest = run;
          } else {
            run.clear();
          }
        }
      }
    }
    return longest;
  };
  const std::vector<Segment3> near_of_g = segmentsNear(lg, box_f, gap_m), near_of_f = segmentsNear(lf, box_g, gap_m);
  if (near_of_g.empty() || near_of_f.empty()) return std::nullopt;
  std::vector<Eigen::Vector3d> near_f = sample(lf, near_of_g);
  const std::vector<Eigen::Vector3d> near_g = sample(lg, near_of_f);
  if (near_f.empty() && near_g.empty()) return std::nullopt;
  const double shorter = std::min(contactOf(near_f).length_m, contactOf(near_g).length_m);
  near_f.insert(near_f.end(), near_g.begin(), near_g.end());
  Contact c = contactOf(near_f);
  c.length_m = shorter;
  return c;
}

// Per pair of neighbouring faces (indices, smaller first), the edges they share.
using SharedEdges = std::map<std::pair<Index, Index>, std::vector<Eigen::Vector3d>>;

SharedEdges sharedEdges(const brep::BRep& world) {
  SharedEdges out;
  const auto& he = world.halfedges();
  for (std::size_t h = 0; h < he.size(); ++h) {
    if (he[h].twin == brep::kInvalid) continue;
    const Index f = he[h].face, g = he[static_cast<std::size_t>(he[h].twin)].face;
    if (f >= g) continue;  // each edge once, from the face with the smaller index
    auto& pts = out[{f, g}];
    pts.push_back(world.vertices()[static_cast<std::size_t>(he[h].origin)].position);
    pts.push_back(world.vertices()[static_cast<std::size_t>(he[static_cast<std::size_t>(he[h].next)].origin)].position);
  }
  return out;
}

// The unit direction in f's plane, perpendicular to the contact, pointing from the contact into f.
Eigen::Vector3d intoFace(const brep::BRep& world, Index fi, const Contact& c) {
  const brep::Face& f = world.faces()[static_cast<std::size_t>(fi)];
  Eigen::Vector3d d = f.plane.normal.cross(c.dir);
  if (d.norm() < 1e-9) return Eigen::Vector3d::Zero();
  d.normalize();
  const brep::FacePolygon fp = brep::facePolygon(world, fi);
  const double step = std::min(kIntoFaceStep_m, 0.25 * std::sqrt(f.area_m2));
  const bool plus = brep::contains(fp.polygon, fp.frame.toPlane(c.mid + step * d));
  const bool minus = brep::contains(fp.polygon, fp.frame.toPlane(c.mid - step * d));
  if (plus != minus) return plus ? d : -d;
  return (f.centroid - c.mid).dot(d) >= 0 ? d : -d;  // a thin face or a corner: its centroid decides
}

}  // namespace

const char* toString(Junction j) {
  switch (j) {
    case Junction::kConvex: return "convex";
    case Junction::kFlat: return "flat";
    case Junction::kConcave: return "concave";
    case Junction::kPoint: return "point";
    case Junction::kOpposed: return "opposed";
    case Junction::kOther: return "other";
  }
  return "unknown";
}

namespace {

// How f and g meet at `c` (see Junction in update.hpp); a contact shorter than `min_length_m` is a point.
Junction junctionAt(const brep::BRep& world, Index fi, Index gi, const Contact& c, double min_length_m) {
  if (c.length_m < min_length_m) return Junction::kPoint;
  const brep::Face& f = world.faces()[static_cast<std::size_t>(fi)];
  const brep::Face& g = world.faces()[static_cast<std::size_t>(gi)];
  const double cos_ng = f.plane.normal.dot(g.plane.normal);
  if (cos_ng > std::cos(kJunctionAngle_rad)) {
    // One surface in two pieces (a dropout line, a curved surface's facets) if the planes agree.
    const double offset = std::max(std::abs(f.plane.signedDistance(g.centroid)), std::abs(g.plane.signedDistance(f.centroid)));
    const double tilt = std::sqrt(std::max(0.0, 1.0 - cos_ng * cos_ng));
    const double allowed = kFlatOffsetMax_m + tilt * (f.centroid - g.centroid).norm();
    return offset <= allowed ? Junction::kFlat : Junction::kOther;
  }
  if (cos_ng < -std::cos(kJunctionAngle_rad)) return Junction::kOpposed;
  const Eigen::Vector3d df = intoFace(world, fi, c);
  const Eigen::Vector3d dg = intoFace(world, gi, c);
  const double s = std::sin(kJunctionAngle_rad);
  const double g_over_f = dg.dot(f.plane.normal);  // > 0: g rises in front of f
  const double f_over_g = df.dot(g.plane.normal);
  if (g_over_f < -s && f_over_g < -s) return Junction::kConvex;
  if (g_over_f > s && f_over_g > s) return Junction::kConcave;
  return Junction::kOther;
}

// Junctions of the world's faces, computed once per update and kept as the closure asks.
class Junctions {
 public:
  Junctions(const brep::BRep& world, double gap_m) : world_(world), gap_m_(gap_m), shared_(sharedEdges(world)) {}

  // How f and g meet: along their shared edges if they have any, else across the gap; nullopt when
  // they do not meet within the gap.
  std::optional<Junction> between(Index f, Index g) {
    const auto key = std::minmax(f, g);
    if (const auto it = cache_.find(key); it != cache_.end()) return it->second;
    std::optional<Junction> j;
    if (const auto it = shared_.find(key); it != shared_.end()) {
      j = junctionAt(world_, key.first, key.second, contactOf(it->second), kCreaseLengthMin_m);
    } else if (gap_m_ > 0 && near(f, g)) {
      if (const auto c = gapContact(world_, face(f), face(g), gap_m_))
        j = junctionAt(world_, key.first, key.second, *c, kCreaseLengthMin_m + 2.0 * gap_m_);
    }
    cache_.emplace(key, j);
    return j;
  }

  // The faces that meet f within the gap (shared edges first), candidates only: between() decides.
  std::vector<Index> candidates(Index f) const {
    std::vector<Index> out(world_.adjacency()[static_cast<std::size_t>(f)].begin(), world_.adjacency()[static_cast<std::size_t>(f)].end());
    if (gap_m_ <= 0) return out;
    for (std::size_t g = 0; g < world_.faces().size(); ++g) {
      if (static_cast<Index>(g) != f && near(f, static_cast<Index>(g))) out.push_back(static_cast<Index>(g));
    }
    return out;
  }

 private:
  const brep::Face& face(Index i) const { return world_.faces()[static_cast<std::size_t>(i)]; }
  bool near(Index f, Index g) const {
    const brep::Face& a = face(f);
    const brep::Face& b = face(g);
    const double reach_m = 2.0 * std::sqrt(std::max(a.area_m2, b.area_m2)) + gap_m_ + kClosureCentroidSlack_m;
    return (b.centroid - a.centroid).norm() <= reach_m;
  }
  const brep::BRep& world_;
  double gap_m_;
  SharedEdges shared_;
  std::map<std::pair<Index, Index>, std::optional<Junction>> cache_;
};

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
  const std::vector<int> ring = hops(world, seeds, blocked, max_rings, junctions, deletionCrosses, [&](Index g, int at) {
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
std::vector<int> presenceHops(const brep::BRep& world, const change::ChangeSet& changes, const std::vector<Index>& removed,
                              const std::vector<bool>& going, Junctions& junctions) {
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
  std::vector<bool> claimed;  // indexed like W: in f(h) of a hit hypothesis
  std::vector<bool> present;  // indexed like W: in f(h) of a hypothesis that lost no face (and not claimed)
};

HitHypotheses hitHypotheses(const brep::BRep& world, const std::vector<Index>& removed, const UpdateInputs& in) {
  HitHypotheses out{{}, std::vector<bool>(world.faces().size(), false), std::vector<bool>(world.faces().size(), false)};
  for (const Hypothesis& h : in.hypotheses) {
    const brep::ObjectModel* model = in.database.find(h.model);
    if (model == nullptr) throw Error(fmt::format("hypothesis {}: model '{}' is not in the object database", h.id, h.model));
    auto faces = facesOfHypothesis(world, model->brep.transformed(h.T_world_model), in.eta);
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
  for (Index f : closure(world, seeds, closed, -1, junctions, presence)) plan.add(idOf(world, f), DeletionRule::kNeighbourClosure);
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
      if (e.id == faces[c.index].id && e.measurable >= kCompanionPixelsMin && e.missing >= kCompanionNothingShare * e.measurable)
        c.history->seen_nothing = true;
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
      if (!plan.faces.contains(faces[static_cast<std::size_t>(g)].id) && junctions.between(static_cast<Index>(u), g)) return true;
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
      const std::vector<int> presence = removed.empty() ? std::vector<int>(world.faces().size(), -1)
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

// Validated world faces that become one face, with the faces of C that explain them.
struct MergeGroup {
  std::vector<std::size_t> members;  // indices into W; the first keeps its ID
  std::vector<FaceId> partners;      // faces of C, each once
};

// Validated faces sharing a partner form a group (the view saw one surface where the world had
// several pieces); faces the plan deletes stay out.
std::vector<MergeGroup> groupByPartner(const brep::BRep& world, const change::ChangeSet& changes, const DeletionPlan& plan) {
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

// W's faces after the merges.
struct Merges {
  std::vector<brep::FaceInput> inputs;  // W's faces, a group's union in place of its first face
  std::vector<bool> keep;               // false: merged into the first face of its group
  std::vector<brep::FaceInput> split;   // further pieces of a union, faces of their own (new IDs)
  std::vector<FaceId> merged;           // the first faces of the groups
};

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
  const std::vector<brep::Polygon2> united = uniteInFrame(world, current, world_faces, current_faces, frame, old_vertices);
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

// --- Insertion and rebuilding --------------------------------------------------------------------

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

struct Rebuilt {
  brep::BRep world;
  std::vector<std::pair<FaceId, std::string>> dropped;  // added faces left out, and why
};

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

// Builds the new world: kept world faces first (merged ones in place), then split-off pieces, then
// the added faces; on a conflict the later face is left out. If a merge made a *world* face
// conflict, the merges are undone for this view (the unmerged world was valid) so that only added
// faces can be left out. Throws when a world face cannot be kept at all.
Rebuilt rebuild(const brep::BRep& world, const std::vector<brep::FaceInput>& added, double snap_tol_m,
                Merges& merges, DeletionPlan& plan) {
  const std::vector<brep::FaceInput> original = world.faceInputs();
  auto assemble = [&](bool merged) {
    std::vector<brep::FaceInput> faces;
    for (std::size_t i = 0; i < original.size(); ++i) {
      if (merges.keep[i] && !plan.faces.contains(world.faces()[i].id)) faces.push_back(merged ? merges.inputs[i] : original[i]);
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

}  // namespace

std::optional<Junction> junctionBetween(const brep::BRep& world, brep::FaceId f, brep::FaceId g, double gap_m) {
  const Index fi = world.findFace(f), gi = world.findFace(g);
  if (fi == brep::kInvalid || gi == brep::kInvalid)
    throw Error(fmt::format("junctionBetween: face {} is not in the world model", fi == brep::kInvalid ? f : g),
                ErrorCode::kInvalidArgument);
  if (fi == gi) return std::nullopt;
  Junctions junctions(world, gap_m);
  return junctions.between(fi, gi);
}

UpdateResult updateWorld(const brep::BRep& world, const UpdateInputs& in, std::map<FaceId, FaceHistory>& history_inout) {
  checkChanges(world, in.current, in.changes);
  std::map<FaceId, FaceHistory> history = history_inout;  // committed at the end, on success only
  DeletionPlan plan = planDeletions(world, in, history);
  FaceId next_id = world.nextId();
  Merges merges = mergeValidated(world, in.current, in.changes, in.params.snap_tol_m, next_id, plan);
  const std::vector<brep::FaceInput> added = addedFaces(in.current, in.changes, next_id);
  Rebuilt rebuilt = rebuild(world, added, in.params.snap_tol_m, merges, plan);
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
  if (fault::trip(fault::Site::kUpdate)) throw Error("update: injected fault after the rules ran", ErrorCode::kInvalidModel);
  history_inout = std::move(history);
  return result;
}

}  // namespace facet::update
