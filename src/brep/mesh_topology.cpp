// The checks that make a welded triangle mesh a solid's surface: every edge shared by two triangles,
// one part, orientable, oriented outward, and not crossing itself.
#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <string>
#include <tuple>

#include "brep/mesh_internal.hpp"
#include "facet/core/error.hpp"

namespace facet::brep::detail {
namespace {

const Eigen::Vector3d& at(const TriMesh& mesh, Index v) { return mesh.positions[static_cast<std::size_t>(v)]; }

std::string point(const Eigen::Vector3d& p) { return fmt::format("({:.6g}, {:.6g}, {:.6g})", p.x(), p.y(), p.z()); }

struct EdgeUse {
  std::uint64_t key;  // the two vertices, smaller first
  Index triangle;
  int corner;  // the edge runs from this corner to the next
};

Index edgeFrom(const TriMesh& mesh, const EdgeUse& u) {
  return mesh.triangles[static_cast<std::size_t>(u.triangle)][static_cast<std::size_t>(u.corner)];
}
Index edgeTo(const TriMesh& mesh, const EdgeUse& u) {
  return mesh.triangles[static_cast<std::size_t>(u.triangle)][static_cast<std::size_t>((u.corner + 1) % 3)];
}

// The triangle across every edge. Refuses an edge that one triangle only uses (a crack or an open
// border) and one that more than two share.
Adjacency adjacencyOf(const TriMesh& mesh) {
  std::vector<EdgeUse> uses;
  uses.reserve(3 * mesh.triangles.size());
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const auto a = static_cast<std::uint32_t>(mesh.triangles[t][k]);
      const auto b = static_cast<std::uint32_t>(mesh.triangles[t][(k + 1) % 3]);
      const std::uint64_t key = (static_cast<std::uint64_t>(std::min(a, b)) << 32) | std::max(a, b);
      uses.push_back({key, static_cast<Index>(t), k});
    }
  }
  std::sort(uses.begin(), uses.end(), [](const EdgeUse& x, const EdgeUse& y) {
    return std::tie(x.key, x.triangle, x.corner) < std::tie(y.key, y.triangle, y.corner);
  });
  Adjacency adjacency(mesh.triangles.size(), {kInvalid, kInvalid, kInvalid});
  std::size_t open = 0, crowded = 0;                           // edges of one triangle, of more than two
  std::size_t open_at = 0, crowded_at = 0, crowded_count = 0;  // the first of each (into uses)
  for (std::size_t i = 0; i < uses.size();) {
    std::size_t j = i;
    while (j < uses.size() && uses[j].key == uses[i].key) ++j;
    if (j - i == 1) {
      if (open++ == 0) open_at = i;
    } else if (j - i == 2) {
      adjacency[static_cast<std::size_t>(uses[i].triangle)][static_cast<std::size_t>(uses[i].corner)] =
          uses[i + 1].triangle;
      adjacency[static_cast<std::size_t>(uses[i + 1].triangle)][static_cast<std::size_t>(uses[i + 1].corner)] =
          uses[i].triangle;
    } else if (crowded++ == 0) {
      crowded_at = i;
      crowded_count = j - i;
    }
    i = j;
  }
  if (open > 0) {
    const EdgeUse& u = uses[open_at];
    throw Error(fmt::format("the mesh is not closed: {} {} to one triangle only, e.g. the edge from {} to {}", open,
                            open == 1 ? "edge belongs" : "edges belong", point(at(mesh, edgeFrom(mesh, u))),
                            point(at(mesh, edgeTo(mesh, u)))),
                ErrorCode::kInvalidModel);
  }
  if (crowded > 0) {
    const EdgeUse& u = uses[crowded_at];
    throw Error(fmt::format("the mesh is not manifold: {} {} more than two triangles ({} triangles share the edge "
                            "from {} to {})",
                            crowded, crowded == 1 ? "edge is shared by" : "edges are shared by", crowded_count,
                            point(at(mesh, edgeFrom(mesh, u))), point(at(mesh, edgeTo(mesh, u)))),
                ErrorCode::kInvalidModel);
  }
  return adjacency;
}

bool runs(const Triangle& t, Index a, Index b) {
  return (t[0] == a && t[1] == b) || (t[1] == a && t[2] == b) || (t[2] == a && t[0] == b);
}

