// Construction of a B-Rep from planar polygons: check each face, weld near-coincident points,
// split edges at T-junctions, then pair half-edges by their end vertices.
#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <iterator>
#include <unordered_map>
#include <unordered_set>

#include "brep/internal.hpp"
#include "facet/brep/geometry.hpp"
#include "facet/core/error.hpp"

namespace facet::brep {
namespace {

std::string faceName(const FaceInput& in, std::size_t i) {
  return in.id ? fmt::format("face {} (input #{})", *in.id, i) : fmt::format("face input #{}", i);
}

// "outer loop" or "hole k" (k indexes the FaceInput's holes).
std::string loopName(std::optional<std::size_t> hole) { return hole ? fmt::format("hole {}", *hole) : "outer loop"; }
// The hole of loop l of a face, whose loops are the outer one and then the holes.
std::optional<std::size_t> holeOfLoop(std::size_t l) {
  return l == 0 ? std::nullopt : std::optional<std::size_t>(l - 1);
}

// An error about one face (its ID where it has one), or about one of its holes when `hole` is given.
Error faceError(const std::string& what, std::optional<FaceId> face, std::optional<std::size_t> hole = std::nullopt) {
  return Error(what, hole ? ErrorCode::kInvalidHole : ErrorCode::kInvalidFace, {.face = face, .hole = hole});
}

// Coordinates are metres in a robot's world: beyond ±10 km a model is corrupt, and the welder's grid
// cells and Clipper's fixed-point coordinates would overflow.
constexpr double kMaxCoordinate_m = 1e4;
bool finite(const Eigen::Vector3d& p) { return p.allFinite() && p.cwiseAbs().maxCoeff() <= kMaxCoordinate_m; }

// Welding and T-junction splits can fold a loop that was simple on its own: the result is checked.
// The first violation is reported as a problem of its face or hole where it names one face.
BRep validated(BRep b) {
  const auto violations = b.validate();
  if (!violations.empty()) {
    const Violation& v = violations.front();
    const std::string what = fmt::format("{} (after welding shared vertices and splitting T-junctions)", v.message);
    if (v.face == kNoFace || v.kind == Violation::Kind::kDuplicateId) {
      throw Error(what, ErrorCode::kInvalidModel,
                  {.face = v.face == kNoFace ? std::nullopt : std::optional<FaceId>(v.face)});
    }
    throw faceError(what, v.face, v.hole);
  }
  return b;
}

void checkParams(const BuildParams& p) {
  auto check = [](double v, double hi, const char* name) {
    if (!std::isfinite(v) || v < 0 || v > hi) {
      throw Error(fmt::format("BuildParams: {} = {} is outside [0, {}]", name, v, hi));
    }
  };
  check(p.snap_tol_m, 0.1, "snap_tol_m");
  if (p.snap_tol_m > 0 && p.snap_tol_m < 1e-9) {
    throw Error(fmt::format("BuildParams: snap_tol_m = {} is below 1e-9 m (use 0 to turn snapping off)", p.snap_tol_m));
  }
  check(p.planarity_tol_m, 1.0, "planarity_tol_m");
  check(p.min_area_m2, 1e6, "min_area_m2");
}

// Drops a repeated closing point and consecutive duplicates.
std::vector<Eigen::Vector3d> cleanLoop(const std::vector<Eigen::Vector3d>& loop, double tol) {
  std::vector<Eigen::Vector3d> out;
  out.reserve(loop.size());
  for (const auto& p : loop) {
    if (out.empty() || (p - out.back()).norm() > tol) out.push_back(p);
  }
  while (out.size() > 1 && (out.front() - out.back()).norm() <= tol) out.pop_back();
  return out;
}

// Checks one face and returns its plane and loops oriented (outer counter-clockwise about the
// normal, holes clockwise). Throws with the face's name on the first problem.
struct CheckedFace {
  Plane plane;
  std::vector<std::vector<Eigen::Vector3d>> loops;  // [0] outer, then holes
};

CheckedFace checkFace(const FaceInput& in, std::size_t index, const BuildParams& params) {
  const std::string name = faceName(in, index);
  auto check_loop = [&](const std::vector<Eigen::Vector3d>& loop, std::optional<std::size_t> hole) {
    const std::string what = loopName(hole);
    for (const auto& p : loop) {
      if (!finite(p)) {
        throw faceError(
            fmt::format("{}: {} has a NaN, infinite or out-of-range (beyond ±10 km) coordinate", name, what), in.id,
            hole);
      }
    }
    auto cleaned = cleanLoop(loop, 0.0);
    if (cleaned.size() < 3) {
      throw faceError(fmt::format("{}: {} has {} distinct vertices, at least 3 needed", name, what, cleaned.size()),
                      in.id, hole);
    }
    return cleaned;
  };
  CheckedFace out;
  out.loops.push_back(check_loop(in.outer, std::nullopt));
  for (std::size_t h = 0; h < in.holes.size(); ++h) out.loops.push_back(check_loop(in.holes[h], h));

  if (in.plane) {
    out.plane = *in.plane;
    if (!out.plane.normal.allFinite() || !std::isfinite(out.plane.offset_m) || out.plane.normal.norm() < 1e-9) {
      throw faceError(fmt::format("{}: plane is not finite or has a zero normal", name), in.id);
    }
    // Renormalise only when needed, so a stored plane reads back bit for bit.
    if (std::abs(out.plane.normal.norm() - 1.0) > 1e-12) out.plane.normal.normalize();
  } else {
    const Eigen::Vector3d n = newellNormal(out.loops[0]);
    if (n.isZero()) throw faceError(fmt::format("{}: outer loop is degenerate (zero area)", name), in.id);
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& p : out.loops[0]) mean += p;
    mean /= static_cast<double>(out.loops[0].size());
    out.plane = {n, n.dot(mean)};
  }
  for (std::size_t l = 0; l < out.loops.size(); ++l) {
    for (const auto& p : out.loops[l]) {
      const double d = std::abs(out.plane.signedDistance(p));
      if (d > params.planarity_tol_m) {
        throw faceError(fmt::format("{}: {} is not planar: a vertex lies {:.3g} m from the plane (tolerance {:.3g} m)",
                                    name, loopName(holeOfLoop(l)), d, params.planarity_tol_m),
                        in.id, holeOfLoop(l));
      }
    }
  }
  const PlaneFrame frame = PlaneFrame::of(out.plane, out.loops[0].front());
  Polygon2 polygon;
  for (std::size_t l = 0; l < out.loops.size(); ++l) {
    Ring2 ring;
    for (const auto& p : out.loops[l]) ring.push_back(frame.toPlane(p));
    const bool ccw = signedArea(ring) > 0;
    if ((l == 0) != ccw) {
      std::reverse(out.loops[l].begin(), out.loops[l].end());
      std::reverse(ring.begin(), ring.end());
    }
    if (selfIntersects(ring)) {
      throw faceError(fmt::format("{}: {} intersects itself", name, loopName(holeOfLoop(l))), in.id, holeOfLoop(l));
    }
    if (l == 0) {
      polygon.outer = std::move(ring);
    } else {
      for (const auto& q : ring) {
        if (!contains(polygon.outer, q)) {
          throw faceError(fmt::format("{}: hole {} lies (partly) outside the outer loop", name, l - 1), in.id, l - 1);
        }
      }
      polygon.holes.push_back(std::move(ring));
    }
  }
  if (area(polygon) < params.min_area_m2) {
    throw faceError(
        fmt::format("{}: area {:.3g} m² is below the minimum {:.3g} m²", name, area(polygon), params.min_area_m2),
        in.id);
  }
  return out;
}

std::uint64_t edgeKey(Index a, Index b) {
  return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(a)) << 32) | static_cast<std::uint32_t>(b);
}

