// φ for the world model and the current view together (projectPair), three backends side by side:
// the Vulkan projector, the CPU reference rasteriser, and an Embree 3 ray caster that produces the
// same buffers (face ID, depth, limits with the stereo check as an occlusion ray to the right
// camera), the approach of Open3D's RaycastingScene. Rows: projectPair/<backend>/<N>faces/<W>x<H>.
#include <benchmark/benchmark.h>
#include <embree3/rtcore.h>
#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <memory>
#include <thread>

#include "facet/gpu/projector.hpp"
#include "gpu/mesh.hpp"
#include "projection_scenes.hpp"

namespace {

using namespace facet;

struct Setup {
  brep::BRep world, current;
  sensor::StereoCamera camera;
  sensor::SensorLimits limits;
  Eigen::Isometry3d T_world_cam;
};

Setup makeSetup(int faces, int width, int height) {
  Setup s{facet::testing::boxGridScene(faces), facet::testing::boxGridScene(faces, 0.002),
          sensor::nominalEnsensoN10().camera, sensor::nominalEnsensoN10().limits,
          facet::testing::lookAt({0.0, -0.55, 0.75}, {0, 0, 0})};
  const double scale = static_cast<double>(width) / s.camera.left.width;
  s.camera = sensor::StereoCamera::rectified({.width = width,
                                              .height = height,
                                              .fx = s.camera.left.fx * scale,
                                              .fy = s.camera.left.fy * scale,
                                              .cx = (width - 1) / 2.0,
                                              .cy = (height - 1) / 2.0},
                                             s.camera.baseline_m());
  return s;
}

gpu::Projector& projector() {
  static gpu::VulkanProjector p;
  return p;
}

// Embree: one scene per model, rebuilt for every call as the models change from view to view.
class EmbreeCaster {
 public:
  EmbreeCaster() : device_(rtcNewDevice(nullptr)) {}
  ~EmbreeCaster() { rtcReleaseDevice(device_); }
  EmbreeCaster(const EmbreeCaster&) = delete;
  EmbreeCaster& operator=(const EmbreeCaster&) = delete;

  gpu::Projection project(const brep::BRep& model, const sensor::StereoCamera& camera,
                          const Eigen::Isometry3d& T_world_cam, const sensor::SensorLimits& limits) {
    const gpu::internal::ProjectionMesh mesh = gpu::internal::buildMesh(model);
    RTCScene scene = rtcNewScene(device_);
    RTCGeometry geom = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
    const std::size_t nv = mesh.vertex_face.size(), nt = mesh.indices.size() / 3;
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                          3 * sizeof(float), std::max<std::size_t>(nv, 1)));
    auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                               3 * sizeof(unsigned), nt));
    std::copy(mesh.positions.begin(), mesh.positions.end(), v);
    std::copy(mesh.indices.begin(), mesh.indices.end(), idx);
    rtcCommitGeometry(geom);
    rtcAttachGeometry(scene, geom);
    rtcReleaseGeometry(geom);
    rtcCommitScene(scene);

    const sensor::PinholeCamera& cam = camera.left;
    gpu::Projection out;
    out.width = cam.width;
    out.height = cam.height;
    const std::size_t n = static_cast<std::size_t>(cam.width) * static_cast<std::size_t>(cam.height);
    out.face_id.assign(n, brep::kNoFace);
    out.depth_m.assign(n, std::numeric_limits<float>::infinity());
    out.flags.assign(n, 0);
    std::vector<std::uint32_t> face_index(n, UINT32_MAX);
    const Eigen::Matrix3f R = T_world_cam.linear().cast<float>();
    const Eigen::Vector3f o = T_world_cam.translation().cast<float>();
    const Eigen::Vector3f o_right = (T_world_cam * camera.T_left_right).translation().cast<float>();
    const float cos_max = static_cast<float>(std::cos(limits.incidence_max_rad));
    const unsigned threads = std::max(1u, std::thread::hardware_concurrency());
    auto rows = [&](int j0, int j1) {
      RTCIntersectContext ctx;
      for (int j = j0; j < j1; ++j) {
        for (int i = 0; i < cam.width; ++i) {
          const Eigen::Vector3f d_cam(static_cast<float>((i - cam.cx) / cam.fx), static_cast<float>((j - cam.cy) / cam.fy), 1.0f);
          const Eigen::Vector3f d = R * d_cam;
          RTCRayHit rh{};
          rh.ray.org_x = o.x(); rh.ray.org_y = o.y(); rh.ray.org_z = o.z();
          rh.ray.dir_x = d.x(); rh.ray.dir_y = d.y(); rh.ray.dir_z = d.z();
          rh.ray.tnear = static_cast<float>(gpu::internal::kNear_m);
          rh.ray.tfar = std::numeric_limits<float>::infinity();
          rh.ray.mask = 0xFFFFFFFFu;
          rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
          rtcInitIntersectContext(&ctx);
          rtcIntersect1(scene, &ctx, &rh);
          if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;
          // Back faces are not measurable: the geometric normal must face the camera.
          if (Eigen::Vector3f(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z).dot(d) >= 0) continue;
          const std::size_t k = static_cast<std::size_t>(j) * static_cast<std::size_t>(cam.width) + static_cast<std::size_t>(i);
          const std::uint32_t f = mesh.vertex_face[mesh.indices[3 * rh.hit.primID]];
          const float z = rh.ray.tfar;  // d has unit z in the camera frame
          face_index[k] = f;
          out.face_id[k] = model.faces()[f].id;
          out.depth_m[k] = z;
          std::uint8_t flags = 0;
          if (z < limits.range_min_m || z > limits.range_max_m) flags |= gpu::kOutOfRange;
          if (-model.faces()[f].plane.normal.cast<float>().dot(d.normalized()) < cos_max) flags |= gpu::kGrazing;
          if (limits.stereo_check) {
            const Eigen::Vector3f p = o + z * d;
            const Eigen::Vector3f to = p - o_right;
            RTCRay shadow{};
            shadow.org_x = o_right.x(); shadow.org_y = o_right.y(); shadow.org_z = o_right.z();
            shadow.dir_x = to.x(); shadow.dir_y = to.y(); shadow.dir_z = to.z();
            shadow.tnear = 0.0f;
            shadow.tfar = 1.0f - 1e-3f;
            shadow.mask = 0xFFFFFFFFu;
            rtcInitIntersectContext(&ctx);
            rtcOccluded1(scene, &ctx, &shadow);
            const Eigen::Vector3f p_right = T_world_cam.linear().cast<float>().transpose() * (p - o_right);
            const float ur = static_cast<float>(cam.fx) * p_right.x() / p_right.z() + static_cast<float>(cam.cx);
            if (shadow.tfar < 0 || ur < -0.5f || ur >= static_cast<float>(cam.width) - 0.5f) flags |= gpu::kStereoShadow;
          }
          out.flags[k] = flags == 0 ? static_cast<std::uint8_t>(gpu::kMeasurable) : flags;
        }
      }
    };
    std::vector<std::thread> pool;
    for (unsigned t = 0; t < threads; ++t) {
      pool.emplace_back(rows, static_cast<int>(t * static_cast<unsigned>(cam.height) / threads),
                        static_cast<int>((t + 1) * static_cast<unsigned>(cam.height) / threads));
    }
    for (auto& t : pool) t.join();
    out.face_pixels.assign(model.faces().size(), 0);
    for (std::size_t k = 0; k < n; ++k) {
      if (out.flags[k] & gpu::kMeasurable) ++out.face_pixels[face_index[k]];
    }
    for (std::size_t k = 0; k < n; ++k) {
      if ((out.flags[k] & gpu::kMeasurable) &&
          out.face_pixels[face_index[k]] < static_cast<std::uint32_t>(limits.min_face_pixels)) {
        out.flags[k] = gpu::kTooSmall;
      }
    }
    rtcReleaseScene(scene);
    return out;
  }

 private:
  RTCDevice device_;
};

