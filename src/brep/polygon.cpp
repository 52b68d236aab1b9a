// 2D polygon geometry and booleans. Booleans go through Clipper (libpolyclipping) on integer
// coordinates; 1 µm resolution keeps table-top scenes (metres) exact enough and far from overflow.
#include "facet/brep/geometry.hpp"

#include <polyclipping/clipper.hpp>

#include <algorithm>
#include <cmath>

namespace facet::brep {
namespace {

constexpr double kClipperScale = 1e6;  // units per metre

ClipperLib::Path toPath(const Ring2& ring) {
  ClipperLib::Path path;
  path.reserve(ring.size());
  for (const auto& q : ring) {
    path.emplace_back(static_cast<ClipperLib::cInt>(std::llround(q.x() * kClipperScale)),
                      static_cast<ClipperLib::cInt>(std::llround(q.y() * kClipperScale)));
  }
  return path;
}

Ring2 toRing(const ClipperLib::Path& path) {
  Ring2 ring;
  ring.reserve(path.size());
  for (const auto& p : path) {
    ring.emplace_back(static_cast<double>(p.X) / kClipperScale, static_cast<double>(p.Y) / kClipperScale);
  }
  return ring;
}

ClipperLib::Paths toPaths(const Polygon2& polygon) {
  ClipperLib::Paths paths;
  paths.push_back(toPath(polygon.outer));
  for (const auto& hole : polygon.holes) paths.push_back(toPath(hole));
  return paths;
}

// Outer rings of the tree become polygons, their direct hole children their holes; islands inside
// holes are outer rings again.
void collect(const ClipperLib::PolyNode& node, std::vector<Polygon2>& out) {
  for (const ClipperLib::PolyNode* child : node.Childs) {
    if (child->IsHole()) continue;
    Polygon2 polygon;
    polygon.outer = toRing(child->Contour);
    if (signedArea(polygon.outer) < 0) std::reverse(polygon.outer.begin(), polygon.outer.end());
    for (const ClipperLib::PolyNode* hole : child->Childs) {
      Ring2 ring = toRing(hole->Contour);
      if (signedArea(ring) > 0) std::reverse(ring.begin(), ring.end());
      polygon.holes.push_back(std::move(ring));
      collect(*hole, out);
    }
    out.push_back(std::move(polygon));
  }
}

std::vector<Polygon2> execute(ClipperLib::ClipType type, const ClipperLib::Paths& subject,
                              const ClipperLib::Paths& clip) {
  ClipperLib::Clipper clipper;
  clipper.AddPaths(subject, ClipperLib::ptSubject, true);
  if (!clip.empty()) clipper.AddPaths(clip, ClipperLib::ptClip, true);
  ClipperLib::PolyTree tree;
  // Even-odd per operand: each operand is an outer ring with holes inside it.
  clipper.Execute(type, tree, ClipperLib::pftEvenOdd, ClipperLib::pftEvenOdd);
  std::vector<Polygon2> out;
  collect(tree, out);
  return out;
}

double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

bool onSegment(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& q) {
  return std::min(a.x(), b.x()) <= q.x() && q.x() <= std::max(a.x(), b.x()) && std::min(a.y(), b.y()) <= q.y() &&
         q.y() <= std::max(a.y(), b.y());
}

bool segmentsIntersect(const Eigen::Vector2d& p1, const Eigen::Vector2d& p2, const Eigen::Vector2d& q1,
                       const Eigen::Vector2d& q2) {
  const double d1 = cross(q2 - q1, p1 - q1);
  const double d2 = cross(q2 - q1, p2 - q1);
  const double d3 = cross(p2 - p1, q1 - p1);
  const double d4 = cross(p2 - p1, q2 - p1);
  if (((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0))) return true;
  if (d1 == 0 && onSegment(q1, q2, p1)) return true;
  if (d2 == 0 && onSegment(q1, q2, p2)) return true;
  if (d3 == 0 && onSegment(p1, p2, q1)) return true;
  if (d4 == 0 && onSegment(p1, p2, q2)) return true;
  return false;
}

}  // namespace

double signedArea(const Ring2& ring) {
  double twice = 0.0;
  const std::size_t n = ring.size();
  for (std::size_t i = 0; i < n; ++i) twice += cross(ring[i], ring[(i + 1) % n]);
  return 0.5 * twice;
}

double area(const Polygon2& polygon) {
  double a = std::abs(signedArea(polygon.outer));
  for (const auto& hole : polygon.holes) a -= std::abs(signedArea(hole));
  return a;
}

Eigen::Vector2d centroid(const Polygon2& polygon) {
  // Sum of signed ring moments; holes enter with the opposite sign of the outer ring.
  Eigen::Vector2d moment = Eigen::Vector2d::Zero();
  double total = 0.0;
  auto add = [&](const Ring2& ring, double sign) {
    const std::size_t n = ring.size();
    double a = 0.0;
    Eigen::Vector2d m = Eigen::Vector2d::Zero();
    for (std::size_t i = 0; i < n; ++i) {
      const double c = cross(ring[i], ring[(i + 1) % n]);
      a += c;
      m += c * (ring[i] + ring[(i + 1) % n]);
    }
    if (a < 0) {
      a = -a;
      m = -m;
    }
    total += sign * a * 0.5;
    moment += sign * m / 6.0;
  };
  add(polygon.outer, 1.0);
  for (const auto& hole : polygon.holes) add(hole, -1.0);
  if (total <= 0.0) return Eigen::Vector2d::Zero();
  return moment / total;
}

bool contains(const Ring2& ring, const Eigen::Vector2d& q) {
  bool inside = false;
  const std::size_t n = ring.size();
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
    const auto& a = ring[i];
    const auto& b = ring[j];
    if (std::abs(cross(b - a, q - a)) <= 1e-15 && onSegment(a, b, q)) return true;
    if ((a.y() > q.y()) != (b.y() > q.y()) && q.x() < (b.x() - a.x()) * (q.y() - a.y()) / (b.y() - a.y()) + a.x()) {
      inside = !inside;
    }
  }
  return inside;
}

