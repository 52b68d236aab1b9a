#pragma once
/// @file
/// Builders for common shapes, used by tests, the sample scene and the object database.
/// Object frames: the footprint lies in the x-y plane at z = 0 and the solid extends to +z.

#include <facet/brep/brep.hpp>
#include <facet/brep/geometry.hpp>

#include <vector>

namespace facet::brep::shapes {

/// Faces of a box of `size_m` (x, y, z), centred on the z axis, standing on z = 0.
std::vector<FaceInput> box(const Eigen::Vector3d& size_m,
                           const Eigen::Isometry3d& T_world_object = Eigen::Isometry3d::Identity(),
                           bool with_bottom = true);

/// Faces of a prism: `footprint` (with holes: frames, slots) extruded to `height_m`. Hole walls face
/// into the hole.
std::vector<FaceInput> prism(const Polygon2& footprint, double height_m,
                             const Eigen::Isometry3d& T_world_object = Eigen::Isometry3d::Identity(),
                             bool with_bottom = true);

/// Regular n-gon of circumradius r, counter-clockwise (prisms standing in for round parts).
Ring2 regularPolygon(int sides, double radius_m);
/// Axis-aligned rectangle centred at the origin, counter-clockwise.
Ring2 rectangle(double size_x_m, double size_y_m);
/// L, T and U footprints inside a w × d bounding box with arm thickness t.
Ring2 lShape(double w_m, double d_m, double t_m);
Ring2 tShape(double w_m, double d_m, double t_m);
Ring2 uShape(double w_m, double d_m, double t_m);

/// An object standing on the table: its footprint, height and pose on the table (x, y, yaw).
struct TableObject {
  Polygon2 footprint;
  double height_m = 0.1;
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
  std::optional<std::uint32_t> hypothesis;
};

/// A scene: the table top (working surface, centred at the origin in the plane z = 0, normal +z)
/// with a hole under every object, and the objects without bottom faces, so each object's walls
/// are neighbours of the table. Objects must not overlap each other or the table border.
std::vector<FaceInput> tableScene(double table_x_m, double table_y_m, const std::vector<TableObject>& objects);

/// The sample scene of the demo: three boxes and an L-block on a 1.2 m × 0.8 m table.
std::vector<TableObject> sampleObjects();

}  // namespace facet::brep::shapes
