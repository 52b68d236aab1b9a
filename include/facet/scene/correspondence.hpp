#pragma once
/// @file
/// The correspondence η(f, g) of two faces (paper 3.4): a face f of one B-Rep and a face g of another
/// are the same surface when their planes agree (normals within normal_angle_max_rad, each centroid
/// within plane_distance_max_m of the other's plane, bounding spheres touching) and they overlap (the
/// intersection of f and g projected into f's plane covers overlap_min of the smaller face). A pure
/// relation on geometry: change, update, recog, nbv and sim all use it.

#include <facet/brep/brep.hpp>

#include <numbers>

namespace facet::scene {

struct CorrespondenceParams {
  double normal_angle_max_rad = 5.0 * std::numbers::pi / 180.0;
  double plane_distance_max_m = 0.01;
  double overlap_min = 0.5;  ///< intersection area over the smaller face's area
};

/// η(f, g) on geometry alone: planesAgree with the faces' radii, then overlapEnough.
bool correspond(const brep::Face& f, const brep::BRep& world, const brep::Face& g, const brep::BRep& current,
                const CorrespondenceParams& params);

/// The two steps of η, for a caller that tests many pairs and keeps the radii and cos(normal_angle_max_rad).
/// Largest distance of f's outer loop from its centroid (the radius of its bounding sphere about the centroid).
double faceRadius(const brep::BRep& model, const brep::Face& f);
/// The cheap test on planes and bounding spheres.
bool planesAgree(const brep::Face& f, const brep::Face& g, const CorrespondenceParams& params, double cos_normal,
                 double radius_f, double radius_g);
/// The overlap in f's plane (f = world.faces()[f_index]) with Clipper.
bool overlapEnough(const brep::BRep& world, brep::Index f_index, const brep::BRep& current, const brep::Face& g,
                   const CorrespondenceParams& params);

}  // namespace facet::scene
