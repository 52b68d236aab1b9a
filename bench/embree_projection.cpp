#include "embree_projection.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <memory>
#include <thread>

#include "facet/core/error.hpp"
#include "gpu/mesh.hpp"

namespace facet::bench {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr std::uint32_t kNoIndex = UINT32_MAX;
constexpr int kBandRows = 8;  // rows per work item: enough items to balance 2–16 threads on one view

// The rasterisers draw front faces only, so a hit on a triangle facing away from the ray is no hit
// (Embree would otherwise stop at it and hide a front face behind it).
void cullBackFaces(const RTCFilterFunctionNArguments* args) {
  const auto* normals = static_cast<const Eigen::Vector3f*>(args->geometryUserPtr);
  for (unsigned i = 0; i < args->N; ++i) {
    if (args->valid[i] != -1) continue;
    const Eigen::Vector3f d(RTCRayN_dir_x(args->ray, args->N, i), RTCRayN_dir_y(args->ray, args->N, i),
                            RTCRayN_dir_z(args->ray, args->N, i));
    if (normals[RTCHitN_primID(args->hit, args->N, i)].dot(d) >= 0) args->valid[i] = 0;
  }
}

// The projectors' triangles in an Embree scene, with the normals their winding gives.
class Scene {
 public:
  Scene(RTCDevice device, const brep::BRep& model)
      : mesh_(gpu::internal::buildMesh(model)), scene_(rtcNewScene(device)) {
    const std::size_t nt = mesh_.indices.size() / 3;
    if (nt > 0) attach(device, nt);
    rtcCommitScene(scene_);
  }
  ~Scene() { rtcReleaseScene(scene_); }
  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;

  RTCScene handle() const { return scene_; }
  std::uint32_t faceOf(unsigned triangle) const { return mesh_.vertex_face[mesh_.indices[3 * triangle]]; }
  std::size_t degenerateFaces() const { return mesh_.degenerate_faces; }

 private:
  Eigen::Vector3f vertex(std::uint32_t v) const {
    return {mesh_.positions[3 * v], mesh_.positions[3 * v + 1], mesh_.positions[3 * v + 2]};
  }

  void attach(RTCDevice device, std::size_t nt) {
    normals_.resize(nt);
    for (std::size_t t = 0; t < nt; ++t) {
      const Eigen::Vector3f p0 = vertex(mesh_.indices[3 * t]);
      normals_[t] = (vertex(mesh_.indices[3 * t + 1]) - p0).cross(vertex(mesh_.indices[3 * t + 2]) - p0);
    }
    RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                          3 * sizeof(float), mesh_.vertex_face.size()));
    auto* idx = static_cast<unsigned*>(
        rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), nt));
    std::copy(mesh_.positions.begin(), mesh_.positions.end(), v);
    std::copy(mesh_.indices.begin(), mesh_.indices.end(), idx);
    rtcSetGeometryUserData(geom, normals_.data());
    rtcSetGeometryIntersectFilterFunction(geom, cullBackFaces);
    rtcCommitGeometry(geom);
    rtcAttachGeometry(scene_, geom);
    rtcReleaseGeometry(geom);
  }

  gpu::internal::ProjectionMesh mesh_;
  std::vector<Eigen::Vector3f> normals_;  // per triangle, (p1 − p0) × (p2 − p0)
  RTCScene scene_;
};

// One camera of a view: rays through pixel centres, direction with unit camera z so t is the depth.
struct Eye {
  Eigen::Matrix3f R_world_cam;
  Eigen::Vector3f origin;

  Eye(const Eigen::Isometry3d& T_world_cam)
      : R_world_cam(T_world_cam.linear().cast<float>()), origin(T_world_cam.translation().cast<float>()) {}
};

constexpr int kPacket = 8;  // rays per rtcIntersect8: neighbouring pixels of a row (coherent rays)