// Welds points closer than tol into shared vertices, using a hash grid of cell size tol.
class Welder {
 public:
  explicit Welder(double tol) : tol_(tol), inv_cell_(tol > 0 ? 1.0 / tol : 0.0) {}

  Index add(const Eigen::Vector3d& p) {
    if (tol_ <= 0) {
      vertices_.push_back(p);
      return static_cast<Index>(vertices_.size() - 1);
    }
    const Cell c = cell(p);
    for (int dx = -1; dx <= 1; ++dx) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dz = -1; dz <= 1; ++dz) {
          auto it = grid_.find(key(c + Cell(dx, dy, dz)));
          if (it == grid_.end()) continue;
          for (Index v : it->second) {
            if ((vertices_[static_cast<std::size_t>(v)] - p).norm() <= tol_) return v;
          }
        }
      }
    }
    vertices_.push_back(p);
    const auto v = static_cast<Index>(vertices_.size() - 1);
    grid_[key(c)].push_back(v);
    return v;
  }

  std::vector<Eigen::Vector3d>& vertices() { return vertices_; }

 private:
  using Cell = Eigen::Matrix<std::int64_t, 3, 1>;
  // 64-bit cells: coordinates up to ±10 km over a 1e-9 m tolerance stay far inside the range.
  Cell cell(const Eigen::Vector3d& p) const { return (p * inv_cell_).array().floor().cast<std::int64_t>().matrix(); }
  static std::uint64_t key(const Cell& c) {  // cells whose keys collide share a bucket; add() checks distances
    return (static_cast<std::uint64_t>(c.x()) & 0x1FFFFFu) << 42 |
           (static_cast<std::uint64_t>(c.y()) & 0x1FFFFFu) << 21 | (static_cast<std::uint64_t>(c.z()) & 0x1FFFFFu);
  }
  double tol_;
  double inv_cell_;
  std::vector<Eigen::Vector3d> vertices_;
  std::unordered_map<std::uint64_t, std::vector<Index>> grid_;
};

