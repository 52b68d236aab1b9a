// Plane frames and the faces of a B-Rep seen in their own plane.
#include "facet/brep/geometry.hpp"

namespace facet::brep {

PlaneFrame PlaneFrame::of(const Plane& plane, const Eigen::Vector3d& near_point) {
  PlaneFrame f;
  f.normal = plane.normal.normalized();
  f.origin = near_point - plane.signedDistance(near_point) * f.normal;
  // u along the world axis least aligned with the normal, so the frame is well conditioned.
  Eigen::Index axis = 0;
  f.normal.cwiseAbs().minCoeff(&axis);
  const Eigen::Vector3d seed = Eigen::Vector3d::Unit(axis);
  f.u = (seed - seed.dot(f.normal) * f.normal).normalized();
  f.v = f.normal.cross(f.u);
  return f;
}

Eigen::Vector2d PlaneFrame::toPlane(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d d = p - origin;
  return {d.dot(u), d.dot(v)};
}

Eigen::Vector3d PlaneFrame::toWorld(const Eigen::Vector2d& q) const { return origin + q.x() * u + q.y() * v; }

Eigen::Vector3d newellNormal(const std::vector<Eigen::Vector3d>& loop) {
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  const std::size_t count = loop.size();
  for (std::size_t i = 0; i < count; ++i) {
    const Eigen::Vector3d& a = loop[i];
    const Eigen::Vector3d& b = loop[(i + 1) % count];
    n.x() += (a.y() - b.y()) * (a.z() + b.z());
    n.y() += (a.z() - b.z()) * (a.x() + b.x());
    n.z() += (a.x() - b.x()) * (a.y() + b.y());
  }
  const double norm = n.norm();
  return norm > 0 ? Eigen::Vector3d(n / norm) : Eigen::Vector3d::Zero();
}

namespace {

// The loop's points in the frame's plane into `ring` (its buffer reused).
void ringInPlane(const BRep& brep, Index loop_index, const PlaneFrame& frame, Ring2& ring) {
  const Loop& loop = brep.loops()[static_cast<std::size_t>(loop_index)];
  ring.clear();
  Index h = loop.halfedge;
  for (Index k = 0; k < loop.size; ++k) {
    const HalfEdge& he = brep.halfedges()[static_cast<std::size_t>(h)];
    ring.push_back(frame.toPlane(brep.vertices()[static_cast<std::size_t>(he.origin)].position));
    h = he.next;
  }
}

// The rings of `face` in `frame` into `out`; rings `out` has beyond the face's holes go to
// *spare_rings, and come from there first when it needs more (null: plain resizing).
void fillPolygon(const BRep& brep, const Face& face, const PlaneFrame& frame, Polygon2& out,
                 std::vector<Ring2>* spare_rings) {
  ringInPlane(brep, face.outer, frame, out.outer);
  auto& holes = out.holes;
  if (spare_rings == nullptr) {
    holes.resize(face.holes.size());
  } else {
    std::vector<Ring2>& spare = *spare_rings;
    while (holes.size() > face.holes.size()) {
      spare.push_back(std::move(holes.back()));
      holes.pop_back();
    }
    while (holes.size() < face.holes.size()) {
      if (spare.empty()) {
        holes.emplace_back();
      } else {
        holes.push_back(std::move(spare.back()));
        spare.pop_back();
      }
    }
  }
  for (std::size_t k = 0; k < face.holes.size(); ++k) ringInPlane(brep, face.holes[k], frame, holes[k]);
}

// The face in its own plane frame into `out` (rings as fillPolygon).
void fillFacePolygon(const BRep& brep, Index face_index, FacePolygon& out, std::vector<Ring2>* spare_rings) {
  const Face& face = brep.faces()[static_cast<std::size_t>(face_index)];
  const Loop& outer = brep.loops()[static_cast<std::size_t>(face.outer)];
  const Eigen::Vector3d& first =
      brep.vertices()[static_cast<std::size_t>(brep.halfedges()[static_cast<std::size_t>(outer.halfedge)].origin)]
          .position;
  out.frame = PlaneFrame::of(face.plane, first);
  fillPolygon(brep, face, out.frame, out.polygon, spare_rings);
}

}  // namespace

FacePolygon facePolygon(const BRep& brep, Index face_index) {
  FacePolygon fp;
  fillFacePolygon(brep, face_index, fp, nullptr);
  return fp;
}

void facePolygon(const BRep& brep, Index face_index, FacePolygon& out) {
  // Rings a face with fewer holes does not need wait (per thread) for the next face with more, so a
  // polygon filled face after face keeps every ring's buffer.
  thread_local std::vector<Ring2> spare;
  fillFacePolygon(brep, face_index, out, &spare);
}

Polygon2 projectedPolygon(const BRep& brep, const Face& face, const PlaneFrame& frame) {
  Polygon2 p;
  fillPolygon(brep, face, frame, p, nullptr);
  return p;
}

void projectedPolygon(const BRep& brep, const Face& face, const PlaneFrame& frame, Polygon2& out) {
  thread_local std::vector<Ring2> spare;  // as facePolygon's
  fillPolygon(brep, face, frame, out, &spare);
}

}  // namespace facet::brep
