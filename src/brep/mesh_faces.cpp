// Planar faces from an oriented closed triangle mesh: neighbouring triangles in one plane grown into
// regions, each region's border chained into loops, the vertices on straight seams dropped, and the
// B-Rep built from shared vertex indices.
#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>
#include <string>
#include <tuple>
#include <utility>

#include "brep/mesh_internal.hpp"
#include "facet/brep/geometry.hpp"
#include "facet/core/error.hpp"

namespace facet::brep::detail {
namespace {

const Eigen::Vector3d& at(const TriMesh& mesh, Index v) { return mesh.positions[static_cast<std::size_t>(v)]; }

std::string point(const Eigen::Vector3d& p) { return fmt::format("({:.6g}, {:.6g}, {:.6g})", p.x(), p.y(), p.z()); }

using Loops = std::vector<std::vector<Index>>;  // vertex indices, in the direction of the region's triangles

struct Regions {
  std::vector<Index> of;                // per triangle, its region
  std::vector<Eigen::Vector3d> normal;  // per region, its seed triangle's normal
  std::vector<double> area_m2;          // per region, the area of its triangles
  std::size_t size() const { return normal.size(); }
};

// Region growing over edge adjacency, seeds from the largest triangle down: a neighbour joins when its
// normal is within angle_tol_rad of the seed's and its corners lie within distance_tol_m of the seed's
// plane. Comparing with the seed, not with the last triangle added, keeps a finely tessellated curve
// from creeping into one face.
Regions growRegions(const TriMesh& mesh, const Adjacency& adjacency, const MeshImportParams& params) {
  const std::size_t n = mesh.triangles.size();
  std::vector<Eigen::Vector3d> normals(n);
  std::vector<double> areas(n);
  for (std::size_t t = 0; t < n; ++t) {
    const Triangle& tri = mesh.triangles[t];
    const Eigen::Vector3d cross = (at(mesh, tri[1]) - at(mesh, tri[0])).cross(at(mesh, tri[2]) - at(mesh, tri[0]));
    areas[t] = 0.5 * cross.norm();
    normals[t] = cross.normalized();
  }
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) { return areas[x] > areas[y]; });
  Regions regions;
  regions.of.assign(n, kInvalid);
  const double cos_tol = std::cos(params.angle_tol_rad);
  std::vector<std::size_t> queue;
  for (std::size_t seed : order) {
    if (regions.of[seed] != kInvalid) continue;
    const auto id = static_cast<Index>(regions.size());
    const Eigen::Vector3d ns = normals[seed];
    const Eigen::Vector3d p0 = at(mesh, mesh.triangles[seed][0]);  // on the seed's plane
    regions.of[seed] = id;
    double total_m2 = 0;
    queue.assign(1, seed);
    for (std::size_t q = 0; q < queue.size(); ++q) {
      const std::size_t t = queue[q];
      total_m2 += areas[t];
      for (Index s_index : adjacency[t]) {
        const auto s = static_cast<std::size_t>(s_index);
        if (regions.of[s] != kInvalid || ns.dot(normals[s]) < cos_tol) continue;
        const Triangle& tri = mesh.triangles[s];
        const bool on_plane = std::all_of(tri.begin(), tri.end(), [&](Index v) {
          return std::abs(ns.dot(at(mesh, v) - p0)) <= params.distance_tol_m;
        });
        if (!on_plane) continue;
        regions.of[s] = id;
        queue.push_back(s);
      }
    }
    regions.normal.push_back(ns);
    regions.area_m2.push_back(total_m2);
  }
  return regions;
}

struct BorderEdge {
  Index region, from, to;
};

// The triangle edges whose other triangle lies in another region, sorted by region and origin.
std::vector<BorderEdge> borderEdges(const TriMesh& mesh, const Adjacency& adjacency, const Regions& regions) {
  std::vector<BorderEdge> border;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const Index r = regions.of[t];
      if (regions.of[static_cast<std::size_t>(adjacency[t][k])] == r) continue;
      border.push_back({r, mesh.triangles[t][k], mesh.triangles[t][(k + 1) % 3]});
    }
  }
  std::sort(border.begin(), border.end(), [](const BorderEdge& x, const BorderEdge& y) {
    return std::tie(x.region, x.from, x.to) < std::tie(y.region, y.from, y.to);
  });
  return border;
}

// The angle in (0, 2π] turned clockwise from `back` to `out`, seen from where the normal points.
double clockwiseTurn(const PlaneFrame& frame, const Eigen::Vector3d& back, const Eigen::Vector3d& out) {
  double turn = std::atan2(back.dot(frame.v), back.dot(frame.u)) - std::atan2(out.dot(frame.v), out.dot(frame.u));
  while (turn <= 0) turn += 2 * std::numbers::pi;
  return turn;
}

