#pragma once
// The benchmarks' Embree 3 peer of φ: a ray caster that fills a gpu::Projection with the conventions
// of gpu::projectReference (pixel centres at integer coordinates, back faces culled, depth along the
// optical axis, the limits: range, incidence, the stereo check against the right camera's depth at
// the same tolerance, the minimum face size), the approach of Open3D's RaycastingScene. Bench only.
#include <embree3/rtcore.h>

#include <vector>

#include "facet/brep/brep.hpp"
#include "facet/gpu/projection.hpp"
#include "facet/sensor/camera.hpp"

namespace facet::bench {

/// Casts one ray per pixel (and one to the right camera where a face is hit) on `threads` threads.
/// The scene is built from the B-Rep on every call, as the models change from view to view.
class EmbreeProjector {
 public:
  /// @param threads ray-casting threads; 0: std::thread::hardware_concurrency().
  explicit EmbreeProjector(unsigned threads = 0);
  ~EmbreeProjector();
  EmbreeProjector(const EmbreeProjector&) = delete;
  EmbreeProjector& operator=(const EmbreeProjector&) = delete;

  /// φ(model, T_world_cam, limits), as gpu::projectReference.
  gpu::Projection project(const brep::BRep& model, const sensor::StereoCamera& camera,
                          const Eigen::Isometry3d& T_world_cam, const sensor::SensorLimits& limits);
  /// φ(model, T_k, limits) for every pose into out[k] (resized), one scene for all.
  void projectMany(const brep::BRep& model, const sensor::StereoCamera& camera,
                   const std::vector<Eigen::Isometry3d>& T_world_cam, const sensor::SensorLimits& limits,
                   std::vector<gpu::Projection>& out);

 private:
  RTCDevice device_;
  unsigned threads_;
};

}  // namespace facet::bench
