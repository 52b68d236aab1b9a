// η (paper 3.4): the face correspondence on geometry alone.
#include "facet/scene/correspondence.hpp"

#include <algorithm>
#include <cmath>

#include "facet/brep/geometry.hpp"

namespace facet::scene {

double faceRadius(const brep::BRep& model, const brep::Face& f) {
  double r = 0;
  const brep::Loop& loop = model.loops()[static_cast<std::size_t>(f.outer)];
  brep::Index h = loop.halfedge;
  for (brep::Index k = 0; k < loop.size; ++k) {
    const brep::HalfEdge& he = model.halfedges()[static_cast<std::size_t>(h)];
    r = std::max(r, (model.vertices()[static_cast<std::size_t>(he.origin)].position - f.centroid).norm());
    h = he.next;
  }
  return r;
}

// η in two steps: the cheap tests on planes and bounding spheres (radii given, so the detector can
// reuse them), then the overlap in f's plane (brep::intersectionArea).
bool planesAgree(const brep::Face& f, const brep::Face& g, const CorrespondenceParams& params, double cos_normal,
                 double radius_f, double radius_g) {
  return f.plane.normal.dot(g.plane.normal) >= cos_normal &&
         std::abs(f.plane.signedDistance(g.centroid)) <= params.plane_distance_max_m &&
         std::abs(g.plane.signedDistance(f.centroid)) <= params.plane_distance_max_m &&
         (f.centroid - g.centroid).norm() <= radius_f + radius_g;
}

bool overlapEnough(const brep::BRep& world, brep::Index f_index, const brep::BRep& current, const brep::Face& g,
                   const CorrespondenceParams& params) {
  const brep::Face& f = world.faces()[static_cast<std::size_t>(f_index)];
  // Per-thread polygons whose buffers are reused: no allocation per face pair once they are large enough.
  thread_local brep::FacePolygon fp;
  thread_local brep::Polygon2 gp;
  brep::facePolygon(world, f_index, fp);
  brep::projectedPolygon(current, g, fp.frame, gp);
  const double inter = brep::intersectionArea(fp.polygon, gp);
  return inter >= params.overlap_min * std::min(f.area_m2, g.area_m2);
}

bool correspond(const brep::Face& f, const brep::BRep& world, const brep::Face& g, const brep::BRep& current,
                const CorrespondenceParams& params) {
  return planesAgree(f, g, params, std::cos(params.normal_angle_max_rad), faceRadius(world, f),
                     faceRadius(current, g)) &&
         overlapEnough(world, world.findFace(f.id), current, g, params);
}

}  // namespace facet::scene
