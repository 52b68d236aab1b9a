// Next-best-view scoring: φ(world) and φ(predicted faces) from every candidate pose, then
// the planner's reduction to per-candidate scores. Three renderers doing the same work: Planner::plan
// with the Vulkan projector (one atlas image, one submission per model) or with the CPU reference
// (one projectReference per candidate), and the Embree peer (bench/embree_projection.hpp) followed
// by Planner::score. The world is reconstructed by the pipeline itself (sim::Runner, three views of a
// table with nine objects), the recognitions are facet's recogniser on it, the candidates
// nbv::reachableCandidates; all of it once, outside the timing.
//
// Before a row is timed, the three backends' plans are compared: the same best candidate or best
// totals within 2 %, every total within kTotalTolerance. The Embree projections are compared against
// projectReference: bench::kAgreementShareMin of the pixels with the same face ID and the same flags,
// in every view. A row whose check fails is skipped with the reason.
// Rows nbv/score/<K>candidates/<W>x<H>/<backend>, medians of 5 repetitions:
//   bench_nbv --benchmark_format=json
#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include <chrono>
#include <map>
#include <memory>
#include <string>

#include "embree_projection.hpp"
#include "facet/gpu/projector.hpp"
#include "facet/nbv/planner.hpp"
#include "facet/recog/recognizer.hpp"
#include "facet/sim/run.hpp"
#include "projection_scenes.hpp"

namespace {

using namespace facet;
using Clock = std::chrono::steady_clock;

constexpr int kObjects = 9;
constexpr std::uint64_t kLayoutSeed = 3;
// Largest difference of a candidate's total between two backends, in faces decided: two pixels of
// a face seen with fewer than n_decide pixels (8 at 188 × 120, 32 at 376 × 240). The rasterisers differ on edge
// pixels only (tests/projection_scenes.hpp, AgreementBounds); measured: no total differs at all.
constexpr double kTotalTolerance = 0.25;
constexpr double kBestRelTolerance = 0.02;

double msSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

// The world the planner plans in: what the pipeline made of two views, and what facet's recogniser
// finds in it.
struct World {
  brep::ObjectDatabase database = sim::loadDatabase(sim::defaultDataDir());
  sim::RunParams params = sim::loadRunParams(sim::defaultCalibDir());
  sim::Scenario scenario;
  sim::ScenarioResult run;
  brep::BRep table;  // the working surface alone, for the candidates' targets
  std::vector<recog::Recognition> recognitions;

