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

FacePolygon facePolygon(const BRep& brep, Index face_index) {
  const Face& face = brep.faces()[static_cast<std::size_t>(face_index)];
  const auto outer = brep.loopPoints(face.outer);
  FacePolygon fp{PlaneFrame::of(face.plane, outer.front()), {}};
  fp.polygon.outer.reserve(outer.size());
  for (const auto& p : outer) fp.polygon.outer.push_back(fp.frame.toPlane(p));
  for (Index hole : face.holes) {
    Ring2 ring;
    for (const auto& p : brep.loopPoints(hole)) ring.push_back(fp.frame.toPlane(p));
    fp.polygon.holes.push_back(std::move(ring));
  }
  return fp;
}

Polygon2 projectedPolygon(const BRep& brep, const Face& face, const PlaneFrame& frame) {
  Polygon2 p;
  for (const auto& x : brep.loopPoints(face.outer)) p.outer.push_back(frame.toPlane(x));
  for (Index h : face.holes) {
    Ring2 ring;
    for (const auto& x : brep.loopPoints(h)) ring.push_back(frame.toPlane(x));
    p.holes.push_back(std::move(ring));
  }
  return p;
}

}  // namespace facet::brep
