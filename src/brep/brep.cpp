// Queries on a built B-Rep and the operations that make a new one from it.
#include "facet/brep/brep.hpp"

#include <fmt/format.h>

#include <algorithm>

#include "brep/internal.hpp"
#include "facet/core/error.hpp"

namespace facet::brep {

std::size_t BRep::numEdges() const {
  std::size_t n = 0;
  for (std::size_t h = 0; h < halfedges_.size(); ++h) {
    const Index t = halfedges_[h].twin;
    if (t == kInvalid || static_cast<std::size_t>(t) > h) ++n;
  }
  return n;
}

Index BRep::findFace(FaceId id) const {
  auto it = std::lower_bound(id_index_.begin(), id_index_.end(), std::make_pair(id, Index{-1}));
  return it != id_index_.end() && it->first == id ? it->second : kInvalid;
}

const Face& BRep::face(FaceId id) const {
  const Index i = findFace(id);
  if (i == kInvalid) throw Error(fmt::format("no face with ID {}", id));
  return faces_[static_cast<std::size_t>(i)];
}

std::vector<Eigen::Vector3d> BRep::loopPoints(Index loop) const {
  const Loop& l = loops_[static_cast<std::size_t>(loop)];
  std::vector<Eigen::Vector3d> pts;
  pts.reserve(static_cast<std::size_t>(l.size));
  Index h = l.halfedge;
  for (Index k = 0; k < l.size; ++k) {
    const HalfEdge& he = halfedges_[static_cast<std::size_t>(h)];
    pts.push_back(vertices_[static_cast<std::size_t>(he.origin)].position);
    h = he.next;
  }
  return pts;
}

bool BRep::neighbor(FaceId f, FaceId g) const {
  const Index a = findFace(f);
  const Index b = findFace(g);
  if (a == kInvalid || b == kInvalid) return false;
  const auto& list = adjacency_[static_cast<std::size_t>(a)];
  return std::binary_search(list.begin(), list.end(), b);
}

std::vector<FaceId> BRep::neighbors(FaceId f) const {
  std::vector<FaceId> out;
  const Index a = findFace(f);
  if (a == kInvalid) return out;
  for (Index b : adjacency_[static_cast<std::size_t>(a)]) out.push_back(faces_[static_cast<std::size_t>(b)].id);
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<FaceInput> BRep::faceInputs() const {
  std::vector<FaceInput> out;
  out.reserve(faces_.size());
  for (const Face& f : faces_) {
    FaceInput in;
    in.id = f.id;
    in.plane = f.plane;
    in.support = f.support;
    in.working_surface = f.working_surface;
    in.hypothesis = f.hypothesis;
    in.outer = loopPoints(f.outer);
    for (Index h : f.holes) in.holes.push_back(loopPoints(h));
    out.push_back(std::move(in));
  }
  return out;
}

BRep BRep::transformed(const Eigen::Isometry3d& T) const {
  const Eigen::Matrix3d R = T.linear();
  if (!T.matrix().allFinite() || !(R.transpose() * R).isIdentity(1e-6) || R.determinant() < 0) {
    throw Error("transformed: T is not a rigid transform (rotation must be orthonormal with determinant +1)");
  }
  BRep out = *this;
  for (Vertex& v : out.vertices_) v.position = T * v.position;
  for (Face& f : out.faces_) {
    f.plane.normal = T.linear() * f.plane.normal;
    f.plane.offset_m = f.plane.normal.dot(T * f.centroid);
  }
  out.finish();  // area and centroid from the moved loops, exactly as a rebuild computes them
  return out;
}

FaceId BRep::nextId() const { return id_index_.empty() ? 0 : id_index_.back().first + 1; }

}  // namespace facet::brep
