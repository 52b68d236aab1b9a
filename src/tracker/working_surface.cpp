// The working surface from a table file or a view: see working_surface.hpp.
#include "facet/tracker/working_surface.hpp"

#include <fmt/format.h>

#include <cmath>
#include <numbers>

#include "facet/core/error.hpp"
#include "facet/recon/io.hpp"

namespace facet {

brep::FaceInput workingSurfaceFromFile(const std::filesystem::path& table_file) {
  const recon::TableConfig t = recon::loadTableConfig(table_file);
  brep::FaceInput table;
  table.working_surface = true;
  table.outer = t.extent_world;
  table.plane = t.plane_world;
  return table;
}

brep::FaceInput workingSurfaceFromView(const recon::OrganizedCloud& cloud_cam, const Eigen::Isometry3d& T_world_cam,
                                       const recon::ReconstructParams& params, const std::string& view) {
  const recon::ReconstructResult r = recon::reconstruct(cloud_cam, params, std::nullopt, T_world_cam);
  const brep::Face* best = nullptr;
  for (const auto& f : r.brep.faces()) {
    if (std::abs(f.plane.normal.z()) < std::cos(10.0 * std::numbers::pi / 180.0)) continue;
    if (best == nullptr || f.area_m2 > best->area_m2) best = &f;
  }
  if (best == nullptr) {
    throw Error(fmt::format(
        "the view {} shows no horizontal plane (normal within 10 deg of world z) to take as the table; give a table "
        "file",
        view));
  }
  brep::FaceInput table;
  table.working_surface = true;
  table.outer = r.brep.loopPoints(best->outer);
  brep::Plane plane = best->plane;
  if (plane.normal.z() < 0) plane = {-plane.normal, -plane.offset_m};
  table.plane = plane;
  return table;
}

}  // namespace facet
