// Face polygons, checked and repaired: rings cleaned of repeats and spikes, validity (simple rings,
// holes inside and apart, no vertex nearly touching an edge it does not bound), and the Clipper
// repair of a border that simplification made cross itself.
#include <polyclipping/clipper.hpp>

#include <algorithm>
#include <cmath>
#include <cstddef>

#include "facet/brep/geometry.hpp"
#include "recon/internal.hpp"

namespace facet::recon::internal {
namespace {

using Vec3 = Eigen::Vector3d;

bool onBorder(const brep::Ring2& ring, const Eigen::Vector2d& q) {
  for (std::size_t k = 0; k < ring.size(); ++k) {
    const Eigen::Vector2d& a = ring[k];
    const Eigen::Vector2d& b = ring[(k + 1) % ring.size()];
    const Eigen::Vector2d ab = b - a;
    const double t = std::clamp((q - a).dot(ab) / std::max(ab.squaredNorm(), 1e-30), 0.0, 1.0);
    if ((a + t * ab - q).norm() <= 1e-9) return true;
  }
  return false;
}

}  // namespace

// Removes repeated points and spikes (a → b → a) that simplification can leave.
void cleanRing(std::vector<Vec3>& ring, double tol) {
  bool changed = true;
  while (changed && ring.size() >= 3) {
    changed = false;
    std::vector<Vec3> out;
    for (const Vec3& p : ring) {
      if (out.empty() || (p - out.back()).norm() > tol) out.push_back(p);
    }
    while (out.size() > 1 && (out.front() - out.back()).norm() <= tol) out.pop_back();
    for (std::size_t k = 0; out.size() >= 3 && k < out.size(); ++k) {
      const std::size_t n = out.size();
      if ((out[(k + n - 1) % n] - out[(k + 1) % n]).norm() <= tol) {
        out.erase(out.begin() + static_cast<std::ptrdiff_t>(k));
        changed = true;
        break;
      }
    }
    if (out.size() != ring.size()) changed = true;
    ring = std::move(out);
  }
}

// Outer and holes simple, holes inside the outer, holes' interiors apart (they may touch).
// A vertex closer than tol to an edge it does not bound: the builder's T-junction split would make
// the loop touch itself there.
bool nearlyTouches(const brep::Ring2& ring, double tol) {
  const std::size_t n = ring.size();
  for (std::size_t k = 0; k < n; ++k) {
    const Eigen::Vector2d& a = ring[k];
    const Eigen::Vector2d& b = ring[(k + 1) % n];
    const Eigen::Vector2d ab = b - a;
    const double len2 = std::max(ab.squaredNorm(), 1e-30);
    for (std::size_t m = 0; m < n; ++m) {
      if (m == k || m == (k + 1) % n) continue;
      const Eigen::Vector2d& q = ring[m];
      const double t = std::clamp((q - a).dot(ab) / len2, 0.0, 1.0);
      if ((a + t * ab - q).squaredNorm() <= tol * tol) return true;
    }
  }
  return false;
}

// Removes vertices that nearly touch an edge they do not bound (tips of slivers); false if the ring
// got too small.
bool removeNearTouches(brep::Ring2& ring, double tol) {
  for (int iter = 0; iter < 64 && ring.size() >= 3; ++iter) {
    const std::size_t n = ring.size();
    std::size_t bad = n;
    for (std::size_t k = 0; k < n && bad == n; ++k) {
      const Eigen::Vector2d& a = ring[k];
      const Eigen::Vector2d& b = ring[(k + 1) % n];
      const Eigen::Vector2d ab = b - a;
      const double len2 = std::max(ab.squaredNorm(), 1e-30);
      for (std::size_t m = 0; m < n; ++m) {
        if (m == k || m == (k + 1) % n) continue;
        const double t = std::clamp((ring[m] - a).dot(ab) / len2, 0.0, 1.0);
        if ((a + t * ab - ring[m]).squaredNorm() <= tol * tol) {
          bad = m;
          break;
        }
      }
    }
    if (bad == n) return true;
    ring.erase(ring.begin() + static_cast<std::ptrdiff_t>(bad));
  }
  return ring.size() >= 3 && !nearlyTouches(ring, tol);
}

bool validPolygon(const brep::Polygon2& poly, double touch_tol) {
  if (poly.outer.size() < 3 || brep::selfIntersects(poly.outer) || nearlyTouches(poly.outer, touch_tol)) return false;
  for (std::size_t h = 0; h < poly.holes.size(); ++h) {
    const brep::Ring2& r = poly.holes[h];
    if (r.size() < 3 || brep::selfIntersects(r) || nearlyTouches(r, touch_tol)) return false;
    for (const auto& q : r) {
      if (!brep::contains(poly.outer, q)) return false;
    }
    for (std::size_t g = 0; g < h; ++g) {
      for (const auto& q : r) {
        if (brep::contains(poly.holes[g], q) && !onBorder(poly.holes[g], q)) return false;
      }
      for (const auto& q : poly.holes[g]) {
        if (brep::contains(r, q) && !onBorder(r, q)) return false;
      }
    }
  }
  return true;
}

// Even-odd region of all rings, as strictly simple polygons with holes (Clipper, 1 nm grid).
std::vector<brep::Polygon2> repairPolygon(const brep::Polygon2& poly) {
  constexpr double kScale = 1e9;  // 1 nm: repaired vertices stay far inside snap_tol_m of their neighbours
  auto toPath = [&](const brep::Ring2& ring) {
    ClipperLib::Path path;
    for (const auto& q : ring) {
      path.emplace_back(static_cast<ClipperLib::cInt>(std::llround(q.x() * kScale)),
                        static_cast<ClipperLib::cInt>(std::llround(q.y() * kScale)));
    }
    return path;
  };
  auto toRing = [&](const ClipperLib::Path& path) {
    brep::Ring2 ring;
    for (const auto& p : path) ring.emplace_back(static_cast<double>(p.X) / kScale, static_cast<double>(p.Y) / kScale);
    return ring;
  };
  ClipperLib::Clipper clipper;
  clipper.StrictlySimple(true);
  clipper.PreserveCollinear(false);
  clipper.AddPath(toPath(poly.outer), ClipperLib::ptSubject, true);
  for (const auto& h : poly.holes) clipper.AddPath(toPath(h), ClipperLib::ptSubject, true);
  ClipperLib::PolyTree tree;
  clipper.Execute(ClipperLib::ctUnion, tree, ClipperLib::pftEvenOdd, ClipperLib::pftEvenOdd);
  std::vector<brep::Polygon2> out;
  std::vector<const ClipperLib::PolyNode*> stack(tree.Childs.begin(), tree.Childs.end());
  while (!stack.empty()) {
    const ClipperLib::PolyNode* node = stack.back();
    stack.pop_back();
    if (node->IsHole()) continue;
    brep::Polygon2 piece;
    piece.outer = toRing(node->Contour);
    for (const ClipperLib::PolyNode* hole : node->Childs) {
      piece.holes.push_back(toRing(hole->Contour));
      for (const ClipperLib::PolyNode* island : hole->Childs) stack.push_back(island);
    }
    out.push_back(std::move(piece));
  }
  return out;
}

// Keeps the outer loop and, in order, each hole that still fits with those kept before it.
brep::Polygon2 keepFittingHoles(const brep::Polygon2& piece, double touch_tol) {
  brep::Polygon2 kept{piece.outer, {}};
  for (const auto& hole : piece.holes) {
    kept.holes.push_back(hole);
    if (!validPolygon(kept, touch_tol)) kept.holes.pop_back();
  }
  return kept;
}

}  // namespace facet::recon::internal