// Along the rays through pixels (i, j), i < width, of one camera: the depth (camera z) of the first
// front face into z[i] (kInf where none) and its triangle into triangle[i].
void castRow(RTCScene scene, const Eye& eye, const sensor::PinholeCamera& cam, int j, std::vector<float>& z,
             std::vector<unsigned>& triangle) {
  const auto fx = static_cast<float>(cam.fx), cx = static_cast<float>(cam.cx);
  const float y = (static_cast<float>(j) - static_cast<float>(cam.cy)) / static_cast<float>(cam.fy);
  RTCRayHit8 rh;  // 32-byte aligned by its declaration
  alignas(32) int valid[kPacket];
  for (int i0 = 0; i0 < cam.width; i0 += kPacket) {
    for (int l = 0; l < kPacket; ++l) {
      valid[l] = i0 + l < cam.width ? -1 : 0;
      const Eigen::Vector3f d = eye.R_world_cam * Eigen::Vector3f((static_cast<float>(i0 + l) - cx) / fx, y, 1.0f);
      rh.ray.org_x[l] = eye.origin.x();
      rh.ray.org_y[l] = eye.origin.y();
      rh.ray.org_z[l] = eye.origin.z();
      rh.ray.dir_x[l] = d.x();
      rh.ray.dir_y[l] = d.y();
      rh.ray.dir_z[l] = d.z();
      rh.ray.tnear[l] = static_cast<float>(gpu::internal::kNear_m);  // the rasterisers' near plane, as t = z
      rh.ray.tfar[l] = kInf;
      rh.ray.time[l] = 0.0f;
      rh.ray.mask[l] = 0xFFFFFFFFu;
      rh.ray.id[l] = 0;
      rh.ray.flags[l] = 0;
      rh.hit.geomID[l] = RTC_INVALID_GEOMETRY_ID;
    }
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    rtcIntersect8(valid, scene, &ctx, &rh);
    for (int l = 0; l < kPacket && i0 + l < cam.width; ++l) {
      const bool hit = rh.hit.geomID[l] != RTC_INVALID_GEOMETRY_ID;
      z[static_cast<std::size_t>(i0 + l)] = hit ? rh.ray.tfar[l] : kInf;
      triangle[static_cast<std::size_t>(i0 + l)] = hit ? rh.hit.primID[l] : RTC_INVALID_GEOMETRY_ID;
    }
  }
}

// Everything one view's rows need, fixed for the call.
struct ViewJob {
  const Scene& scene;
  const brep::BRep& model;
  const sensor::StereoCamera& camera;
  const sensor::SensorLimits& limits;
  Eye left, right;
  std::vector<Eigen::Vector3f> normals_cam;  // the faces' plane normals in the left camera frame
  std::vector<std::uint32_t> face;           // face index per pixel, kNoIndex where none
  scene::Projection& out;

  ViewJob(const Scene& s, const brep::BRep& m, const sensor::StereoCamera& c, const Eigen::Isometry3d& T_world_cam,
          const sensor::SensorLimits& l, scene::Projection& o)
      : scene(s), model(m), camera(c), limits(l), left(T_world_cam), right(T_world_cam * c.T_left_right), out(o) {
    const Eigen::Matrix3f R_cam_world = left.R_world_cam.transpose();
    normals_cam.reserve(m.faces().size());
    for (const auto& f : m.faces()) normals_cam.push_back(R_cam_world * f.plane.normal.cast<float>());
    const std::size_t n = static_cast<std::size_t>(c.left.width) * static_cast<std::size_t>(c.left.height);
    face.assign(n, kNoIndex);
    out.width = c.left.width;
    out.height = c.left.height;
    out.face_id.assign(n, brep::kNoFace);
    out.depth_m.assign(n, kInf);
    out.flags.assign(n, 0);
    out.face_pixels.assign(m.faces().size(), 0);
    out.degenerate_faces = s.degenerateFaces();
  }

