// A whole view at 752 x 480 with a 200-face scene, stage by stage: simulated N10 cloud → reconstruction
// → projectPair → classify → update, and the whole view (cloud in → world updated) through one warm
// SceneTracker. The stage rows repeat one view 15 times (median, p95 over repetitions); the whole
// view row times 40 views, one per repetition, of a tracker kept from view to view (the scene seen
// from two poses in turn), so its median and p95 are over views; BM_WholeViewRecognize times the same
// views with the recogniser stage on, as the demo runs it (data/objects: 25 polyhedral models and the
// curved can, mug and bowl).
//   bench_pipeline --benchmark_format=json
// Counter `allocs`: heap allocations (operator new) per iteration, counted by the replacement of
// the global operator new linked into this binary (tests/alloc_count.cpp: C++ allocations only; the
// Vulkan driver's and the GLU tessellator's malloc are not counted).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <memory>

#include "facet/change/change.hpp"
#include "facet/core/error.hpp"
#include "facet/gpu/projector.hpp"
#include "facet/recon/reconstruct.hpp"
#include "facet/sim/objects.hpp"
#include "facet/sim/run.hpp"
#include "facet/tracker/tracker.hpp"
#include "alloc_count.hpp"
#include "projection_scenes.hpp"

namespace {

using namespace facet;

struct Setup {
  brep::BRep truth = testing::boxGridScene(200);  // ≈ 200 faces on a 1 m × 1 m table
  Eigen::Isometry3d T_world_cam = sim::lookAt({0.0, -0.55, 0.6}, {0.0, 0.0, 0.0});
  Eigen::Isometry3d T_prev = sim::lookAt({0.05, -0.55, 0.6}, {0.0, 0.0, 0.0});
  sim::SimulatedN10 n10{sim::nominalSimSensor()};
  recon::TableConfig table;
  recon::OrganizedCloud cloud, cloud_prev;
  brep::BRep current, world;
  gpu::VulkanProjector projector;
  scene::Projection pw, pc;
  change::ChangeDetector detector;
  change::ChangeSet changes;
  brep::ObjectDatabase database;
  std::map<brep::FaceId, update::FaceHistory> history;