// Inserts into each loop edge the vertices lying on it (T-junctions), so that the neighbouring
// face's shorter edges find twins. Vertices are searched by x through a sorted index.
void splitTJunctions(const std::vector<Eigen::Vector3d>& vertices, std::vector<std::vector<Index>>& loops, double tol) {
  if (tol <= 0) return;
  std::vector<Index> by_x(vertices.size());
  for (std::size_t i = 0; i < by_x.size(); ++i) by_x[i] = static_cast<Index>(i);
  std::sort(by_x.begin(), by_x.end(), [&](Index a, Index b) {
    return vertices[static_cast<std::size_t>(a)].x() < vertices[static_cast<std::size_t>(b)].x();
  });
  std::vector<std::pair<double, Index>> hits;
  for (auto& loop : loops) {
    std::vector<Index> out;
    out.reserve(loop.size());
    for (std::size_t i = 0; i < loop.size(); ++i) {
      const Index ia = loop[i];
      const Index ib = loop[(i + 1) % loop.size()];
      const Eigen::Vector3d& a = vertices[static_cast<std::size_t>(ia)];
      const Eigen::Vector3d& b = vertices[static_cast<std::size_t>(ib)];
      out.push_back(ia);
      const Eigen::Vector3d ab = b - a;
      const double len2 = ab.squaredNorm();
      if (len2 <= 0) continue;
      const double lo = std::min(a.x(), b.x()) - tol;
      const double hi = std::max(a.x(), b.x()) + tol;
      auto first = std::lower_bound(by_x.begin(), by_x.end(), lo,
                                    [&](Index v, double x) { return vertices[static_cast<std::size_t>(v)].x() < x; });
      hits.clear();
      for (auto it = first; it != by_x.end() && vertices[static_cast<std::size_t>(*it)].x() <= hi; ++it) {
        const Index v = *it;
        if (v == ia || v == ib) continue;
        const Eigen::Vector3d& p = vertices[static_cast<std::size_t>(v)];
        const double t = (p - a).dot(ab) / len2;
        if (t <= 0 || t >= 1) continue;
        if ((a + t * ab - p).norm() <= tol) hits.emplace_back(t, v);
      }
      std::sort(hits.begin(), hits.end());
      for (const auto& hit : hits) out.push_back(hit.second);
    }
    loop = std::move(out);
  }
}

}  // namespace

