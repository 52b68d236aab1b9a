#pragma once
/// @file
/// Geometry of planar faces in their plane frame: 2D polygons with holes, area, centroid,
/// point-in-polygon, booleans (Clipper) and triangulation (GLU tessellator).

#include <facet/brep/brep.hpp>

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <limits>
#include <cstdint>
#include <vector>

namespace facet::brep {

using Ring2 = std::vector<Eigen::Vector2d>;

/// A 2D polygon with holes. Outer ring counter-clockwise, holes clockwise (normalised by the
/// functions that produce one).
struct Polygon2 {
  Ring2 outer;
  std::vector<Ring2> holes;
};

/// Orthonormal frame of a plane: p = origin + u * x + v * y, with u × v = normal.
struct PlaneFrame {
  Eigen::Vector3d origin;
  Eigen::Vector3d u;
  Eigen::Vector3d v;
  Eigen::Vector3d normal;

  static PlaneFrame of(const Plane& plane, const Eigen::Vector3d& near_point);
  Eigen::Vector2d toPlane(const Eigen::Vector3d& p) const;
  Eigen::Vector3d toWorld(const Eigen::Vector2d& q) const;
};

/// Signed area of a ring (positive for counter-clockwise).
double signedArea(const Ring2& ring);
/// Area of outer minus holes.
double area(const Polygon2& polygon);
/// Area-weighted centroid of the polygon with its holes.
Eigen::Vector2d centroid(const Polygon2& polygon);
/// Point inside the outer ring and outside every hole (points on a border count as inside).
bool contains(const Polygon2& polygon, const Eigen::Vector2d& q);
bool contains(const Ring2& ring, const Eigen::Vector2d& q);
/// Distance of p from a closed ring of points (its segments, the last back to the first), in the plane
/// (Eigen::Vector2d) or in space (Eigen::Vector3d); infinity for an empty ring.
template <class Point>
double distanceToRing(const Point& p, const std::vector<Point>& ring) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < ring.size(); ++i) {
    const Point& s0 = ring[i];
    const Point d = ring[(i + 1) % ring.size()] - s0;
    const double t = std::clamp((p - s0).dot(d) / std::max(d.squaredNorm(), 1e-30), 0.0, 1.0);
    best = std::min(best, (s0 + t * d - p).norm());
  }
  return best;
}
/// True when two segments of the ring (not neighbours) intersect or touch.
bool selfIntersects(const Ring2& ring);
/// Newell normal of a 3D loop (unit; zero when degenerate) and its plane.
Eigen::Vector3d newellNormal(const std::vector<Eigen::Vector3d>& loop);

/// Polygon booleans with holes (Clipper, integer coordinates at 1 µm resolution).
std::vector<Polygon2> unite(const std::vector<Polygon2>& polygons);
std::vector<Polygon2> intersect(const Polygon2& a, const Polygon2& b);
std::vector<Polygon2> subtract(const Polygon2& a, const Polygon2& b);
double totalArea(const std::vector<Polygon2>& polygons);
/// The polygon grown by `delta_m` (shrunk where negative): every border moved outward along its
/// normal, mitred corners (Clipper's offset; a grown hole can close, a shrunk polygon can split).
std::vector<Polygon2> grow(const Polygon2& polygon, double delta_m);
/// Area of a ∩ b, exact up to rounding and without allocating once its per-thread buffer is large
/// enough (Green's integral over the borders inside each other; a border both share counts once).
/// Equals totalArea(intersect(a, b)) within Clipper's 1 µm grid.
double intersectionArea(const Polygon2& a, const Polygon2& b);

/// Triangles of a polygon with holes, as indices into `points`, which the call fills with the ring
/// vertices (plus any the tessellator had to add). Counter-clockwise triangles.
struct Triangulation {
  std::vector<Eigen::Vector2d> points;
  std::vector<std::array<std::uint32_t, 3>> triangles;
};
Triangulation triangulate(const Polygon2& polygon);
/// The same into `out`, reusing its buffers: no C++ heap allocation once they are large enough (a
/// polygon that needs the tessellator allocates inside GLU, with malloc).
void triangulate(const Polygon2& polygon, Triangulation& out);

/// A face of a B-Rep in its own plane frame.
struct FacePolygon {
  PlaneFrame frame;
  Polygon2 polygon;
};
FacePolygon facePolygon(const BRep& brep, Index face_index);
/// The same into `out`, reusing its rings' buffers.
void facePolygon(const BRep& brep, Index face_index, FacePolygon& out);
/// The loops of `face` (of `brep`) in another plane's frame: outer and holes as stored, projected.
Polygon2 projectedPolygon(const BRep& brep, const Face& face, const PlaneFrame& frame);
/// The same into `out`, reusing its rings' buffers.
void projectedPolygon(const BRep& brep, const Face& face, const PlaneFrame& frame, Polygon2& out);

/// Triangles of every face of a B-Rep in 3D, with the face each triangle belongs to.
struct TriangleMesh {
  std::vector<Eigen::Vector3f> positions;
  std::vector<std::uint32_t> indices;  ///< 3 per triangle
  std::vector<Index> triangle_face;    ///< face index per triangle
};
TriangleMesh triangulate(const BRep& brep);

}  // namespace facet::brep