  World() {
    scenario.name = "nbv_bench";
    scenario.objects = sim::randomObjects(database, kObjects, kLayoutSeed, scenario.table);
    const auto views = sim::standardViews();
    scenario.views = {views[0], views[1], views[2]};  // front, left, right
    sim::Runner runner(params, database);
    run = runner.run(scenario);
    table = brep::BRep::build({sim::tableFace(scenario.table)});
    recognitions = recog::Recognizer(database).recognize(run.world);
  }
};

World& world() {
  static World w;
  return w;
}

gpu::Projector& projector(gpu::Backend backend) {
  static std::map<gpu::Backend, std::unique_ptr<gpu::Projector>> projectors;
  auto& p = projectors[backend];
  if (!p) p = gpu::makeProjector({.backend = backend});
  return *p;
}

bench::EmbreeProjector& embree() {
  static bench::EmbreeProjector e;
  return e;
}

// What an embree row does per call: the planner's predicted faces, both renders, the reduction.
struct EmbreeRun {
  nbv::Plan plan;
  double render_ms = 0, score_ms = 0;
};

EmbreeRun planOnEmbree(const nbv::Planner& planner, const nbv::PlanInputs& inputs,
                       const std::vector<Eigen::Isometry3d>& poses, std::vector<scene::Projection>& world_views,
                       std::vector<scene::Projection>& predicted_views) {
  EmbreeRun r;
  const auto t0 = Clock::now();
  const brep::BRep predicted = planner.predictedFaces(inputs);
  embree().projectMany(inputs.world, planner.camera(), poses, planner.limits(), world_views);
  // As plan() does: no predicted pass when no hypothesis lacks a face.
  if (!predicted.faces().empty())
    embree().projectMany(predicted, planner.camera(), poses, planner.limits(), predicted_views);
  r.render_ms = msSince(t0);
  const auto t1 = Clock::now();
  r.plan = planner.score(inputs, predicted, world_views, predicted_views);
  r.score_ms = msSince(t1);
  return r;
}

// How two backends' plans agree.
struct PlanAgreement {
  double total_diff_max = 0;  // over the candidates
  bool same_best = false;
  double best_rel_diff = 0;  // of the two best totals
  std::string failure;       // empty when within the bounds
};

PlanAgreement compare(const nbv::Plan& a, const nbv::Plan& b, const char* names) {
  PlanAgreement g;
  if (a.scores.size() != b.scores.size()) {
    g.failure = fmt::format("{}: {} vs {} scores", names, a.scores.size(), b.scores.size());
    return g;
  }
  for (std::size_t k = 0; k < a.scores.size(); ++k) {
    g.total_diff_max = std::max(g.total_diff_max, std::abs(a.scores[k].total - b.scores[k].total));
    if (a.scores[k].excluded != b.scores[k].excluded)
      g.failure += fmt::format("{}: candidate {} excluded in one only; ", names, k);
  }
  g.same_best = a.best == b.best;
  if (a.best && b.best) {
    const double ta = a.scores[*a.best].total, tb = b.scores[*b.best].total;
    g.best_rel_diff = std::abs(ta - tb) / std::max({std::abs(ta), std::abs(tb), 1e-12});
  } else if (!g.same_best) {
    g.failure += fmt::format("{}: a best candidate in one only; ", names);
  }
  if (!g.same_best && g.best_rel_diff > kBestRelTolerance)
    g.failure += fmt::format("{}: best candidates {} vs {}, totals {:.2f} % apart; ", names, a.best.value_or(0),
                             b.best.value_or(0), 100.0 * g.best_rel_diff);
  if (g.total_diff_max > kTotalTolerance)
    g.failure +=
        fmt::format("{}: a candidate's total differs by {:.4f} (> {}); ", names, g.total_diff_max, kTotalTolerance);
  return g;
}

// `count` reachable candidates: the planner's default targets (a 3 × 3 grid on the table) where the
// arm reaches that many views around them (172 at most), a finer grid of targets where it does not.
std::vector<nbv::Candidate> reachableCandidates(int count, const sensor::SensorLimits& limits) {
  World& w = world();
  std::vector<nbv::Candidate> out;
  for (int grid = 3; grid <= 6 && static_cast<int>(out.size()) < count; ++grid) {
    out = nbv::reachableCandidates(w.params.robot, w.table, limits, {.count = count, .target_grid = grid});
  }
  return out;
}

// One configuration (K candidates at one resolution): the planners, and the checks of the three
// backends against each other, made once.
struct Config {
  std::vector<nbv::Candidate> candidates;
  std::vector<Eigen::Isometry3d> poses;
  std::unique_ptr<nbv::Planner> on_vulkan, on_cpu;
  std::map<std::string, PlanAgreement> agreement;     // per backend, against the other reference
  nbv::Plan reference;                                // the CPU reference's plan
  double predict_ms = 0;                              // predictedFaces alone, part of every row's render_ms
  double face_id_agree_min = 1, flags_agree_min = 1;  // Embree vs projectReference, worst view
  std::string embree_failure;

  Config(int count, double scale) {
    World& w = world();
    const sensor::SensorConfig sensor = sensor::nominalEnsensoN10();
    candidates = reachableCandidates(count, sensor.limits);
    nbv::PlannerParams params;
    params.scale = scale;
    on_vulkan =
        std::make_unique<nbv::Planner>(params, candidates, w.params.robot, sensor, projector(gpu::Backend::kVulkan));
    on_cpu = std::make_unique<nbv::Planner>(params, candidates, w.params.robot, sensor, projector(gpu::Backend::kCpu));
    for (const auto& v : w.run.views) {
      on_vulkan->observe(w.run.world, v.T_world_cam);
      on_cpu->observe(w.run.world, v.T_world_cam);
    }
    for (const auto& c : candidates) poses.push_back(c.T_world_cam);
    check();
  }

  nbv::PlanInputs inputs() const {
    World& w = world();
    return {w.run.world, w.recognitions, w.database, w.run.views.back().q_rad};
  }

