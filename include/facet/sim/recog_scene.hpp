#pragma once
/// @file
/// Scenes for testing and benchmarking recognition: database models on the table, seen by the
/// simulated N10 from one or more camera poses and reconstructed, as the recogniser would get them
/// from a real camera (the recogniser never sees the truth; tests and benchmarks score against it).

#include <facet/brep/database.hpp>
#include <facet/recon/reconstruct.hpp>
#include <facet/sim/scene.hpp>
#include <facet/sim/sensor.hpp>

#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

namespace facet::sim {

/// The table top as the reconstruction's table prior (world frame, normal +z, top at z = 0).
recon::TableConfig tableConfig(const TableSpec& table);

/// One simulated view of a scene: the truth, the N10 capture and its reconstruction (world frame,
/// the table as the working surface).
struct SceneView {
  Eigen::Isometry3d T_world_cam = Eigen::Isometry3d::Identity();
  Capture capture;
  recon::ReconstructResult reconstruction;
};

/// Captures `state` from `T_world_cam` with `sensor` (noise drawn from `seed`) and reconstructs it.
SceneView captureView(const SceneState& state, const brep::ObjectDatabase& database, SimulatedN10& sensor,
                      const Eigen::Isometry3d& T_world_cam, std::uint64_t seed,
                      const recon::ReconstructParams& params = {});

/// Camera poses around the table centre, `count` of them at equal azimuths starting at `azimuth0_rad`,
/// `distance_m` from `target` and `elevation_rad` above the table (looking at `target`).
std::vector<Eigen::Isometry3d> viewsAround(int count, double azimuth0_rad = -0.5 * 3.14159265358979323846,
                                           double elevation_rad = 0.75, double distance_m = 0.65,
                                           const Eigen::Vector3d& target = {0.0, 0.08, 0.0});

}  // namespace facet::sim
