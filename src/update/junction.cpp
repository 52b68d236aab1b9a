// The junction geometry: how two neighbouring faces of the world meet (convex, flat, concave,
// opposed, at a point), judged along their shared edges or, for faces the reconstruction left
// unconnected, across a gap. The deletion rules read it to decide which neighbours they may enter.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>

#include "facet/brep/geometry.hpp"
#include "facet/core/error.hpp"
#include "update/internal.hpp"

namespace facet::update::detail {
namespace {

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
std::vector<Segment3> segmentsNear(const std::vector<std::vector<Eigen::Vector3d>>& loops,
                                   const Eigen::AlignedBox3d& box, double reach_m) {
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

// How f and g meet at `c` (see Junction in update.hpp); a contact shorter than `min_length_m` is a point.
Junction junctionAt(const brep::BRep& world, Index fi, Index gi, const Contact& c, double min_length_m) {
  if (c.length_m < min_length_m) return Junction::kPoint;
  const brep::Face& f = world.faces()[static_cast<std::size_t>(fi)];
  const brep::Face& g = world.faces()[static_cast<std::size_t>(gi)];
  const double cos_ng = f.plane.normal.dot(g.plane.normal);
  if (cos_ng > std::cos(kJunctionAngle_rad)) {
    // One surface in two pieces (a dropout line, a curved surface's facets) if the planes agree.
    const double offset =
        std::max(std::abs(f.plane.signedDistance(g.centroid)), std::abs(g.plane.signedDistance(f.centroid)));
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

}  // namespace

Junctions::Junctions(const brep::BRep& world, double gap_m)
    : world_(world), gap_m_(gap_m), shared_(sharedEdges(world)) {}

std::optional<Junction> Junctions::between(Index f, Index g) {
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

std::vector<Index> Junctions::candidates(Index f) const {
  std::vector<Index> out(world_.adjacency()[static_cast<std::size_t>(f)].begin(),
                         world_.adjacency()[static_cast<std::size_t>(f)].end());
  if (gap_m_ <= 0) return out;
  for (std::size_t g = 0; g < world_.faces().size(); ++g) {
    if (static_cast<Index>(g) != f && near(f, static_cast<Index>(g))) out.push_back(static_cast<Index>(g));
  }
  return out;
}

bool Junctions::near(Index f, Index g) const {
  const brep::Face& a = face(f);
  const brep::Face& b = face(g);
  const double reach_m = 2.0 * std::sqrt(std::max(a.area_m2, b.area_m2)) + gap_m_ + kClosureCentroidSlack_m;
  return (b.centroid - a.centroid).norm() <= reach_m;
}

}  // namespace facet::update::detail

namespace facet::update {

const char* toString(Junction j) {
  switch (j) {
    case Junction::kConvex:
      return "convex";
    case Junction::kFlat:
      return "flat";
    case Junction::kConcave:
      return "concave";
    case Junction::kPoint:
      return "point";
    case Junction::kOpposed:
      return "opposed";
    case Junction::kOther:
      return "other";
  }
  return "unknown";
}

std::optional<Junction> junctionBetween(const brep::BRep& world, brep::FaceId f, brep::FaceId g, double gap_m) {
  const brep::Index fi = world.findFace(f), gi = world.findFace(g);
  if (fi == brep::kInvalid || gi == brep::kInvalid)
    throw Error(fmt::format("junctionBetween: face {} is not in the world model", fi == brep::kInvalid ? f : g),
                ErrorCode::kInvalidArgument);
  if (fi == gi) return std::nullopt;
  detail::Junctions junctions(world, gap_m);
  return junctions.between(fi, gi);
}

}  // namespace facet::update