  Setup() {
    table.plane_world = {Eigen::Vector3d::UnitZ(), 0.0};
    table.extent_world = {{-0.5, -0.5, 0}, {0.5, -0.5, 0}, {0.5, 0.5, 0}, {-0.5, 0.5, 0}};
    cloud = n10.capture(truth, T_world_cam, 1).cloud;
    cloud_prev = n10.capture(truth, T_prev, 2).cloud;
    current = recon::reconstruct(cloud, {}, table, T_world_cam).brep;
    // The world: the same scene from an earlier, slightly shifted reconstruction (faces to match).
    world = recon::reconstruct(cloud_prev, {}, table, T_prev).brep;
    projector.projectPair(world, current, n10.config().sensor.camera, T_world_cam, n10.config().sensor.limits, pw, pc);
    detector.classify(world, current, pw, pc, changes);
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

// Heap allocations per iteration from here to the destructor, as the counter `allocs`.
class AllocationCount {
 public:
  explicit AllocationCount(benchmark::State& state) : state_(state), start_(facet::testing::allocations()) {}
  ~AllocationCount() {
    state_.counters["allocs"] = benchmark::Counter(static_cast<double>(facet::testing::allocations() - start_),
                                                   benchmark::Counter::kAvgIterations);
  }

 private:
  benchmark::State& state_;
  std::uint64_t start_;
};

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
// A new current model every iteration (two reconstructions of the view, taken in turn), the world kept.
void BM_ProjectPair(benchmark::State& state) {
  auto& s = setup();
  const std::array<brep::BRep, 2> currents{recon::reconstruct(s.cloud, {}, s.table, s.T_world_cam).brep,
                                           recon::reconstruct(s.cloud, {}, s.table, s.T_world_cam).brep};
  const auto& sensor = s.n10.config().sensor;
  for (const auto& c : currents)
    s.projector.projectPair(s.world, c, sensor.camera, s.T_world_cam, sensor.limits, s.pw, s.pc);
  std::size_t view = 0;
  AllocationCount allocs(state);
  for (auto _ : state) {
    s.projector.projectPair(s.world, currents[++view % 2], sensor.camera, s.T_world_cam, sensor.limits, s.pw, s.pc);
  }
  // Back to the view the other stage rows classify (pw and pc are shared with them).
  s.projector.projectPair(s.world, s.current, sensor.camera, s.T_world_cam, sensor.limits, s.pw, s.pc);
}
void BM_Classify(benchmark::State& state) {
  auto& s = setup();
  change::ChangeSet out;
  s.detector.classify(s.world, s.current, s.pw, s.pc, out);
  AllocationCount allocs(state);
  for (auto _ : state) s.detector.classify(s.world, s.current, s.pw, s.pc, out);
}
void BM_Update(benchmark::State& state) {
  auto& s = setup();
  AllocationCount allocs(state);
  for (auto _ : state) {
    auto history = s.history;
    try {
      benchmark::DoNotOptimize(update::updateWorld(
          s.world, {.current = s.current, .changes = s.changes, .hypotheses = {}, .database = s.database}, history));
    } catch (const Error& e) {
      state.SkipWithError(e.what());
      break;
    }
  }
}

// The pipeline's part of a view as the robot sees it: reconstruct + SceneTracker::integrate, on a
// tracker kept from view to view (one view per repetition).
struct WarmTracker {
  std::unique_ptr<SceneTracker> tracker;
  std::size_t views = 0;

  // With `recognize`, the recogniser stage as the demo runs it: the demo's recogniser parameters
  // (calib/) over the database of data/objects (28 models, 3 of them curved).
  explicit WarmTracker(const Setup& s, bool recognize = false) {
    TrackerConfig cfg;
    cfg.sensor = s.n10.config().sensor;
    brep::ObjectDatabase database;
    if (recognize) {
      cfg.recognize = true;
      cfg.recognizer = sim::loadRunParams(sim::defaultCalibDir()).recog;
      database = sim::loadDatabase(sim::defaultDataDir());
    }
    tracker = std::make_unique<SceneTracker>(cfg, std::move(database));
    tracker->setWorld(s.world);
    for (int k = 0; k < 4; ++k) view(s);  // warm-up: buffers, images, the world settled
  }
  ViewReport view(const Setup& s) {
    const bool even = views++ % 2 == 0;
    return tracker->integrate(even ? s.cloud : s.cloud_prev, even ? s.T_world_cam : s.T_prev);
  }
};

void timeViews(benchmark::State& state, WarmTracker& warm) {
  auto& s = setup();
  AllocationCount allocs(state);
  for (auto _ : state) {
    try {
      const ViewReport r = warm.view(s);
      state.counters["world_faces"] = static_cast<double>(r.world_faces);
      state.counters["removed"] = static_cast<double>(r.changes.removed.size());
      state.counters["recognitions"] = static_cast<double>(r.recognitions.size());
      const auto& t = r.timings;
      for (const auto& [name, ms] : {std::pair{"reconstruct_ms", t.reconstruct_ms},
                                     {"register_ms", t.register_ms},
                                     {"project_ms", t.project_ms},
                                     {"classify_ms", t.classify_ms},
                                     {"update_ms", t.update_ms},
                                     {"recognize_ms", t.recognize_ms}}) {
        state.counters[name] = ms;
      }
    } catch (const Error& e) {
      state.SkipWithError(e.what());
      break;
    }
  }
}

void BM_WholeView(benchmark::State& state) {
  static WarmTracker warm(setup());
  timeViews(state, warm);
}

// The same views with the tracker's recogniser stage on (the 28 models of data/objects).
void BM_WholeViewRecognize(benchmark::State& state) {
  static WarmTracker warm(setup(), true);
  timeViews(state, warm);
}

#define FACET_STAGE(fn)               \
  BENCHMARK(fn)                       \
      ->Unit(benchmark::kMillisecond) \
      ->Repetitions(15)               \
      ->ReportAggregatesOnly(true)    \
      ->ComputeStatistics("p95", p95)
FACET_STAGE(BM_SimulatedCloud);
FACET_STAGE(BM_Reconstruct);
FACET_STAGE(BM_ProjectPair)->UseRealTime();
FACET_STAGE(BM_Classify);
FACET_STAGE(BM_Update);
// One view per repetition: median and p95 over 40 views.
#define FACET_VIEWS(fn)               \
  BENCHMARK(fn)                       \
      ->Unit(benchmark::kMillisecond) \
      ->UseRealTime()                 \
      ->Iterations(1)                 \
      ->Repetitions(40)               \
      ->ReportAggregatesOnly(true)    \
      ->ComputeStatistics("p95", p95)
FACET_VIEWS(BM_WholeView);
FACET_VIEWS(BM_WholeViewRecognize);

}  // namespace

BENCHMARK_MAIN();