// Per triangle 1 when it must be turned over so that every edge runs opposite ways in its two
// triangles: a breadth-first walk from one triangle per connected part. Refuses a surface that
// cannot be oriented and one of several parts.
std::vector<signed char> consistentFlips(const TriMesh& mesh, const Adjacency& adjacency) {
  const std::size_t n = mesh.triangles.size();
  std::vector<signed char> flip(n, -1);
  std::vector<Index> queue;
  std::size_t parts = 0;
  for (std::size_t seed = 0; seed < n; ++seed) {
    if (flip[seed] != -1) continue;
    ++parts;
    flip[seed] = 0;
    queue.assign(1, static_cast<Index>(seed));
    for (std::size_t q = 0; q < queue.size(); ++q) {
      const auto t = static_cast<std::size_t>(queue[q]);
      for (int k = 0; k < 3; ++k) {
        const auto s = static_cast<std::size_t>(adjacency[t][k]);
        const Index a = mesh.triangles[t][k], b = mesh.triangles[t][(k + 1) % 3];
        // t runs a→b as given; s must run the edge the other way once both are flipped as decided.
        const auto need = static_cast<signed char>((runs(mesh.triangles[s], a, b) ? 1 : 0) ^ flip[t]);
        if (flip[s] == -1) {
          flip[s] = need;
          queue.push_back(static_cast<Index>(s));
        } else if (flip[s] != need) {
          throw Error(fmt::format("the mesh is not orientable: triangles {} and {} cannot both face outward (a "
                                  "Möbius-like surface bounds no solid)",
                                  mesh.source[t], mesh.source[s]),
                      ErrorCode::kInvalidModel);
        }
      }
    }
  }
  if (parts > 1) {
    throw Error(fmt::format("the mesh has {} separate parts; import one solid per file", parts),
                ErrorCode::kInvalidModel);
  }
  return flip;
}

void turnOver(TriMesh& mesh, Adjacency& adjacency, std::size_t t) {
  // (v0, v1, v2) becomes (v0, v2, v1): its edges 0, 1, 2 are the old edges 2, 1, 0 reversed.
  std::swap(mesh.triangles[t][1], mesh.triangles[t][2]);
  std::swap(adjacency[t][0], adjacency[t][2]);
}

// Divergence theorem: V = Σ p0 · (p1 × p2) / 6 over the triangles, about the centre of the bounding
// box so that a model far from the origin keeps its digits.
double signedVolume(const TriMesh& mesh, const Eigen::Vector3d& centre) {
  double six_v = 0;
  for (const Triangle& t : mesh.triangles) {
    six_v += (at(mesh, t[0]) - centre).dot((at(mesh, t[1]) - centre).cross(at(mesh, t[2]) - centre));
  }
  return six_v / 6.0;
}

Eigen::AlignedBox3d boundingBox(const TriMesh& mesh) {
  Eigen::AlignedBox3d box;
  for (const Triangle& t : mesh.triangles) {
    for (Index v : t) box.extend(at(mesh, v));
  }
  return box;
}

}  // namespace

Adjacency orientClosedSurface(TriMesh& mesh, std::size_t& flipped) {
  Adjacency adjacency = adjacencyOf(mesh);
  std::vector<signed char> flip = consistentFlips(mesh, adjacency);
  for (std::size_t t = 0; t < flip.size(); ++t) {
    if (flip[t] != 0) turnOver(mesh, adjacency, t);
  }
  const Eigen::AlignedBox3d box = boundingBox(mesh);
  const double volume = signedVolume(mesh, box.center());
  const double diagonal = box.diagonal().norm();
  if (!(std::abs(volume) > 1e-12 * diagonal * diagonal * diagonal)) {
    throw Error(fmt::format("the mesh encloses no volume ({:.3g} m³ in a box of {:.3g} m): a flat or folded "
                            "surface, not a solid",
                            volume, diagonal),
                ErrorCode::kInvalidModel);
  }
  // Consistent but inside out: the volume's sign says so.
  const bool inside_out = volume < 0;
  flipped = 0;
  for (std::size_t t = 0; t < flip.size(); ++t) {
    if (inside_out) turnOver(mesh, adjacency, t);
    if ((flip[t] != 0) != inside_out) ++flipped;
  }
  return adjacency;
}

namespace {

struct Tri3 {
  Eigen::Vector3d a, b, c, n;  // n: unit normal
};

Tri3 tri3(const TriMesh& mesh, const Triangle& t) {
  Tri3 r{at(mesh, t[0]), at(mesh, t[1]), at(mesh, t[2]), Eigen::Vector3d::Zero()};
  r.n = (r.b - r.a).cross(r.c - r.a).normalized();
  return r;
}

// The segment p-q crosses the plane of `t` strictly (each end more than tol_m off it, on opposite
// sides) at a point inside t or within tol_m of its border.
bool segmentCrosses(const Eigen::Vector3d& p, const Eigen::Vector3d& q, const Tri3& t, double tol_m) {
  const double dp = t.n.dot(p - t.a), dq = t.n.dot(q - t.a);
  if (!((dp > tol_m && dq < -tol_m) || (dp < -tol_m && dq > tol_m))) return false;
  const Eigen::Vector3d x = p + (dp / (dp - dq)) * (q - p);
  const std::array<const Eigen::Vector3d*, 3> corners{&t.a, &t.b, &t.c};
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d& e0 = *corners[k];
    const Eigen::Vector3d edge = *corners[(k + 1) % 3] - e0;
    if (t.n.dot(edge.cross(x - e0)) < -tol_m * edge.norm()) return false;
  }
  return true;
}