// One region's border edges (`count` of them from `first`, sorted by origin) chained into loops. Where
// the region touches itself at a vertex, the next edge is the first one clockwise from the way back:
// it bounds the same corner of the region as the edge that arrived, so the loops do not cross.
Loops chainLoops(const TriMesh& mesh, const BorderEdge* first, std::size_t count, const Eigen::Vector3d& normal) {
  const PlaneFrame frame = PlaneFrame::of(Plane{normal, 0.0}, at(mesh, first->from));
  const BorderEdge* last = first + count;
  std::vector<char> used(count, 0);
  std::vector<std::size_t> candidates;
  Loops loops;
  for (std::size_t e0 = 0; e0 < count; ++e0) {
    if (used[e0] != 0) continue;
    used[e0] = 1;
    std::vector<Index> loop{first[e0].from};
    for (std::size_t cur = e0;;) {
      const Index v = first[cur].to;
      const BorderEdge* lo = std::lower_bound(first, last, v, [](const BorderEdge& e, Index x) { return e.from < x; });
      candidates.clear();
      for (const BorderEdge* e = lo; e != last && e->from == v; ++e) {
        const auto c = static_cast<std::size_t>(e - first);
        if (used[c] == 0 || c == e0) candidates.push_back(c);  // the first edge closes the loop
      }
      if (candidates.empty()) {
        throw Error(fmt::format("the border of a face does not close at {}", point(at(mesh, v))),
                    ErrorCode::kInvalidModel);
      }
      std::size_t best = candidates.front();
      if (candidates.size() > 1) {
        const Eigen::Vector3d back = at(mesh, first[cur].from) - at(mesh, v);
        double best_turn = std::numeric_limits<double>::infinity();
        for (std::size_t c : candidates) {
          const double turn = clockwiseTurn(frame, back, at(mesh, first[c].to) - at(mesh, v));
          if (turn < best_turn) {
            best_turn = turn;
            best = c;
          }
        }
      }
      if (best == e0) break;
      used[best] = 1;
      loop.push_back(v);
      cur = best;
    }
    loops.push_back(std::move(loop));
  }
  return loops;
}

// p lies strictly between a and b, within tol_m of the segment.
bool onSegment(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b, double tol_m) {
  const Eigen::Vector3d d = b - a;
  const double t = (p - a).dot(d) / d.squaredNorm();
  return t > 0 && t < 1 && (a + t * d - p).norm() <= tol_m;
}

// Vertices only two regions meet at lie on the straight seam between their planes: they go from both
// regions' loops, so that neighbouring faces still share every vertex they keep (a quad split into two
// triangles comes back with 4). Kept: a vertex more than tol_m off the line of its loop neighbours (a
// seam that bends), one a region's border visits twice, and all of a loop that would keep fewer than 3.
void dropSeamVertices(const TriMesh& mesh, const std::vector<std::pair<Index, Index>>& vertex_regions,
                      std::vector<Loops>& loops, double tol_m) {
  const std::size_t nv = mesh.positions.size();
  std::vector<int> region_count(nv, 0), visits(nv, 0);
  for (const auto& [v, r] : vertex_regions) ++region_count[static_cast<std::size_t>(v)];
  std::vector<std::pair<Index, Index>> around(nv, {kInvalid, kInvalid});
  for (const Loops& region : loops) {
    for (const auto& loop : region) {
      for (std::size_t i = 0; i < loop.size(); ++i) {
        const auto v = static_cast<std::size_t>(loop[i]);
        ++visits[v];
        around[v] = {loop[(i + loop.size() - 1) % loop.size()], loop[(i + 1) % loop.size()]};
      }
    }
  }
  std::vector<char> drop(nv, 0);
  for (std::size_t v = 0; v < nv; ++v) {
    // Both regions' loops pass v between the same two neighbours, so both decide alike.
    drop[v] = region_count[v] == 2 && visits[v] == 2 &&
              onSegment(mesh.positions[v], at(mesh, around[v].first), at(mesh, around[v].second), tol_m);
  }
  for (bool changed = true; changed;) {
    changed = false;
    for (const Loops& region : loops) {
      for (const auto& loop : region) {
        const auto kept = std::count_if(loop.begin(), loop.end(), [&](Index v) { return drop[v] == 0; });
        if (kept >= 3) continue;
        for (Index v : loop) {
          if (drop[v] == 0) continue;
          drop[v] = 0;
          changed = true;
        }
      }
    }
  }
  for (Loops& region : loops) {
    for (auto& loop : region) std::erase_if(loop, [&](Index v) { return drop[v] != 0; });
  }
}