EmbreeCaster& embree() {
  static EmbreeCaster e;
  return e;
}

void label(benchmark::State& state, const Setup& s) {
  state.counters["faces_world"] = static_cast<double>(s.world.faces().size());
  state.counters["triangles"] = static_cast<double>(gpu::internal::buildMesh(s.world).indices.size() / 3);
}

void BM_Vulkan(benchmark::State& state, int faces, int w, int h) {
  const Setup s = makeSetup(faces, w, h);
  gpu::Projection pw, pc;  // kept across views, as the tracker does
  projector().projectPair(s.world, s.current, s.camera, s.T_world_cam, s.limits, pw, pc);  // images for this size
  for (auto _ : state) {
    projector().projectPair(s.world, s.current, s.camera, s.T_world_cam, s.limits, pw, pc);
    benchmark::DoNotOptimize(pw.face_id.data());
  }
  label(state, s);
  state.SetLabel(projector().deviceName());
}

void BM_CpuRef(benchmark::State& state, int faces, int w, int h) {
  const Setup s = makeSetup(faces, w, h);
  for (auto _ : state) {
    benchmark::DoNotOptimize(gpu::projectReference(s.world, s.camera, s.T_world_cam, s.limits));
    benchmark::DoNotOptimize(gpu::projectReference(s.current, s.camera, s.T_world_cam, s.limits));
  }
  label(state, s);
}

void BM_Embree(benchmark::State& state, int faces, int w, int h) {
  const Setup s = makeSetup(faces, w, h);
  for (auto _ : state) {
    benchmark::DoNotOptimize(embree().project(s.world, s.camera, s.T_world_cam, s.limits));
    benchmark::DoNotOptimize(embree().project(s.current, s.camera, s.T_world_cam, s.limits));
  }
  label(state, s);
}

void BM_Triangulate(benchmark::State& state, int faces) {
  const brep::BRep b = facet::testing::boxGridScene(faces);
  for (auto _ : state) benchmark::DoNotOptimize(gpu::internal::buildMesh(b));
  state.counters["faces_world"] = static_cast<double>(b.faces().size());
}

const bool registered = [] {
  for (int faces : {20, 200, 2000, 10000}) {
    benchmark::RegisterBenchmark(fmt::format("triangulate/{}faces", faces).c_str(), BM_Triangulate, faces)
        ->Unit(benchmark::kMillisecond);
    for (auto [w, h] : {std::pair{752, 480}, std::pair{1280, 1024}}) {
      const std::string suffix = fmt::format("{}faces/{}x{}", faces, w, h);
      benchmark::RegisterBenchmark(("projectPair/vulkan/" + suffix).c_str(), BM_Vulkan, faces, w, h)
          ->Unit(benchmark::kMillisecond)->UseRealTime();
      benchmark::RegisterBenchmark(("projectPair/cpu_ref/" + suffix).c_str(), BM_CpuRef, faces, w, h)
          ->Unit(benchmark::kMillisecond)->UseRealTime();
      benchmark::RegisterBenchmark(("projectPair/embree/" + suffix).c_str(), BM_Embree, faces, w, h)
          ->Unit(benchmark::kMillisecond)->UseRealTime();
    }
  }
  return true;
}();

}  // namespace

BENCHMARK_MAIN();
