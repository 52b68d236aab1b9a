// Simulated views for recognition tests and benchmarks: truth → N10 capture → reconstruction.
#include "facet/sim/recog_scene.hpp"

#include <cmath>

namespace facet::sim {

recon::TableConfig tableConfig(const TableSpec& table) {
  recon::TableConfig c;
  c.plane_world = {Eigen::Vector3d::UnitZ(), 0.0};
  const double x = table.size_x_m / 2, y = table.size_y_m / 2;
  c.extent_world = {{-x, -y, 0}, {x, -y, 0}, {x, y, 0}, {-x, y, 0}};
  return c;
}

SceneView captureView(const SceneState& state, const brep::ObjectDatabase& database, SimulatedN10& sensor,
                      const Eigen::Isometry3d& T_world_cam, std::uint64_t seed,
                      const recon::ReconstructParams& params) {
  const TruthScene truth = buildTruth(state, database);
  SceneView v;
  v.T_world_cam = T_world_cam;
  v.capture = sensor.capture(truth.brep, T_world_cam, seed);
  v.reconstruction = recon::reconstruct(v.capture.cloud, params, tableConfig(state.table), T_world_cam);
  return v;
}

std::vector<Eigen::Isometry3d> viewsAround(int count, double azimuth0_rad, double elevation_rad, double distance_m,
                                           const Eigen::Vector3d& target) {
  std::vector<Eigen::Isometry3d> out;
  for (int k = 0; k < count; ++k) {
    const double a = azimuth0_rad + 2.0 * 3.14159265358979323846 * k / std::max(count, 1);
    const Eigen::Vector3d eye =
        target + distance_m * Eigen::Vector3d(std::cos(elevation_rad) * std::cos(a),
                                              std::cos(elevation_rad) * std::sin(a), std::sin(elevation_rad));
    out.push_back(sensor::lookAt(eye, target));
  }
  return out;
}

}  // namespace facet::sim
