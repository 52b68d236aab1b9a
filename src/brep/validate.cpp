// The B-Rep's invariants, checked from scratch on the stored structure.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "facet/brep/geometry.hpp"

namespace facet::brep {

const char* toString(Violation::Kind kind) {
  switch (kind) {
    case Violation::Kind::kTwinNotMutual:
      return "twin-not-mutual";
    case Violation::Kind::kLoopNotClosed:
      return "loop-not-closed";
    case Violation::Kind::kHoleOutsideOuter:
      return "hole-outside-outer";
    case Violation::Kind::kSelfIntersection:
      return "self-intersection";
    case Violation::Kind::kVertexOffPlane:
      return "vertex-off-plane";
    case Violation::Kind::kZeroArea:
      return "zero-area";
    case Violation::Kind::kDuplicateId:
      return "duplicate-id";
    case Violation::Kind::kNonFinite:
      return "non-finite";
    case Violation::Kind::kTooFewVertices:
      return "too-few-vertices";
    case Violation::Kind::kDuplicateEdge:
      return "duplicate-edge";
  }
  return "unknown";
}

namespace {

using K = Violation::Kind;

void report(std::vector<Violation>& out, K kind, FaceId face, Index element, std::string message,
            std::optional<std::size_t> hole = std::nullopt) {
  out.push_back({kind, face, element, hole, std::move(message)});
}

FaceId faceIdOf(const BRep& b, Index face) {
  return face >= 0 && static_cast<std::size_t>(face) < b.faces().size() ? b.faces()[static_cast<std::size_t>(face)].id
                                                                        : kNoFace;
}

bool validHalfEdge(const BRep& b, Index h) { return h >= 0 && h < static_cast<Index>(b.halfedges().size()); }

// Every vertex position is finite.
void checkVertices(const BRep& b, std::vector<Violation>& out) {
  const auto nv = static_cast<Index>(b.vertices().size());
  for (Index v = 0; v < nv; ++v) {
    if (!b.vertices()[static_cast<std::size_t>(v)].position.allFinite()) {
      report(out, K::kNonFinite, kNoFace, v, fmt::format("vertex {} has a NaN or infinite coordinate", v));
    }
  }
}

// Loops close: next walks back to the first half-edge in `size` steps, prev undoes next. False when
// one does not (the geometric checks walk the loops).
bool checkLoops(const BRep& b, std::vector<Violation>& out) {
  const auto& halfedges = b.halfedges();
  const auto nv = static_cast<Index>(b.vertices().size());
  bool structure_ok = true;
  for (std::size_t l = 0; l < b.loops().size(); ++l) {
    const Loop& loop = b.loops()[l];
    const FaceId fid = faceIdOf(b, loop.face);
    if (loop.size < 3) {
      report(out, K::kTooFewVertices, fid, static_cast<Index>(l),
             fmt::format("face {}: loop {} has {} vertices, at least 3 needed", fid, l, loop.size));
    }
    Index h = loop.halfedge;
    bool closed = validHalfEdge(b, h);
    for (Index k = 0; closed && k < loop.size; ++k) {
      const HalfEdge& he = halfedges[static_cast<std::size_t>(h)];
      closed = he.loop == static_cast<Index>(l) && he.face == loop.face && validHalfEdge(b, he.next) &&
               halfedges[static_cast<std::size_t>(he.next)].prev == h && he.origin >= 0 && he.origin < nv;
      h = he.next;
    }
    if (!closed || h != loop.halfedge) {
      structure_ok = false;
      report(out, K::kLoopNotClosed, fid, static_cast<Index>(l),
             fmt::format("face {}: loop {} does not close after {} half-edges", fid, l, loop.size));
    }
  }
  return structure_ok;
}

// No directed edge appears twice, and twins are each other's reverse.
void checkHalfEdges(const BRep& b, std::vector<Violation>& out) {
  const auto& halfedges = b.halfedges();
  const auto nh = static_cast<Index>(halfedges.size());
  std::unordered_map<std::uint64_t, Index> directed;
  for (Index h = 0; h < nh; ++h) {
    const HalfEdge& he = halfedges[static_cast<std::size_t>(h)];
    const Index dest = halfedges[static_cast<std::size_t>(he.next)].origin;
    const auto key =
        (static_cast<std::uint64_t>(static_cast<std::uint32_t>(he.origin)) << 32) | static_cast<std::uint32_t>(dest);
    if (!directed.emplace(key, h).second) {
      report(out, K::kDuplicateEdge, faceIdOf(b, he.face), h,
             fmt::format("face {}: half-edge {} (vertex {} to {}) appears twice in the same direction",
                         faceIdOf(b, he.face), h, he.origin, dest));
    }
    if (he.twin == kInvalid) continue;
    const bool ok = validHalfEdge(b, he.twin) && halfedges[static_cast<std::size_t>(he.twin)].twin == h &&
                    halfedges[static_cast<std::size_t>(he.twin)].origin == dest;
    if (!ok) {
      report(out, K::kTwinNotMutual, faceIdOf(b, he.face), h,
             fmt::format("face {}: half-edge {} and its twin {} are not each other's reverse", faceIdOf(b, he.face), h,
                         he.twin));
    }
  }
}

// Every vertex of the face's loops lies on its plane.
void checkPlanarity(const BRep& b, const Face& face, std::vector<Violation>& out) {
  const double tol_m = b.params().planarity_tol_m;
  std::vector<Index> face_loops{face.outer};
  face_loops.insert(face_loops.end(), face.holes.begin(), face.holes.end());
  for (Index l : face_loops) {
    Index h = b.loops()[static_cast<std::size_t>(l)].halfedge;
    for (Index k = 0; k < b.loops()[static_cast<std::size_t>(l)].size; ++k) {
      const HalfEdge& he = b.halfedges()[static_cast<std::size_t>(h)];
      const double d = std::abs(face.plane.signedDistance(b.vertices()[static_cast<std::size_t>(he.origin)].position));
      if (!(d <= tol_m)) {
        report(out, K::kVertexOffPlane, face.id, he.origin,
               fmt::format("face {}: vertex {} lies {:.3g} m from the face plane (tolerance {:.3g} m)", face.id,
                           he.origin, d, tol_m));
      }
      h = he.next;
    }
  }
}

// The face's polygon: loops simple, holes inside the outer loop, area not below the minimum.
void checkPolygon(const BRep& b, std::size_t f, std::vector<Violation>& out) {
  const Face& face = b.faces()[f];
  const FacePolygon fp = facePolygon(b, static_cast<Index>(f));
  if (selfIntersects(fp.polygon.outer)) {
    report(out, K::kSelfIntersection, face.id, face.outer,
           fmt::format("face {}: outer loop intersects itself", face.id));
  }
  for (std::size_t h = 0; h < fp.polygon.holes.size(); ++h) {
    const Ring2& ring = fp.polygon.holes[h];
    if (selfIntersects(ring)) {
      report(out, K::kSelfIntersection, face.id, face.holes[h],
             fmt::format("face {}: hole {} intersects itself", face.id, h), h);
    }
    const bool inside =
        std::all_of(ring.begin(), ring.end(), [&](const Eigen::Vector2d& q) { return contains(fp.polygon.outer, q); });
    if (!inside) {
      report(out, K::kHoleOutsideOuter, face.id, face.holes[h],
             fmt::format("face {}: hole {} lies (partly) outside the outer loop", face.id, h), h);
    }
  }
  const double a = area(fp.polygon);
  if (!(a >= b.params().min_area_m2)) {
    report(out, K::kZeroArea, face.id, kInvalid,
           fmt::format("face {}: area {:.3g} m² is below the minimum {:.3g} m²", face.id, a, b.params().min_area_m2));
  }
}

// Every face: a finite unit plane (else nothing more is checked of it), its vertices on it, a valid
// polygon. Returns the faces' IDs.
std::vector<FaceId> checkFaces(const BRep& b, std::vector<Violation>& out) {
  std::vector<FaceId> ids;
  for (std::size_t f = 0; f < b.faces().size(); ++f) {
    const Face& face = b.faces()[f];
    ids.push_back(face.id);
    if (!face.plane.normal.allFinite() || std::abs(face.plane.normal.norm() - 1.0) > 1e-6 ||
        !std::isfinite(face.plane.offset_m)) {
      report(out, K::kNonFinite, face.id, kInvalid, fmt::format("face {}: plane is not finite or not unit", face.id));
      continue;
    }
    checkPlanarity(b, face, out);
    checkPolygon(b, f, out);
  }
  return ids;
}

// No face ID is used twice (each duplicate reported once).
void checkDuplicateIds(std::vector<FaceId> ids, std::vector<Violation>& out) {
  std::sort(ids.begin(), ids.end());
  for (std::size_t i = 1; i < ids.size(); ++i) {
    if (ids[i] == ids[i - 1] && (i == 1 || ids[i - 2] != ids[i])) {
      report(out, K::kDuplicateId, ids[i], kInvalid, fmt::format("face ID {} is used by more than one face", ids[i]));
    }
  }
}

}  // namespace

std::vector<Violation> BRep::validate() const {
  std::vector<Violation> out;
  checkVertices(*this, out);
  if (!checkLoops(*this, out)) return out;  // the geometric checks below walk the loops
  checkHalfEdges(*this, out);
  const std::vector<FaceId> ids = checkFaces(*this, out);
  checkDuplicateIds(ids, out);
  return out;
}

}  // namespace facet::brep
