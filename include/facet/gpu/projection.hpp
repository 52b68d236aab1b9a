#pragma once
/// @file
/// The CPU reference of the projection φ(B, T, L) (the result type is scene::Projection).

#include <facet/brep/brep.hpp>
#include <facet/scene/projection.hpp>
#include <facet/sensor/camera.hpp>

namespace facet::gpu {

/// CPU reference rasteriser of φ with the same conventions as the GPU projector (pixel centres,
/// back-face culling, depth, limits). Used by tests and benchmarks, and as a fallback without a GPU.
/// @param T_world_cam pose of the left camera, mapping camera-frame points into the world frame.
scene::Projection projectReference(const brep::BRep& brep, const sensor::StereoCamera& camera,
                                   const Eigen::Isometry3d& T_world_cam, const sensor::SensorLimits& limits);

}  // namespace facet::gpu