// The least-squares plane through the vertices (the eigenvector of the smallest eigenvalue of their
// scatter about the centroid), its normal on the side of `outward`.
Plane fitPlane(const TriMesh& mesh, const std::vector<Index>& vertices, const Eigen::Vector3d& outward) {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (Index v : vertices) centroid += at(mesh, v);
  centroid /= static_cast<double>(vertices.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (Index v : vertices) {
    const Eigen::Vector3d d = at(mesh, v) - centroid;
    scatter += d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(scatter);
  Eigen::Vector3d n = solver.eigenvectors().col(0).normalized();
  if (n.dot(outward) < 0) n = -n;
  return Plane{n, n.dot(centroid)};
}

double loopArea(const TriMesh& mesh, const std::vector<Index>& loop, const PlaneFrame& frame) {
  Ring2 ring;
  for (Index v : loop) ring.push_back(frame.toPlane(at(mesh, v)));
  return signedArea(ring);
}

// Every half-edge of a closed solid has a twin; builder and validate() allow open borders.
void checkClosed(const BRep& b) {
  for (const HalfEdge& h : b.halfedges()) {
    if (h.twin != kInvalid) continue;
    const FaceId id = b.faces()[static_cast<std::size_t>(h.face)].id;
    const Index to = b.halfedges()[static_cast<std::size_t>(h.next)].origin;
    throw Error(fmt::format("face {}: the edge from {} to {} has no neighbouring face (the merged faces do not close)",
                            id, point(b.vertices()[static_cast<std::size_t>(h.origin)].position),
                            point(b.vertices()[static_cast<std::size_t>(to)].position)),
                ErrorCode::kInvalidModel, {.face = id});
  }
}

}  // namespace

BRep facesToBRep(const TriMesh& mesh, const Adjacency& adjacency, const MeshImportParams& params,
                 MeshImportStats& stats) {
  const Regions regions = growRegions(mesh, adjacency, params);
  const std::size_t count = regions.size();
  const std::vector<BorderEdge> border = borderEdges(mesh, adjacency, regions);
  std::vector<Loops> loops(count);
  for (std::size_t i = 0; i < border.size();) {
    std::size_t j = i;
    while (j < border.size() && border[j].region == border[i].region) ++j;
    loops[static_cast<std::size_t>(border[i].region)] =
        chainLoops(mesh, &border[i], j - i, regions.normal[static_cast<std::size_t>(border[i].region)]);
    i = j;
  }
  // Which regions touch each vertex: (vertex, region) pairs, sorted and unique.
  std::vector<std::pair<Index, Index>> vertex_regions;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    for (Index v : mesh.triangles[t]) vertex_regions.emplace_back(v, regions.of[t]);
  }
  std::sort(vertex_regions.begin(), vertex_regions.end());
  vertex_regions.erase(std::unique(vertex_regions.begin(), vertex_regions.end()), vertex_regions.end());
  dropSeamVertices(mesh, vertex_regions, loops, params.distance_tol_m);
  std::vector<std::vector<Index>> region_vertices(count);
  for (const auto& [v, r] : vertex_regions) region_vertices[static_cast<std::size_t>(r)].push_back(v);

  // IDs 1..n by decreasing area; equal areas keep the order the regions grew in.
  std::vector<std::size_t> order(count);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t x, std::size_t y) { return regions.area_m2[x] > regions.area_m2[y]; });
  std::vector<Index> renumbered(mesh.positions.size(), kInvalid);
  std::vector<Eigen::Vector3d> vertices;
  auto renumber = [&](std::vector<Index> loop) {
    for (Index& v : loop) {
      Index& to = renumbered[static_cast<std::size_t>(v)];
      if (to == kInvalid) {
        to = static_cast<Index>(vertices.size());
        vertices.push_back(at(mesh, v));
      }
      v = to;
    }
    return loop;
  };
  std::vector<BRep::IndexedFace> faces;
  stats.holes = 0;
  for (std::size_t rank = 0; rank < count; ++rank) {
    const std::size_t r = order[rank];
    if (loops[r].empty()) throw Error("a face of the mesh has no border (the mesh is flat)", ErrorCode::kInvalidModel);
    BRep::IndexedFace face;
    face.attributes.id = static_cast<FaceId>(rank + 1);
    face.attributes.plane = fitPlane(mesh, region_vertices[r], regions.normal[r]);
    // The loop enclosing the largest area in the face's plane is the outer one, the others holes.
    const PlaneFrame frame = PlaneFrame::of(*face.attributes.plane, at(mesh, loops[r].front().front()));
    std::size_t outer = 0;
    double largest = -1;
    for (std::size_t l = 0; l < loops[r].size(); ++l) {
      const double a = std::abs(loopArea(mesh, loops[r][l], frame));
      if (a > largest) {
        largest = a;
        outer = l;
      }
    }
    face.outer = renumber(loops[r][outer]);
    for (std::size_t l = 0; l < loops[r].size(); ++l) {
      if (l != outer) face.holes.push_back(renumber(loops[r][l]));
    }
    stats.holes += face.holes.size();
    faces.push_back(std::move(face));
  }
  BRep b;
  try {
    b = BRep::buildIndexed(vertices, faces);
  } catch (const Error& e) {
    throw e.withContext("the planar faces merged from the mesh's triangles do not form a valid B-Rep");
  }
  if (const auto violations = b.validate(); !violations.empty()) {
    throw Error(fmt::format("the merged faces are not a valid B-Rep: {}", violations.front().message),
                ErrorCode::kInvalidModel);
  }
  checkClosed(b);
  stats.faces = b.faces().size();
  return b;
}

}  // namespace facet::brep::detail