  void check() {
    const nbv::PlanInputs in = inputs();
    const nbv::Plan vk = on_vulkan->plan(in), cpu = on_cpu->plan(in);
    std::vector<scene::Projection> wv, pv;
    const nbv::Plan em = planOnEmbree(*on_cpu, in, poses, wv, pv).plan;
    reference = cpu;
    const auto t0 = Clock::now();
    for (int k = 0; k < 5; ++k) benchmark::DoNotOptimize(on_cpu->predictedFaces(in));
    predict_ms = msSince(t0) / 5;
    agreement["vulkan"] = compare(vk, cpu, "vulkan vs cpu");
    agreement["cpu"] = compare(cpu, vk, "cpu vs vulkan");
    agreement["embree"] = compare(em, cpu, "embree vs cpu");
    for (std::size_t k = 0; k < poses.size(); ++k) {
      const auto a = facet::testing::compareProjections(
          wv[k], gpu::projectReference(in.world, on_cpu->camera(), poses[k], on_cpu->limits()));
      face_id_agree_min = std::min(face_id_agree_min, a.faceIdShare());
      flags_agree_min = std::min(flags_agree_min, a.flagsShare());
      if (a.faceIdShare() < bench::kAgreementShareMin || a.flagsShare() < bench::kAgreementShareMin)
        embree_failure += fmt::format("candidate {}: {}; ", k, a.summary());
    }
  }
};

Config& config(int count, double scale) {
  static std::map<std::pair<int, double>, std::unique_ptr<Config>> configs;
  auto& c = configs[{count, scale}];
  if (!c) c = std::make_unique<Config>(count, scale);
  return *c;
}

// The counters every row reports (render_ms and score_ms per call).
void report(benchmark::State& state, const Config& c, const std::string& backend, double render_ms, double score_ms) {
  const PlanAgreement& g = c.agreement.at(backend);
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) *
                          static_cast<std::int64_t>(c.candidates.size()));
  state.counters["candidates"] = static_cast<double>(c.candidates.size());
  state.counters["world_faces"] = static_cast<double>(world().run.world.faces().size());
  state.counters["recognitions"] = static_cast<double>(world().recognitions.size());
  state.counters["predicted_faces"] = static_cast<double>(c.reference.predicted_faces);
  state.counters["best_total"] = c.reference.best ? c.reference.scores[*c.reference.best].total : 0.0;
  state.counters["render_ms"] = benchmark::Counter(render_ms, benchmark::Counter::kAvgIterations);
  state.counters["predict_ms"] = c.predict_ms;
  state.counters["score_ms"] = benchmark::Counter(score_ms, benchmark::Counter::kAvgIterations);
  state.counters["total_diff_max"] = g.total_diff_max;
  state.counters["same_best"] = g.same_best ? 1 : 0;
  if (backend == "embree") {
    state.counters["face_id_agree_min"] = c.face_id_agree_min;
    state.counters["flags_agree_min"] = c.flags_agree_min;
  }
}

bool checked(benchmark::State& state, const Config& c, const std::string& backend) {
  std::string failure = c.agreement.at(backend).failure;
  if (backend == "embree") failure += c.embree_failure;
  if (failure.empty()) return true;
  state.SkipWithError(failure.c_str());
  return false;
}

void BM_Plan(benchmark::State& state, int count, double scale, gpu::Backend backend) {
  Config& c = config(count, scale);
  const std::string name = gpu::toString(backend);
  if (!checked(state, c, name)) return;
  nbv::Planner& planner = backend == gpu::Backend::kVulkan ? *c.on_vulkan : *c.on_cpu;
  const nbv::PlanInputs in = c.inputs();
  double render_ms = 0, score_ms = 0;
  for (auto _ : state) {
    const nbv::Plan plan = planner.plan(in);
    render_ms += plan.render_ms;
    score_ms += plan.score_ms;
    benchmark::DoNotOptimize(plan.best);
  }
  report(state, c, name, render_ms, score_ms);
  state.SetLabel(projector(backend).deviceName());
}

void BM_Embree(benchmark::State& state, int count, double scale) {
  Config& c = config(count, scale);
  if (!checked(state, c, "embree")) return;
  const nbv::PlanInputs in = c.inputs();
  std::vector<scene::Projection> wv, pv;  // kept from call to call, as the planner keeps its own
  double render_ms = 0, score_ms = 0;
  for (auto _ : state) {
    const EmbreeRun r = planOnEmbree(*c.on_cpu, in, c.poses, wv, pv);
    render_ms += r.render_ms;
    score_ms += r.score_ms;
    benchmark::DoNotOptimize(r.plan.best);
  }
  report(state, c, "embree", render_ms, score_ms);
}

const bool registered = [] {
  // The planner's default (0.25: 188 × 120) at three candidate counts, and 64 at 0.5 (376 × 240).
  for (auto [count, scale] : {std::pair{16, 0.25}, std::pair{64, 0.25}, std::pair{256, 0.25}, std::pair{64, 0.5}}) {
    const sensor::PinholeCamera cam = sensor::nominalEnsensoN10().camera.left.scaled(scale);
    const std::string prefix = fmt::format("nbv/score/{}candidates/{}x{}/", count, cam.width, cam.height);
    for (gpu::Backend b : {gpu::Backend::kVulkan, gpu::Backend::kCpu}) {
      benchmark::RegisterBenchmark((prefix + gpu::toString(b)).c_str(), BM_Plan, count, scale, b)
          ->Unit(benchmark::kMillisecond)
          ->UseRealTime()
          ->Repetitions(5)
          ->ReportAggregatesOnly(true);
    }
    benchmark::RegisterBenchmark((prefix + "embree").c_str(), BM_Embree, count, scale)
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime()
        ->Repetitions(5)
        ->ReportAggregatesOnly(true);
  }
  return true;
}();

}  // namespace

BENCHMARK_MAIN();
