// φ for the world model and the current view together (projectPair), three backends side by side:
// the Vulkan projector, the CPU reference rasteriser, and an Embree 3 ray caster that produces the
// same buffers (bench/embree_projection.hpp; the stereo check casts the right camera's ray at the
// pixel the reference samples). Rows: projectPair/<backend>/<N>faces/<W>x<H>.
#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include "embree_projection.hpp"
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

bench::EmbreeProjector& embree() {
  static bench::EmbreeProjector e;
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
  // The peer renders what the reference does (outside the timing): face IDs and flags per pixel.
  const auto agreement = facet::testing::compareProjections(embree().project(s.world, s.camera, s.T_world_cam, s.limits),
                                                            gpu::projectReference(s.world, s.camera, s.T_world_cam, s.limits));
  state.counters["face_id_agree"] = agreement.faceIdShare();
  state.counters["flags_agree"] = agreement.flagsShare();
  if (agreement.faceIdShare() < bench::kAgreementShareMin || agreement.flagsShare() < bench::kAgreementShareMin) {
    state.SkipWithError(("embree disagrees with the CPU reference: " + agreement.summary()).c_str());
    return;
  }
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
