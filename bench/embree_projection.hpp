#pragma once
// The benchmarks' Embree 3 peer of φ: a ray caster that fills a scene::Projection with the conventions
// of gpu::projectReference (pixel centres at integer coordinates, back faces culled, depth along the
// optical axis, the limits: range, incidence, the stereo check against the right camera's depth at
// the same tolerance, the minimum face size), the approach of Open3D's RaycastingScene. Bench only.
#include <embree3/rtcore.h>

#include <memory>
#include <vector>

#include "facet/brep/brep.hpp"
#include "facet/gpu/projection.hpp"
#include "facet/sensor/camera.hpp"

namespace facet::bench {

/// Share of pixels with the same face ID, and with the same flags, that the benchmarks require of
/// this peer against projectReference before they time it. Measured ≥ 99.9956 % on bench_nbv's world
/// and ≥ 99.9997 % on bench_projection's scenes; without back-face culling it falls to 99.05 %.
inline constexpr double kAgreementShareMin = 0.999;

/// Casts one ray per pixel of the left camera and, with the stereo check, of the right one, in
/// packets of 8 along a row (rtcIntersect8: 113 → 87 ms for 64 views of 188 × 120 on 2 threads;
/// packets of 16 gave nothing more), on `threads` threads over bands of rows. The scene is built
/// from the B-Rep on every call, as the models change from view to view.
///
/// Against projectReference, measured: bench_projection's box grids at 752 × 480 agree on 100 %
/// (20, 200 faces) and 99.9997 % (2,000 faces) of pixels in face ID and in flags; bench_nbv's
/// reconstructed world (34 faces) from its 16–256 candidate views at 188 × 120 and 376 × 240 on
/// at least 99.9989 % (face IDs) and 99.9956 % (flags) in every view (bench_nbv's
/// face_id_agree_min, flags_agree_min). Without the back-face culling the worst of 64 views drops to
/// 99.27 % / 99.05 %.
class EmbreeProjector {
 public:
  /// @param threads ray-casting threads; 0: std::thread::hardware_concurrency().
  explicit EmbreeProjector(unsigned threads = 0);
  ~EmbreeProjector();
  EmbreeProjector(const EmbreeProjector&) = delete;
  EmbreeProjector& operator=(const EmbreeProjector&) = delete;

  /// φ(model, T_world_cam, limits), as gpu::projectReference.
  scene::Projection project(const brep::BRep& model, const sensor::StereoCamera& camera,
                            const Eigen::Isometry3d& T_world_cam, const sensor::SensorLimits& limits);
  /// φ(model, T_k, limits) for every pose into out[k] (resized), one scene for all.
  void projectMany(const brep::BRep& model, const sensor::StereoCamera& camera,
                   const std::vector<Eigen::Isometry3d>& T_world_cam, const sensor::SensorLimits& limits,
                   std::vector<scene::Projection>& out);
  /// φ(world) and φ(current) from one pose into outputs the caller keeps, as the projectors'
  /// projectPair: the world's scene (triangles and BVH) is kept while its revision stays, the
  /// current model's is built on every call; both views' rows are cast in one parallel loop.
  void projectPair(const brep::BRep& world, const brep::BRep& current, const sensor::StereoCamera& camera,
                   const Eigen::Isometry3d& T_world_cam, const sensor::SensorLimits& limits,
                   scene::Projection& world_out, scene::Projection& current_out);

 private:
  struct WorldCache;
  RTCDevice device_;
  unsigned threads_;
  std::unique_ptr<WorldCache> world_;
};

}  // namespace facet::bench