  // Rows [j0, j1): face, depth and the limits' flags (the minimum size comes after all rows).
  void castRows(int j0, int j1) {
    const sensor::PinholeCamera& cam = camera.left;  // rectified: the right camera has the same intrinsics
    const auto width = static_cast<std::size_t>(cam.width);
    std::vector<float> z(width), right_z(width, kInf);
    std::vector<unsigned> triangle(width), right_triangle(width);
    for (int j = j0; j < j1; ++j) {
      castRow(scene.handle(), left, cam, j, z, triangle);
      if (limits.stereo_check) castRow(scene.handle(), right, cam, j, right_z, right_triangle);
      for (int i = 0; i < cam.width; ++i) {
        if (triangle[static_cast<std::size_t>(i)] == RTC_INVALID_GEOMETRY_ID) continue;
        const std::size_t k = out.index(i, j);
        const float zi = z[static_cast<std::size_t>(i)];
        face[k] = scene.faceOf(triangle[static_cast<std::size_t>(i)]);
        out.face_id[k] = model.faces()[face[k]].id;
        out.depth_m[k] = zi;
        const Eigen::Vector3f p((static_cast<float>(i) - static_cast<float>(cam.cx)) / static_cast<float>(cam.fx) * zi,
                                (static_cast<float>(j) - static_cast<float>(cam.cy)) / static_cast<float>(cam.fy) * zi,
                                zi);
        out.flags[k] = flagsAt(p, face[k], right_z);
      }
    }
  }

  // The limits at camera-frame point p of face f, as projectReference applies them; right_z is the
  // right camera's depth along p's row.
  std::uint8_t flagsAt(const Eigen::Vector3f& p, std::uint32_t f, const std::vector<float>& right_z) const {
    const float z = p.z();
    std::uint8_t flags = 0;
    if (z < static_cast<float>(limits.range_min_m) || z > static_cast<float>(limits.range_max_m))
      flags |= scene::kOutOfRange;
    if (-normals_cam[f].dot(p.normalized()) < static_cast<float>(std::cos(limits.incidence_max_rad)))
      flags |= scene::kGrazing;
    if (limits.stereo_check && !rightSees(p, right_z)) flags |= scene::kStereoShadow;
    return flags == 0 ? static_cast<std::uint8_t>(scene::kMeasurable) : flags;
  }

  // The right camera's depth at the pixel nearest p's image there, against the stereo tolerance.
  bool rightSees(const Eigen::Vector3f& p, const std::vector<float>& right_z) const {
    const sensor::PinholeCamera& cam = camera.left;
    const float ur = static_cast<float>(cam.fx) * (p.x() - static_cast<float>(camera.baseline_m())) / p.z() +
                     static_cast<float>(cam.cx);
    const int ir = static_cast<int>(std::floor(ur + 0.5f));
    if (ir < 0 || ir >= cam.width) return false;
    const float zr = right_z[static_cast<std::size_t>(ir)];
    return zr < kInf && zr >= p.z() - gpu::internal::stereoTol(static_cast<float>(limits.stereo_depth_tol_m), p.z());
  }

  // Measurable pixels per face, then the minimum-size rule.
  void finish() {
    for (std::size_t k = 0; k < face.size(); ++k) {
      if (out.flags[k] & scene::kMeasurable) ++out.face_pixels[face[k]];
    }
    const auto min_pixels = static_cast<std::uint32_t>(limits.min_face_pixels);
    for (std::size_t k = 0; k < face.size(); ++k) {
      if ((out.flags[k] & scene::kMeasurable) && out.face_pixels[face[k]] < min_pixels) out.flags[k] = scene::kTooSmall;
    }
  }
};

// f(0) … f(n − 1) on up to `threads` threads, each taking the next index.
template <class F>
void parallelFor(std::size_t n, unsigned threads, const F& f) {
  std::atomic<std::size_t> next{0};
  const auto work = [&] {
    for (std::size_t k = next++; k < n; k = next++) f(k);
  };
  std::vector<std::thread> pool;
  for (std::size_t t = 1; t < std::min<std::size_t>(threads, n); ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
}

}  // namespace

struct EmbreeProjector::WorldCache {
  std::uint64_t revision = 0;
  std::unique_ptr<Scene> scene;
};

