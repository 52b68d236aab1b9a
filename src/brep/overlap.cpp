// The area two polygons with holes share, without Clipper and without allocating: the boundary of
// A ∩ B is the part of A's border inside B and the part of B's border inside A, and the area is
// Green's integral ½ ∮ (x dy − y dx) over it. Each edge is cut where the other polygon's edges
// cross it, and each piece counts where its midpoint lies inside the other polygon. A border both
// polygons share counts once: on A's side where the two run the same way (they bound the same side),
// never where they run against each other (they bound opposite sides).
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "facet/brep/geometry.hpp"

namespace facet::brep {
namespace {

// A point this close to an edge (metres) lies on it.
constexpr double kOnBorderM = 1e-9;
// Pieces of an edge shorter than this share of it are left out (a crossing found twice).
constexpr double kPieceMin = 1e-12;

double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

using Box = Eigen::AlignedBox2d;

// The box of a segment, grown by kOnBorderM so that touching counts as overlapping.
Box segmentBox(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d pad(kOnBorderM, kOnBorderM);
  return {a.cwiseMin(b) - pad, a.cwiseMax(b) + pad};
}

// A polygon with, per ring (0 the outer ring, then the holes), its box (grown by kOnBorderM: an
// edge or a point away from it neither crosses nor lies inside the ring, so the tests skip whole
// rings) and its sign: +1 where it runs with the region on its left (an outer ring
// counter-clockwise, a hole clockwise), else -1, so that its pieces count backwards.
struct Boxed {
  const Polygon2* polygon = nullptr;
  std::vector<Box> boxes;
  std::vector<double> signs;
  std::size_t rings() const { return 1 + polygon->holes.size(); }
  const Ring2& ring(std::size_t k) const { return k == 0 ? polygon->outer : polygon->holes[k - 1]; }
  void reset(const Polygon2& p) {
    polygon = &p;
    boxes.clear();
    signs.clear();
    for (std::size_t k = 0; k < rings(); ++k) {
      const Ring2& r = ring(k);
      Box box;  // empty
      for (const auto& q : r) box.extend(q);
      box.min().array() -= kOnBorderM;
      box.max().array() += kOnBorderM;
      boxes.push_back(box);
      const double area = signedArea(r);
      signs.push_back((k > 0 ? area < 0 : area > 0) ? 1.0 : -1.0);
    }
  }
};

enum class Place { kOutside, kInside, kBorderAlong, kBorderAgainst };

// Where q lies in p; on a border, whether p's edge there runs along `dir` (with p on its left). A
// ring whose box does not hold q adds an even number of crossings: it is skipped.
Place locate(const Boxed& p, const Eigen::Vector2d& q, const Eigen::Vector2d& dir) {
  bool inside = false;
  for (std::size_t r = 0; r < p.rings(); ++r) {
    if (!p.boxes[r].contains(q)) continue;
    const Ring2& ring = p.ring(r);
    const std::size_t n = ring.size();
    for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
      const Eigen::Vector2d& a = ring[j];
      const Eigen::Vector2d& b = ring[i];
      const Eigen::Vector2d e = b - a;
      const double t = std::clamp((q - a).dot(e) / std::max(e.squaredNorm(), 1e-30), 0.0, 1.0);
      if ((a + t * e - q).norm() <= kOnBorderM) {
        return p.signs[r] * e.dot(dir) > 0 ? Place::kBorderAlong : Place::kBorderAgainst;
      }
      if ((a.y() > q.y()) != (b.y() > q.y()) && q.x() < e.x() * (q.y() - a.y()) / e.y() + a.x()) inside = !inside;
    }
  }
  return inside ? Place::kInside : Place::kOutside;
}

// Parameters in (0, 1) along p0 → p1 where the edges of `other` cross or touch it (the ends of a
// collinear overlap included), appended to `cuts`.
void cutsAlong(const Eigen::Vector2d& p0, const Eigen::Vector2d& p1, const Boxed& other, std::vector<double>& cuts) {
  const Eigen::Vector2d d = p1 - p0;
  const double dd = std::max(d.squaredNorm(), 1e-30);
  const Box edge = segmentBox(p0, p1);
  for (std::size_t r = 0; r < other.rings(); ++r) {
    if (!other.boxes[r].intersects(edge)) continue;
    const Ring2& ring = other.ring(r);
    const std::size_t n = ring.size();
    for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
      const Eigen::Vector2d& c0 = ring[j];
      const Eigen::Vector2d& c1 = ring[i];
      if (!edge.intersects(segmentBox(c0, c1))) continue;
      const Eigen::Vector2d e = c1 - c0;
      const double den = cross(d, e);
      const Eigen::Vector2d w = c0 - p0;
      if (std::abs(den) <= 1e-18 * std::sqrt(dd * e.squaredNorm())) {
        // Parallel: where collinear, the other edge's ends cut this one.
        if (std::abs(cross(d, w)) > kOnBorderM * std::sqrt(dd)) continue;
        for (const Eigen::Vector2d& c : {c0, c1}) {
          const double t = (c - p0).dot(d) / dd;
          if (t > 0.0 && t < 1.0) cuts.push_back(t);
        }
        continue;
      }
      const double t = cross(w, e) / den, s = cross(w, d) / den;
      if (t > 0.0 && t < 1.0 && s >= 0.0 && s <= 1.0) cuts.push_back(t);
    }
  }
}

// Twice the integral over the pieces of a's border inside b (and on b's border running the same way,
// where `shared_along` is set). Edges away from b's outer box lie outside b.
double borderInside(const Boxed& a, const Boxed& b, bool shared_along, std::vector<double>& cuts) {
  double twice = 0.0;
  for (std::size_t r = 0; r < a.rings(); ++r) {
    if (!a.boxes[r].intersects(b.boxes[0])) continue;
    const Ring2& ring = a.ring(r);
    const double sign = a.signs[r];
    const std::size_t n = ring.size();
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector2d& p0 = ring[i];
      const Eigen::Vector2d& p1 = ring[(i + 1) % n];
      if (!b.boxes[0].intersects(segmentBox(p0, p1))) continue;
      const Eigen::Vector2d d = p1 - p0;
      cuts.assign({0.0, 1.0});
      cutsAlong(p0, p1, b, cuts);
      std::sort(cuts.begin(), cuts.end());
      for (std::size_t k = 0; k + 1 < cuts.size(); ++k) {
        const double t0 = cuts[k], t1 = cuts[k + 1];
        if (t1 - t0 <= kPieceMin) continue;
        const Place place = locate(b, p0 + 0.5 * (t0 + t1) * d, sign * d);
        if (place == Place::kInside || (shared_along && place == Place::kBorderAlong)) {
          twice += sign * cross(p0 + t0 * d, p0 + t1 * d);
        }
      }
    }
  }
  return twice;
}

}  // namespace

double intersectionArea(const Polygon2& a, const Polygon2& b) {
  if (a.outer.size() < 3 || b.outer.size() < 3) return 0.0;
  // Kept per thread: no allocation once they are large enough.
  thread_local std::vector<double> cuts;
  thread_local Boxed ba, bb;
  ba.reset(a);
  bb.reset(b);
  if (!ba.boxes[0].intersects(bb.boxes[0])) return 0.0;
  const double twice = borderInside(ba, bb, true, cuts) + borderInside(bb, ba, false, cuts);
  return std::max(0.0, 0.5 * twice);
}

}  // namespace facet::brep