bool contains(const Polygon2& polygon, const Eigen::Vector2d& q) {
  if (!contains(polygon.outer, q)) return false;
  for (const auto& hole : polygon.holes) {
    if (contains(hole, q)) {
      // On the hole's border is still on the face.
      bool on_border = false;
      const std::size_t n = hole.size();
      for (std::size_t i = 0; i < n && !on_border; ++i) {
        const auto& a = hole[i];
        const auto& b = hole[(i + 1) % n];
        on_border = std::abs(cross(b - a, q - a)) <= 1e-15 && onSegment(a, b, q);
      }
      if (!on_border) return false;
    }
  }
  return true;
}

bool selfIntersects(const Ring2& ring) {
  const std::size_t n = ring.size();
  if (n < 3) return false;
  for (std::size_t i = 0; i < n; ++i) {
    const auto& a1 = ring[i];
    const auto& a2 = ring[(i + 1) % n];
    for (std::size_t j = i + 1; j < n; ++j) {
      const bool adjacent = (j == i + 1) || (i == 0 && j == n - 1);
      const auto& b1 = ring[j];
      const auto& b2 = ring[(j + 1) % n];
      if (adjacent) {
        // Neighbouring segments share one end; they must not fold back onto each other.
        const Eigen::Vector2d& shared = (j == i + 1) ? a2 : a1;
        const Eigen::Vector2d& p = (j == i + 1) ? a1 : a2;
        const Eigen::Vector2d& q = (j == i + 1) ? b2 : b1;
        if (std::abs(cross(p - shared, q - shared)) <= 1e-18 && (p - shared).dot(q - shared) > 0) return true;
        continue;
      }
      if (segmentsIntersect(a1, a2, b1, b2)) return true;
    }
  }
  return false;
}

std::vector<Polygon2> unite(const std::vector<Polygon2>& polygons) {
  if (polygons.empty()) return {};
  // Union of polygons with holes: union the outers' regions, each polygon added as its own
  // even-odd region via successive unions so holes of one can be filled by another.
  std::vector<Polygon2> acc{polygons.front()};
  for (std::size_t i = 1; i < polygons.size(); ++i) {
    ClipperLib::Paths subject;
    for (const auto& p : acc) {
      const auto paths = toPaths(p);
      subject.insert(subject.end(), paths.begin(), paths.end());
    }
    acc = execute(ClipperLib::ctUnion, subject, toPaths(polygons[i]));
  }
  if (polygons.size() == 1) acc = execute(ClipperLib::ctUnion, toPaths(polygons.front()), {});
  return acc;
}

std::vector<Polygon2> intersect(const Polygon2& a, const Polygon2& b) {
  return execute(ClipperLib::ctIntersection, toPaths(a), toPaths(b));
}

std::vector<Polygon2> subtract(const Polygon2& a, const Polygon2& b) {
  return execute(ClipperLib::ctDifference, toPaths(a), toPaths(b));
}

std::vector<Polygon2> grow(const Polygon2& polygon, double delta_m) {
  ClipperLib::ClipperOffset offset(2.0);  // mitre limit: corners sharper than 60° are squared off
  offset.AddPaths(toPaths(polygon), ClipperLib::jtMiter, ClipperLib::etClosedPolygon);
  ClipperLib::PolyTree tree;
  offset.Execute(tree, delta_m * kClipperScale);
  std::vector<Polygon2> out;
  collect(tree, out);
  return out;
}

double totalArea(const std::vector<Polygon2>& polygons) {
  double a = 0.0;
  for (const auto& p : polygons) a += area(p);
  return a;
}

}  // namespace facet::brep