BRep BRepAccess::assemble(std::vector<Eigen::Vector3d> vertices, const std::vector<FaceRecord>& records,
                          const BuildParams& params, std::vector<std::size_t>* conflicts) {
  BRep b;
  b.params_ = params;
  b.vertices_.resize(vertices.size());
  for (std::size_t i = 0; i < vertices.size(); ++i) b.vertices_[i].position = vertices[i];

  std::unordered_map<std::uint64_t, Index> directed;
  for (std::size_t f = 0; f < records.size(); ++f) {
    const FaceRecord& rec = records[f];
    Face face;
    face.id = *rec.attributes.id;
    face.plane = rec.plane;
    face.support = rec.attributes.support;
    face.working_surface = rec.attributes.working_surface;
    face.hypothesis = rec.attributes.hypothesis;
    for (std::size_t l = 0; l < rec.loops.size(); ++l) {
      const auto& ids = rec.loops[l];
      if (ids.size() < 3) {
        throw faceError(fmt::format("face {}: {} has {} vertices after snapping, at least 3 needed", face.id,
                                    loopName(holeOfLoop(l)), ids.size()),
                        face.id, holeOfLoop(l));
      }
      const auto loop_index = static_cast<Index>(b.loops_.size());
      const auto first = static_cast<Index>(b.halfedges_.size());
      const auto n = static_cast<Index>(ids.size());
      b.loops_.push_back({first, static_cast<Index>(f), n, l > 0});
      for (Index k = 0; k < n; ++k) {
        HalfEdge he;
        he.origin = ids[static_cast<std::size_t>(k)];
        he.next = first + (k + 1) % n;
        he.prev = first + (k + n - 1) % n;
        he.face = static_cast<Index>(f);
        he.loop = loop_index;
        const Index dest = ids[static_cast<std::size_t>((k + 1) % n)];
        const auto [it, inserted] = directed.emplace(edgeKey(he.origin, dest), first + k);
        if (!inserted && conflicts != nullptr) {
          if (conflicts->empty() || conflicts->back() != f) conflicts->push_back(f);
        } else if (!inserted) {
          const Index other_face = b.halfedges_[static_cast<std::size_t>(it->second)].face;
          const FaceId other_id =
              other_face == static_cast<Index>(f) ? face.id : b.faces_[static_cast<std::size_t>(other_face)].id;
          throw faceError(
              fmt::format("face {}: edge between vertices {} and {} is used in the same direction by face {} too "
                          "(their normals disagree, or the surface is not a manifold there)",
                          face.id, he.origin, dest, other_id),
              face.id);
        }
        b.vertices_[static_cast<std::size_t>(he.origin)].halfedge = first + k;
        b.halfedges_.push_back(he);
      }
      if (l == 0) {
        face.outer = loop_index;
      } else {
        face.holes.push_back(loop_index);
      }
    }
    b.faces_.push_back(std::move(face));
  }
  for (std::size_t h = 0; h < b.halfedges_.size(); ++h) {
    HalfEdge& he = b.halfedges_[h];
    const Index dest = b.halfedges_[static_cast<std::size_t>(he.next)].origin;
    auto it = directed.find(edgeKey(dest, he.origin));
    he.twin = it == directed.end() ? kInvalid : it->second;
  }
  b.finish();
  return b;
}

void BRep::finish() {
  static std::atomic<std::uint64_t> next_revision{1};
  revision_ = next_revision.fetch_add(1, std::memory_order_relaxed);
  for (std::size_t f = 0; f < faces_.size(); ++f) {
    const FacePolygon fp = facePolygon(*this, static_cast<Index>(f));
    faces_[f].area_m2 = area(fp.polygon);
    faces_[f].centroid = fp.frame.toWorld(centroid(fp.polygon));
  }
  id_index_.clear();
  id_index_.reserve(faces_.size());
  for (std::size_t f = 0; f < faces_.size(); ++f) id_index_.emplace_back(faces_[f].id, static_cast<Index>(f));
  std::sort(id_index_.begin(), id_index_.end());
  adjacency_.assign(faces_.size(), {});
  for (const HalfEdge& he : halfedges_) {
    if (he.twin == kInvalid) continue;
    const Index other = halfedges_[static_cast<std::size_t>(he.twin)].face;
    if (other != he.face) adjacency_[static_cast<std::size_t>(he.face)].push_back(other);
  }
  for (auto& list : adjacency_) {
    std::sort(list.begin(), list.end());
    list.erase(std::unique(list.begin(), list.end()), list.end());
  }
}

namespace {

// IDs: keep the given ones (refusing duplicates), number the rest after the largest. With `dropped`, a
// face left without a free ID is left out and listed there instead of throwing.
void assignIds(std::vector<FaceRecord>& records, std::vector<std::pair<FaceId, std::string>>* dropped = nullptr) {
  std::vector<FaceId> ids;
  for (const auto& r : records) {
    if (r.attributes.id) {
      if (*r.attributes.id == kNoFace) throw Error(fmt::format("face ID {} is reserved for \"no face\"", kNoFace));
      ids.push_back(*r.attributes.id);
    }
  }
  std::sort(ids.begin(), ids.end());
  const auto dup = std::adjacent_find(ids.begin(), ids.end());
  // Not one face's problem: the input names two faces alike.
  if (dup != ids.end()) {
    throw Error(fmt::format("face ID {} is used by more than one face", *dup), ErrorCode::kInvalidArgument,
                {.face = *dup});
  }
  FaceId next = ids.empty() ? 0 : ids.back() + 1;  // at most kNoFace: the largest given ID is below it
  for (auto it = records.begin(); it != records.end();) {
    if (!it->attributes.id) {
      if (next == kNoFace) {
        std::string why = fmt::format("no face ID is left to assign: IDs up to {} are taken", kNoFace - 1);
        if (dropped == nullptr) throw Error(why);
        dropped->emplace_back(kNoFace, std::move(why));
        it = records.erase(it);
        continue;
      }
      it->attributes.id = next++;
    }
    ++it;
  }
}

}  // namespace