EmbreeProjector::EmbreeProjector(unsigned threads)
    : device_(rtcNewDevice(nullptr)),
      threads_(threads > 0 ? threads : std::max(1u, std::thread::hardware_concurrency())) {
  if (device_ == nullptr)
    throw Error(fmt::format("embree: rtcNewDevice failed ({})", static_cast<int>(rtcGetDeviceError(nullptr))),
                ErrorCode::kBackend);
}

EmbreeProjector::~EmbreeProjector() {
  world_.reset();
  rtcReleaseDevice(device_);
}

scene::Projection EmbreeProjector::project(const brep::BRep& model, const sensor::StereoCamera& camera,
                                           const Eigen::Isometry3d& T_world_cam, const sensor::SensorLimits& limits) {
  std::vector<scene::Projection> out;
  projectMany(model, camera, {T_world_cam}, limits, out);
  return std::move(out.front());
}

namespace {

// The views (scene k, model k, pose k) into *out[k]: bands of rows of all views in one parallel loop,
// then each view's minimum-size rule.
void castAll(const std::vector<const Scene*>& scenes, const std::vector<const brep::BRep*>& models,
             const sensor::StereoCamera& camera, const std::vector<Eigen::Isometry3d>& T_world_cam,
             const sensor::SensorLimits& limits, const std::vector<scene::Projection*>& out, unsigned threads) {
  std::vector<std::unique_ptr<ViewJob>> views;
  for (std::size_t k = 0; k < T_world_cam.size(); ++k) {
    views.push_back(std::make_unique<ViewJob>(*scenes[k], *models[k], camera, T_world_cam[k], limits, *out[k]));
  }
  const int height = camera.left.height;
  const auto bands = static_cast<std::size_t>((height + kBandRows - 1) / kBandRows);
  parallelFor(views.size() * bands, threads, [&](std::size_t item) {
    const int j0 = static_cast<int>(item % bands) * kBandRows;
    views[item / bands]->castRows(j0, std::min(height, j0 + kBandRows));
  });
  parallelFor(views.size(), threads, [&](std::size_t k) { views[k]->finish(); });
}

void checkPoses(const sensor::StereoCamera& camera, const std::vector<Eigen::Isometry3d>& T_world_cam,
                const sensor::SensorLimits& limits) {
  for (std::size_t k = 0; k < T_world_cam.size(); ++k) {
    try {
      gpu::internal::checkArguments(camera, T_world_cam[k], limits);
    } catch (const Error& e) {
      throw Error(fmt::format("embree projectMany: pose {}: {}", k, e.what()), e.code());
    }
  }
}

}  // namespace

void EmbreeProjector::projectMany(const brep::BRep& model, const sensor::StereoCamera& camera,
                                  const std::vector<Eigen::Isometry3d>& T_world_cam, const sensor::SensorLimits& limits,
                                  std::vector<scene::Projection>& out) {
  checkPoses(camera, T_world_cam, limits);
  const Scene scene(device_, model);
  out.resize(T_world_cam.size());
  std::vector<scene::Projection*> outs;
  for (auto& p : out) outs.push_back(&p);
  castAll(std::vector<const Scene*>(T_world_cam.size(), &scene),
          std::vector<const brep::BRep*>(T_world_cam.size(), &model), camera, T_world_cam, limits, outs, threads_);
}

void EmbreeProjector::projectPair(const brep::BRep& world, const brep::BRep& current,
                                  const sensor::StereoCamera& camera, const Eigen::Isometry3d& T_world_cam,
                                  const sensor::SensorLimits& limits, scene::Projection& world_out,
                                  scene::Projection& current_out) {
  checkPoses(camera, {T_world_cam}, limits);
  if (!world_) world_ = std::make_unique<WorldCache>();
  if (!world_->scene || world_->revision != world.revision() || world.revision() == 0) {
    world_->scene.reset();
    world_->scene = std::make_unique<Scene>(device_, world);
    world_->revision = world.revision();
  }
  const Scene scene(device_, current);
  castAll({world_->scene.get(), &scene}, {&world, &current}, camera, {T_world_cam, T_world_cam}, limits,
          {&world_out, &current_out}, threads_);
}

}  // namespace facet::bench
