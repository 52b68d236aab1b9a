#pragma once
/// @file
/// The working surface (the table top) as TrackerConfig::working_surface, from a table file or found
/// in a view: what `facet track --table`, facet_node's ~table and facet.Tracker(table=) read.

#include <facet/brep/brep.hpp>
#include <facet/recon/cloud.hpp>
#include <facet/recon/reconstruct.hpp>

#include <Eigen/Geometry>
#include <filesystem>
#include <string>

namespace facet {

/// The table of a table file (recon::loadTableConfig: its plane and extent in the world frame).
/// Throws facet::Error (kInvalidFile) naming the file.
brep::FaceInput workingSurfaceFromFile(const std::filesystem::path& table_file);

/// The largest face of the view's reconstruction (`params`, in the world frame by `T_world_cam`) whose
/// normal lies within 10° of world z, its plane turned to face up. Throws facet::Error naming `view`
/// when the view shows no such plane.
brep::FaceInput workingSurfaceFromView(const recon::OrganizedCloud& cloud_cam, const Eigen::Isometry3d& T_world_cam,
                                       const recon::ReconstructParams& params, const std::string& view);

}  // namespace facet
