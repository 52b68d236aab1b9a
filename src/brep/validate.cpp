// The B-Rep's invariants, checked from scratch on the stored structure.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "facet/brep/geometry.hpp"

namespace facet::brep {

const char* toString(Violation::Kind kind) {
  switch (kind) {
    case Violation::Kind::kTwinNotMutual: return "twin-not-mutual";
    case Violation::Kind::kLoopNotClosed: return "loop-not-closed";
    case Violation::Kind::kHoleOutsideOuter: return "hole-outside-outer";
    case Violation::Kind::kSelfIntersection: return "self-intersection";
    case Violation::Kind::kVertexOffPlane: return "vertex-off-plane";
    case Violation::Kind::kZeroArea: return "zero-area";
    case Violation::Kind::kDuplicateId: return "duplicate-id";
    case Violation::Kind::kNonFinite: return "non-finite";
    case Violation::Kind::kTooFewVertices: return "too-few-vertices";
    case Violation::Kind::kDuplicateEdge: return "duplicate-edge";
  }
  return "unknown";
}

std::vector<Violation> BRep::validate() const {
  using K = Violation::Kind;
  std::vector<Violation> out;
  auto report = [&](K kind, FaceId face, Index element, std::string message,
                    std::optional<std::size_t> hole = std::nullopt) {
    out.push_back({kind, face, element, hole, std::move(message)});
  };
  auto faceIdOf = [&](Index face) {
    return face >= 0 && static_cast<std::size_t>(face) < faces_.size() ? faces_[static_cast<std::size_t>(face)].id
                                                                        : kNoFace;
  };
  const auto nh = static_cast<Index>(halfedges_.size());
  const auto nv = static_cast<Index>(vertices_.size());
  auto validHe = [&](Index h) { return h >= 0 && h < nh; };

  for (Index v = 0; v < nv; ++v) {
    if (!vertices_[static_cast<std::size_t>(v)].position.allFinite()) {
      report(K::kNonFinite, kNoFace, v, fmt::format("vertex {} has a NaN or infinite coordinate", v));
    }
  }

  // Loops close: next walks back to the first half-edge in `size` steps, prev undoes next.
  bool structure_ok = true;
  for (std::size_t l = 0; l < loops_.size(); ++l) {
    const Loop& loop = loops_[l];
    const FaceId fid = faceIdOf(loop.face);
    if (loop.size < 3) {
      report(K::kTooFewVertices, fid, static_cast<Index>(l),
             fmt::format("face {}: loop {} has {} vertices, at least 3 needed", fid, l, loop.size));
    }
    Index h = loop.halfedge;
    bool closed = validHe(h);
    for (Index k = 0; closed && k < loop.size; ++k) {
      const HalfEdge& he = halfedges_[static_cast<std::size_t>(h)];
      closed = he.loop == static_cast<Index>(l) && he.face == loop.face && validHe(he.next) &&
               halfedges_[static_cast<std::size_t>(he.next)].prev == h && he.origin >= 0 && he.origin < nv;
      h = he.next;
    }
    if (!closed || h != loop.halfedge) {
      structure_ok = false;
      report(K::kLoopNotClosed, fid, static_cast<Index>(l),
             fmt::format("face {}: loop {} does not close after {} half-edges", fid, l, loop.size));
    }
  }
  if (!structure_ok) return out;  // the geometric checks below walk the loops

  std::unordered_map<std::uint64_t, Index> directed;
  for (Index h = 0; h < nh; ++h) {
    const HalfEdge& he = halfedges_[static_cast<std::size_t>(h)];
    const Index dest = halfedges_[static_cast<std::size_t>(he.next)].origin;
    const auto key = (static_cast<std::uint64_t>(static_cast<std::uint32_t>(he.origin)) << 32) |
                     static_cast<std::uint32_t>(dest);
    if (!directed.emplace(key, h).second) {
      report(K::kDuplicateEdge, faceIdOf(he.face), h,
             fmt::format("face {}: half-edge {} (vertex {} to {}) appears twice in the same direction",
                         faceIdOf(he.face), h, he.origin, dest));
    }
    if (he.twin == kInvalid) continue;
    const bool ok = validHe(he.twin) && halfedges_[static_cast<std::size_t>(he.twin)].twin == h &&
                    halfedges_[static_cast<std::size_t>(he.twin)].origin == dest;
    if (!ok) {
      report(K::kTwinNotMutual, faceIdOf(he.face), h,
             fmt::format("face {}: half-edge {} and its twin {} are not each other's reverse", faceIdOf(he.face), h,
                         he.twin));
    }
  }

  std::vector<FaceId> ids;
  for (std::size_t f = 0; f < faces_.size(); ++f) {
    const Face& face = faces_[f];
    ids.push_back(face.id);
    if (!face.plane.normal.allFinite() || std::abs(face.plane.normal.norm() - 1.0) > 1e-6 ||
        !std::isfinite(face.plane.offset_m)) {
      report(K::kNonFinite, face.id, kInvalid, fmt::format("face {}: plane is not finite or not unit", face.id));
      continue;
    }
    std::vector<Index> face_loops{face.outer};
    face_loops.insert(face_loops.end(), face.holes.begin(), face.holes.end());
    for (Index l : face_loops) {
      Index h = loops_[static_cast<std::size_t>(l)].halfedge;
      for (Index k = 0; k < loops_[static_cast<std::size_t>(l)].size; ++k) {
        const HalfEdge& he = halfedges_[static_cast<std::size_t>(h)];
        const double d = std::abs(face.plane.signedDistance(vertices_[static_cast<std::size_t>(he.origin)].position));
        if (!(d <= params_.planarity_tol_m)) {
          report(K::kVertexOffPlane, face.id, he.origin,
                 fmt::format("face {}: vertex {} lies {:.3g} m from the face plane (tolerance {:.3g} m)", face.id,
                             he.origin, d, params_.planarity_tol_m));
        }
        h = he.next;
      }
    }
    const FacePolygon fp = facePolygon(*this, static_cast<Index>(f));
    if (selfIntersects(fp.polygon.outer)) {
      report(K::kSelfIntersection, face.id, face.outer, fmt::format("face {}: outer loop intersects itself", face.id));
    }
    for (std::size_t h = 0; h < fp.polygon.holes.size(); ++h) {
      const Ring2& ring = fp.polygon.holes[h];
      if (selfIntersects(ring)) {
        report(K::kSelfIntersection, face.id, face.holes[h],
               fmt::format("face {}: hole {} intersects itself", face.id, h), h);
      }
      const bool inside = std::all_of(ring.begin(), ring.end(), [&](const Eigen::Vector2d& q) {
        return contains(fp.polygon.outer, q);
      });
      if (!inside) {
        report(K::kHoleOutsideOuter, face.id, face.holes[h],
               fmt::format("face {}: hole {} lies (partly) outside the outer loop", face.id, h), h);
      }
    }
    const double a = area(fp.polygon);
    if (!(a >= params_.min_area_m2)) {
      report(K::kZeroArea, face.id, kInvalid,
             fmt::format("face {}: area {:.3g} m² is below the minimum {:.3g} m²", face.id, a, params_.min_area_m2));
    }
  }
  std::sort(ids.begin(), ids.end());
  for (std::size_t i = 1; i < ids.size(); ++i) {
    if (ids[i] == ids[i - 1] && (i == 1 || ids[i - 2] != ids[i])) {
      report(K::kDuplicateId, ids[i], kInvalid, fmt::format("face ID {} is used by more than one face", ids[i]));
    }
  }
  return out;
}

}  // namespace facet::brep
