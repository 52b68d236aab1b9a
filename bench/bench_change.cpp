// Reduction + classification alone (one core), and the full step projectPair + classify on Vulkan.
// Rows: classify/<N>faces/<W>x<H> and step/vulkan/<N>faces/<W>x<H>.
#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include "facet/change/change.hpp"
#include "facet/gpu/projector.hpp"
#include "projection_scenes.hpp"

namespace {

using namespace facet;

struct Step {
  brep::BRep world, current;
  sensor::SensorConfig config = sensor::nominalEnsensoN10();
  Eigen::Isometry3d T = facet::testing::lookAt({0.0, -0.55, 0.75}, {0, 0, 0});
};

// The current view: the same boxes reconstructed 1 mm off.
Step makeStep(int faces) {
  Step s;
  s.world = facet::testing::boxGridScene(faces);
  s.current = facet::testing::boxGridScene(faces, 0.001);
  return s;
}

gpu::Projector& projector() {
  static gpu::VulkanProjector p;
  return p;
}

void BM_Classify(benchmark::State& state, int faces) {
  Step s = makeStep(faces);
  scene::Projection pw, pc;
  projector().projectPair(s.world, s.current, s.config.camera, s.T, s.config.limits, pw, pc);
  change::ChangeDetector detector;
  for (auto _ : state) benchmark::DoNotOptimize(detector.classify(s.world, s.current, pw, pc));
  const auto c = detector.classify(s.world, s.current, pw, pc);
  state.counters["validated"] = static_cast<double>(c.validated.size());
  state.counters["removed"] = static_cast<double>(c.removed.size());
  state.counters["faces_world"] = static_cast<double>(s.world.faces().size());
}

void BM_Step(benchmark::State& state, int faces) {
  Step s = makeStep(faces);
  scene::Projection pw, pc;
  change::ChangeDetector detector;
  for (auto _ : state) {
    projector().projectPair(s.world, s.current, s.config.camera, s.T, s.config.limits, pw, pc);
    benchmark::DoNotOptimize(detector.classify(s.world, s.current, pw, pc));
  }
  state.counters["faces_world"] = static_cast<double>(s.world.faces().size());
  state.SetLabel(projector().deviceName());
}

const bool registered = [] {
  for (int faces : {200, 2000}) {
    benchmark::RegisterBenchmark(fmt::format("classify/{}faces/752x480", faces).c_str(), BM_Classify, faces)
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(fmt::format("step/vulkan/{}faces/752x480", faces).c_str(), BM_Step, faces)
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
  }
  return true;
}();

}  // namespace

BENCHMARK_MAIN();