namespace {

// Checks every face, settles the IDs, then welds; with `dropped`, refused faces, and faces whose ID is
// reserved or already taken by an earlier face, are left out and listed instead of throwing.
std::pair<std::vector<FaceRecord>, std::vector<Eigen::Vector3d>> weld(
    const std::vector<FaceInput>& faces, const BuildParams& params,
    std::vector<std::pair<FaceId, std::string>>* dropped) {
  std::vector<FaceRecord> records;
  records.reserve(faces.size());
  std::unordered_set<FaceId> kept_ids;  // dropping only: given IDs of the faces kept so far
  for (std::size_t i = 0; i < faces.size(); ++i) {
    CheckedFace checked;
    try {
      checked = checkFace(faces[i], i, params);
    } catch (const Error& e) {
      if (dropped == nullptr) throw;
      dropped->emplace_back(faces[i].id.value_or(kNoFace), e.what());
      continue;
    }
    if (dropped != nullptr && faces[i].id) {
      const FaceId id = *faces[i].id;
      if (id == kNoFace) {
        dropped->emplace_back(id, fmt::format("{}: face ID {} is reserved for \"no face\"", faceName(faces[i], i), id));
        continue;
      }
      if (!kept_ids.insert(id).second) {
        dropped->emplace_back(id, fmt::format("{}: face ID {} is used by an earlier face", faceName(faces[i], i), id));
        continue;
      }
    }
    FaceRecord rec;
    rec.attributes = faces[i];
    rec.plane = checked.plane;
    // The checked (cleaned, oriented) loops wait in outer/holes until the IDs are settled.
    rec.attributes.outer = std::move(checked.loops.front());
    rec.attributes.holes.assign(std::make_move_iterator(checked.loops.begin() + 1),
                                std::make_move_iterator(checked.loops.end()));
    records.push_back(std::move(rec));
  }
  assignIds(records, dropped);
  Welder welder(params.snap_tol_m);
  for (auto& rec : records) {
    auto add_loop = [&](const std::vector<Eigen::Vector3d>& loop) {
      std::vector<Index> ids;
      for (const auto& p : loop) {
        const Index v = welder.add(p);
        if (ids.empty() || ids.back() != v) ids.push_back(v);
      }
      while (ids.size() > 1 && ids.front() == ids.back()) ids.pop_back();
      rec.loops.push_back(std::move(ids));
    };
    add_loop(rec.attributes.outer);
    for (const auto& hole : rec.attributes.holes) add_loop(hole);
    rec.attributes.outer.clear();
    rec.attributes.holes.clear();
  }
  std::vector<std::vector<Index>> flat;
  for (auto& r : records) flat.insert(flat.end(), r.loops.begin(), r.loops.end());
  splitTJunctions(welder.vertices(), flat, params.snap_tol_m);
  std::size_t k = 0;
  for (auto& r : records) {
    for (auto& loop : r.loops) loop = std::move(flat[k++]);
  }
  return {std::move(records), std::move(welder.vertices())};
}

}  // namespace

BRep BRep::build(const std::vector<FaceInput>& faces, const BuildParams& params) {
  checkParams(params);
  auto [records, vertices] = weld(faces, params, nullptr);
  return validated(BRepAccess::assemble(std::move(vertices), records, params));
}

