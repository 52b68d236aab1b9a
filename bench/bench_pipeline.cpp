// A whole view at 752 x 480 with a 200-face world, stage by stage: simulated N10 cloud → reconstruction →
// projectPair → classify → update (SceneTracker). Rows per stage; median and p95 over repetitions:
//   bench_pipeline --benchmark_repetitions=20 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <algorithm>
#include <memory>

#include "facet/change/change.hpp"
#include "facet/core/error.hpp"
#include "facet/gpu/projector.hpp"
#include "facet/recon/reconstruct.hpp"
#include "facet/sim/run.hpp"
#include "facet/tracker/tracker.hpp"
#include "projection_scenes.hpp"

namespace {

using namespace facet;

struct Setup {
  brep::BRep truth = testing::boxGridScene(200);  // ≈ 200 faces on a 1 m × 1 m table
  Eigen::Isometry3d T_world_cam = sim::lookAt({0.0, -0.55, 0.6}, {0.0, 0.0, 0.0});
  sim::SimulatedN10 n10{sim::nominalSimSensor()};
  recon::TableConfig table;
  recon::OrganizedCloud cloud;
  brep::BRep current, world;
  gpu::VulkanProjector projector;
  gpu::Projection pw, pc;
  change::ChangeDetector detector;
  change::ChangeSet changes;
  brep::ObjectDatabase database;
  std::map<brep::FaceId, update::FaceHistory> history;

  Setup() {
    table.plane_world = {Eigen::Vector3d::UnitZ(), 0.0};
    table.extent_world = {{-0.5, -0.5, 0}, {0.5, -0.5, 0}, {0.5, 0.5, 0}, {-0.5, 0.5, 0}};
    cloud = n10.capture(truth, T_world_cam, 1).cloud;
    current = recon::reconstruct(cloud, {}, table, T_world_cam).brep;
    // The world: the same scene from an earlier, slightly shifted reconstruction (faces to match).
    const Eigen::Isometry3d T_prev = sim::lookAt({0.05, -0.55, 0.6}, {0.0, 0.0, 0.0});
    world = recon::reconstruct(n10.capture(truth, T_prev, 2).cloud, {}, table, T_prev).brep;
    projector.projectPair(world, current, n10.config().sensor.camera, T_world_cam, n10.config().sensor.limits, pw, pc);
    changes = detector.classify(world, current, pw, pc);
  }
};

Setup& setup() {
  static Setup s;
  return s;
}

double p95(const std::vector<double>& v) {
  std::vector<double> s = v;
  std::sort(s.begin(), s.end());
  return s.empty() ? 0.0 : s[std::min(s.size() - 1, static_cast<std::size_t>(0.95 * static_cast<double>(s.size())))];
}

void BM_SimulatedCloud(benchmark::State& state) {
  auto& s = setup();
  std::uint64_t seed = 3;
  for (auto _ : state) benchmark::DoNotOptimize(s.n10.capture(s.truth, s.T_world_cam, seed++));
}
void BM_Reconstruct(benchmark::State& state) {
  auto& s = setup();
  for (auto _ : state) benchmark::DoNotOptimize(recon::reconstruct(s.cloud, {}, s.table, s.T_world_cam));
  state.counters["faces"] = static_cast<double>(s.current.faces().size());
  state.counters["world_faces"] = static_cast<double>(s.world.faces().size());
  state.counters["truth_faces"] = static_cast<double>(s.truth.faces().size());
}
void BM_ProjectPair(benchmark::State& state) {
  auto& s = setup();
  for (auto _ : state)
    s.projector.projectPair(s.world, s.current, s.n10.config().sensor.camera, s.T_world_cam, s.n10.config().sensor.limits, s.pw, s.pc);
}
void BM_Classify(benchmark::State& state) {
  auto& s = setup();
  for (auto _ : state) benchmark::DoNotOptimize(s.detector.classify(s.world, s.current, s.pw, s.pc));
}
void BM_Update(benchmark::State& state) {
  auto& s = setup();
  for (auto _ : state) {
    auto history = s.history;
    try {
      benchmark::DoNotOptimize(update::updateWorld(s.world, {.current = s.current, .changes = s.changes, .hypotheses = {}, .database = s.database}, history));
    } catch (const Error& e) {
      state.SkipWithError(e.what());
      break;
    }
  }
}
// The pipeline's part of a view as the robot sees it: reconstruct + SceneTracker::integrate.
void BM_WholeView(benchmark::State& state) {
  auto& s = setup();
  for (auto _ : state) {
      state.PauseTiming();
      TrackerConfig cfg;
      cfg.sensor = s.n10.config().sensor;
      SceneTracker tracker(cfg);
      tracker.setWorld(s.world);
      state.ResumeTiming();
      const auto c = recon::reconstruct(s.cloud, {}, s.table, s.T_world_cam).brep;
      try {
        benchmark::DoNotOptimize(tracker.integrate(c, s.T_world_cam));
      } catch (const Error& e) {
        state.SkipWithError(e.what());
        break;
      }
  }
}

#define FACET_STAGE(fn) \
  BENCHMARK(fn)->Unit(benchmark::kMillisecond)->Repetitions(15)->ReportAggregatesOnly(true)->ComputeStatistics("p95", p95)
FACET_STAGE(BM_SimulatedCloud);
FACET_STAGE(BM_Reconstruct);
FACET_STAGE(BM_ProjectPair);
FACET_STAGE(BM_Classify);
FACET_STAGE(BM_Update);
FACET_STAGE(BM_WholeView);

}  // namespace

BENCHMARK_MAIN();
