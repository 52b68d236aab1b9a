// φ for the world model and the current view together (projectPair), three backends side by side:
// the Vulkan projector, the CPU reference rasteriser (gpu::CpuProjector, one thread), and an Embree 3
// ray caster that produces the same buffers (bench/embree_projection.hpp; the stereo check casts the
// right camera's ray at the pixel the reference samples; all hardware threads).
// Rows: projectPair/<backend>/<N>faces/<W>x<H>[/closeup], 5 repetitions (median, max); the close-up
// sees one corner of the table, so most of the world lies outside the view.
//
// Every backend does the work of a view: the world model is the same in every iteration, so each
// keeps what it derives from it (Vulkan and the CPU reference the triangles, Embree its BVH), the
// current model is a different B-Rep in every iteration (two models built separately, taken in
// turn, so each iteration triangulates it again, or builds its BVH), and the outputs are kept from
// iteration to iteration. Before timing, each backend's pair is compared with the CPU reference
// pixel by pixel (counters face_id_agree, flags_agree: the worse of the two models); a backend
// that disagrees is not timed.
#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include <algorithm>
#include <array>

#include "embree_projection.hpp"
#include "facet/gpu/projector.hpp"
#include "gpu/mesh.hpp"
#include "projection_scenes.hpp"

namespace {

using namespace facet;

struct Setup {
  brep::BRep world;
  std::array<brep::BRep, 2> current;  // built separately: two revisions, taken in turn
  sensor::StereoCamera camera;
  sensor::SensorLimits limits;
  Eigen::Isometry3d T_world_cam;
};

// The whole table in view, or a close-up of one corner of it (most faces outside the view).
Setup makeSetup(int faces, int width, int height, bool closeup) {
  Setup s{facet::testing::boxGridScene(faces),
          {facet::testing::boxGridScene(faces, 0.002), facet::testing::boxGridScene(faces, 0.002)},
          sensor::nominalEnsensoN10().camera,
          sensor::nominalEnsensoN10().limits,
          closeup ? facet::testing::lookAt({0.3, 0.1, 0.3}, {0.35, 0.3, 0.0})
                  : facet::testing::lookAt({0.0, -0.55, 0.75}, {0, 0, 0})};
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

gpu::Projector& vulkan() {
  static gpu::VulkanProjector p;
  return p;
}

gpu::Projector& cpuReference() {
  static gpu::CpuProjector p;
  return p;
}

bench::EmbreeProjector& embree() {
  static bench::EmbreeProjector e;
  return e;
}

// One backend's projectPair into kept outputs.
using PairFn = void (*)(const brep::BRep& world, const brep::BRep& current, const Setup& s, scene::Projection& pw,
                        scene::Projection& pc);

void vulkanPair(const brep::BRep& w, const brep::BRep& c, const Setup& s, scene::Projection& pw,
                scene::Projection& pc) {
  vulkan().projectPair(w, c, s.camera, s.T_world_cam, s.limits, pw, pc);
}
void cpuPair(const brep::BRep& w, const brep::BRep& c, const Setup& s, scene::Projection& pw, scene::Projection& pc) {
  cpuReference().projectPair(w, c, s.camera, s.T_world_cam, s.limits, pw, pc);
}
void embreePair(const brep::BRep& w, const brep::BRep& c, const Setup& s, scene::Projection& pw,
                scene::Projection& pc) {
  embree().projectPair(w, c, s.camera, s.T_world_cam, s.limits, pw, pc);
}

void BM_ProjectPair(benchmark::State& state, PairFn pair, int faces, int w, int h, bool closeup) {
  const Setup s = makeSetup(faces, w, h, closeup);
  scene::Projection pw, pc;  // kept across views, as the tracker does
  // Agreement with the reference (outside the timing), on both models.
  pair(s.world, s.current[0], s, pw, pc);
  const auto [rw, rc] = gpu::CpuProjector().projectPair(s.world, s.current[0], s.camera, s.T_world_cam, s.limits);
  const auto aw = facet::testing::compareProjections(pw, rw);
  const auto ac = facet::testing::compareProjections(pc, rc);
  state.counters["face_id_agree"] = std::min(aw.faceIdShare(), ac.faceIdShare());
  state.counters["flags_agree"] = std::min(aw.flagsShare(), ac.flagsShare());
  if (std::min(state.counters["face_id_agree"], state.counters["flags_agree"]) < bench::kAgreementShareMin) {
    state.SkipWithError(
        ("disagrees with the CPU reference: world " + aw.summary() + "; current " + ac.summary()).c_str());
    return;
  }
  std::size_t view = 0;
  for (auto _ : state) {
    pair(s.world, s.current[++view % 2], s, pw, pc);
    benchmark::DoNotOptimize(pw.face_id.data());
    benchmark::DoNotOptimize(pc.face_id.data());
  }
  state.counters["faces_world"] = static_cast<double>(s.world.faces().size());
  state.counters["triangles"] = static_cast<double>(gpu::internal::buildMesh(s.world).indices.size() / 3);
  if (pair == vulkanPair) state.counters["triangles_drawn"] = static_cast<double>(vulkan().stats().triangles_drawn);
}

void BM_Triangulate(benchmark::State& state, int faces) {
  const brep::BRep b = facet::testing::boxGridScene(faces);
  for (auto _ : state) benchmark::DoNotOptimize(gpu::internal::buildMesh(b));
  state.counters["faces_world"] = static_cast<double>(b.faces().size());
}

const bool registered = [] {
  const std::array<std::pair<const char*, PairFn>, 3> backends{
      {{"vulkan", vulkanPair}, {"cpu_ref", cpuPair}, {"embree", embreePair}}};
  auto add = [&](int faces, int w, int h, bool closeup) {
    const std::string suffix = fmt::format("{}faces/{}x{}{}", faces, w, h, closeup ? "/closeup" : "");
    for (const auto& [name, fn] : backends) {
      benchmark::RegisterBenchmark(fmt::format("projectPair/{}/{}", name, suffix).c_str(), BM_ProjectPair, fn, faces, w,
                                   h, closeup)
          ->Unit(benchmark::kMillisecond)
          ->UseRealTime()
          ->Repetitions(5)
          ->ReportAggregatesOnly(true)
          ->ComputeStatistics("max",
                              [](const std::vector<double>& v) { return *std::max_element(v.begin(), v.end()); });
    }
  };
  for (int faces : {20, 200, 2000, 10000}) {
    benchmark::RegisterBenchmark(fmt::format("triangulate/{}faces", faces).c_str(), BM_Triangulate, faces)
        ->Unit(benchmark::kMillisecond);
    add(faces, 752, 480, false);
  }
  add(10000, 752, 480, true);
  add(200, 1280, 1024, false);
  return true;
}();

}  // namespace

BENCHMARK_MAIN();