BRep BRep::buildDroppingConflicts(const std::vector<FaceInput>& faces, const BuildParams& params,
                                  std::vector<std::pair<FaceId, std::string>>& dropped) {
  checkParams(params);
  auto [records, vertices] = weld(faces, params, &dropped);
  for (;;) {
    // Loops that snapping collapsed below 3 vertices, and faces that conflict, leave one by one.
    std::vector<std::size_t> conflicts;
    for (std::size_t f = 0; f < records.size(); ++f) {
      for (const auto& loop : records[f].loops) {
        if (loop.size() < 3 && (conflicts.empty() || conflicts.back() != f)) conflicts.push_back(f);
      }
    }
    std::string reason = "a loop collapsed when snapping to its neighbours";
    BRep b;
    if (conflicts.empty()) {
      b = BRepAccess::assemble(vertices, records, params, &conflicts);
      reason = "overlaps an earlier face (runs a shared edge the same way)";
    }
    if (conflicts.empty()) {
      // Snapping to the neighbours can still fold a loop: such faces leave too.
      const auto violations = b.validate();
      if (violations.empty()) return b;
      reason = violations.front().message;
      for (const auto& v : violations) {
        for (std::size_t f = 0; f < records.size(); ++f) {
          if (*records[f].attributes.id == v.face) conflicts.push_back(f);
        }
      }
      std::sort(conflicts.begin(), conflicts.end());
      conflicts.erase(std::unique(conflicts.begin(), conflicts.end()), conflicts.end());
      if (conflicts.empty()) {
        // A violation that names no face: the last face leaves (earlier faces win) until it is gone.
        if (records.empty()) return BRepAccess::assemble({}, {}, params);
        conflicts.push_back(records.size() - 1);
      }
    }
    for (auto it = conflicts.rbegin(); it != conflicts.rend(); ++it) {
      dropped.emplace_back(*records[*it].attributes.id, reason);
      records.erase(records.begin() + static_cast<std::ptrdiff_t>(*it));
    }
  }
}

BRep BRep::buildIndexed(const std::vector<Eigen::Vector3d>& vertices, const std::vector<IndexedFace>& faces,
                        const BuildParams& params) {
  checkParams(params);
  for (std::size_t v = 0; v < vertices.size(); ++v) {
    if (!finite(vertices[v])) {
      throw Error(fmt::format("vertex {} has a NaN, infinite or out-of-range (beyond ±10 km) coordinate", v),
                  ErrorCode::kInvalidArgument, {.element = static_cast<std::int64_t>(v)});
    }
  }
  std::vector<FaceRecord> records;
  records.reserve(faces.size());
  for (std::size_t i = 0; i < faces.size(); ++i) {
    const IndexedFace& in = faces[i];
    FaceInput geometry = in.attributes;
    auto resolve = [&](const std::vector<Index>& ids, std::optional<std::size_t> hole) {
      std::vector<Index> sorted = ids;
      std::sort(sorted.begin(), sorted.end());
      if (const auto twice = std::adjacent_find(sorted.begin(), sorted.end()); twice != sorted.end()) {
        throw faceError(fmt::format("{}: a loop visits vertex {} twice", faceName(in.attributes, i), *twice),
                        in.attributes.id, hole);
      }
      std::vector<Eigen::Vector3d> pts;
      for (Index v : ids) {
        if (v < 0 || static_cast<std::size_t>(v) >= vertices.size()) {
          throw faceError(
              fmt::format("{}: vertex index {} out of range (0..{})", faceName(in.attributes, i), v, vertices.size()),
              in.attributes.id, hole);
        }
        pts.push_back(vertices[static_cast<std::size_t>(v)]);
      }
      return pts;
    };
    geometry.outer = resolve(in.outer, std::nullopt);
    geometry.holes.clear();
    for (std::size_t h = 0; h < in.holes.size(); ++h) geometry.holes.push_back(resolve(in.holes[h], h));
    CheckedFace checked = checkFace(geometry, i, params);
    FaceRecord rec;
    rec.attributes = in.attributes;
    rec.plane = checked.plane;
    // checkFace may have reversed a loop; follow it with the indices.
    rec.loops.push_back(in.outer);
    for (const auto& h : in.holes) rec.loops.push_back(h);
    for (std::size_t l = 0; l < rec.loops.size(); ++l) {
      if (vertices[static_cast<std::size_t>(rec.loops[l].front())] != checked.loops[l].front() ||
          (rec.loops[l].size() > 1 && vertices[static_cast<std::size_t>(rec.loops[l][1])] != checked.loops[l][1])) {
        std::reverse(rec.loops[l].begin(), rec.loops[l].end());
      }
    }
    records.push_back(std::move(rec));
  }
  assignIds(records);
  return validated(BRepAccess::assemble(vertices, records, params));
}

}  // namespace facet::brep