// Signed distance of q from the line a→b (positive to the left).
double side(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& q) {
  const Eigen::Vector2d d = b - a;
  return (d.x() * (q.y() - a.y()) - d.y() * (q.x() - a.x())) / d.norm();
}

bool strictlyInside(const std::array<Eigen::Vector2d, 3>& t, const Eigen::Vector2d& q, double tol_m) {
  const double orientation = side(t[0], t[1], t[2]) > 0 ? 1.0 : -1.0;
  for (int k = 0; k < 3; ++k) {
    if (orientation * side(t[k], t[(k + 1) % 3], q) <= tol_m) return false;
  }
  return true;
}

// Two triangles in one plane whose interiors overlap by more than tol_m: edges crossing properly, or
// a corner of one inside the other.
bool coplanarOverlap(const Tri3& s, const Tri3& t, double tol_m) {
  const Eigen::Vector3d u = s.n.unitOrthogonal(), v = s.n.cross(u);
  auto flat = [&](const Tri3& x) {
    return std::array<Eigen::Vector2d, 3>{Eigen::Vector2d(x.a.dot(u), x.a.dot(v)),
                                          Eigen::Vector2d(x.b.dot(u), x.b.dot(v)),
                                          Eigen::Vector2d(x.c.dot(u), x.c.dot(v))};
  };
  const auto a = flat(s), b = flat(t);
  auto straddles = [&](double d0, double d1) { return (d0 > tol_m && d1 < -tol_m) || (d0 < -tol_m && d1 > tol_m); };
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      const auto &a0 = a[i], &a1 = a[(i + 1) % 3], &b0 = b[j], &b1 = b[(j + 1) % 3];
      if (straddles(side(a0, a1, b0), side(a0, a1, b1)) && straddles(side(b0, b1, a0), side(b0, b1, a1))) return true;
    }
  }
  return strictlyInside(a, b[0], tol_m) || strictlyInside(b, a[0], tol_m);
}

bool trianglesCross(const Tri3& s, const Tri3& t, double tol_m) {
  auto near_plane = [&](const Tri3& x, const Tri3& plane) {
    return std::abs(plane.n.dot(x.a - plane.a)) <= tol_m && std::abs(plane.n.dot(x.b - plane.a)) <= tol_m &&
           std::abs(plane.n.dot(x.c - plane.a)) <= tol_m;
  };
  if (near_plane(t, s) && near_plane(s, t)) return coplanarOverlap(s, t, tol_m);
  // Two crossing triangles meet in a segment whose ends lie on edges of one or the other.
  return segmentCrosses(t.a, t.b, s, tol_m) || segmentCrosses(t.b, t.c, s, tol_m) ||
         segmentCrosses(t.c, t.a, s, tol_m) || segmentCrosses(s.a, s.b, t, tol_m) ||
         segmentCrosses(s.b, s.c, t, tol_m) || segmentCrosses(s.c, s.a, t, tol_m);
}

bool shareVertex(const Triangle& s, const Triangle& t) {
  for (Index v : s) {
    if (v == t[0] || v == t[1] || v == t[2]) return true;
  }
  return false;
}

}  // namespace

void checkNoSelfIntersection(const TriMesh& mesh, double tol_m) {
  // Sweep and prune: triangles sorted by their boxes along the model's longest axis; only pairs whose
  // boxes overlap on all three axes are tested (a few thousand triangles take milliseconds).
  const std::size_t n = mesh.triangles.size();
  std::vector<Eigen::AlignedBox3d> boxes(n);
  for (std::size_t t = 0; t < n; ++t) {
    for (Index v : mesh.triangles[t]) boxes[t].extend(at(mesh, v));
  }
  Eigen::Index axis = 0;
  boundingBox(mesh).sizes().maxCoeff(&axis);
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) {
    return boxes[x].min()(axis) < boxes[y].min()(axis) || (boxes[x].min()(axis) == boxes[y].min()(axis) && x < y);
  });
  const Eigen::Vector3d slack = Eigen::Vector3d::Constant(tol_m);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t s = order[i];
    const Eigen::AlignedBox3d grown(boxes[s].min() - slack, boxes[s].max() + slack);
    const Tri3 ts = tri3(mesh, mesh.triangles[s]);
    for (std::size_t j = i + 1; j < n && boxes[order[j]].min()(axis) <= grown.max()(axis); ++j) {
      const std::size_t t = order[j];
      if (!grown.intersects(boxes[t]) || shareVertex(mesh.triangles[s], mesh.triangles[t])) continue;
      if (trianglesCross(ts, tri3(mesh, mesh.triangles[t]), tol_m)) {
        const Index first = std::min(mesh.source[s], mesh.source[t]), second = std::max(mesh.source[s], mesh.source[t]);
        throw Error(fmt::format("the mesh intersects itself: triangles {} and {} cross (near {})", first, second,
                                point(at(mesh, mesh.triangles[s][0]))),
                    ErrorCode::kInvalidModel, {.element = first});
      }
    }
  }
}

}  // namespace facet::brep::detail
