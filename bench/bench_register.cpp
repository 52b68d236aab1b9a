// View-to-world registration (registration::registerView), one core: a world of N faces (the grid of
// boxes of bench_projection, the table included), and the view of it the simulated N10 measures,
// reconstructed and placed at a reported pose 5 mm / 0.5° off. Every iteration registers the same
// view from the same reported pose; the counters say how far the result is from the true pose, so a
// fast row that stopped registering shows.
//   bench_register --benchmark_repetitions=10 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <map>
#include <numbers>

#include "facet/recon/reconstruct.hpp"
#include "facet/registration/registration.hpp"
#include "facet/sim/run.hpp"
#include "projection_scenes.hpp"

namespace {

using namespace facet;

struct Case {
  brep::BRep world, current;
  Eigen::Isometry3d T_true, T_reported;
};

const Case& caseFor(int faces) {
  static std::map<int, Case> cases;
  auto it = cases.find(faces);
  if (it != cases.end()) return it->second;
  Case c;
  c.world = testing::boxGridScene(faces);
  c.T_true = sim::lookAt({0.0, -0.55, 0.6}, {0.0, 0.0, 0.0});
  Eigen::Isometry3d E = Eigen::Isometry3d::Identity();
  E.linear() =
      Eigen::AngleAxisd(0.5 * std::numbers::pi / 180.0, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  E.translation() = 0.005 * Eigen::Vector3d(0, 1, 1).normalized();
  c.T_reported = c.T_true * E;
  sim::SimulatedN10 n10(sim::nominalSimSensor());
  recon::TableConfig table;
  table.plane_world = {Eigen::Vector3d::UnitZ(), 0.0};
  table.extent_world = {{-0.5, -0.5, 0}, {0.5, -0.5, 0}, {0.5, 0.5, 0}, {-0.5, 0.5, 0}};
  // Reconstructed at the pose the robot reports, as the tracker would.
  c.current = recon::reconstruct(n10.capture(c.world, c.T_true, 1).cloud, {}, table, c.T_reported).brep;
  return cases.emplace(faces, std::move(c)).first->second;
}

void BM_Register(benchmark::State& state) {
  const Case& c = caseFor(static_cast<int>(state.range(0)));
  const registration::RegistrationParams params;
  registration::RegistrationResult r;
  for (auto _ : state) {
    r = registration::registerView(c.world, c.current, c.T_reported, params);
    benchmark::DoNotOptimize(r);
  }
  const Eigen::Isometry3d left = c.T_true.inverse() * r.T_world_cam;
  state.counters["world_faces"] = static_cast<double>(c.world.faces().size());
  state.counters["current_faces"] = static_cast<double>(r.current_faces);
  state.counters["matched_faces"] = static_cast<double>(r.matched_faces);
  state.counters["left_mm"] = left.translation().norm() * 1e3;
  state.counters["left_deg"] = Eigen::AngleAxisd(left.linear()).angle() * 180.0 / std::numbers::pi;
  state.counters["refused"] = r.refused ? 1.0 : 0.0;
}

}  // namespace

BENCHMARK(BM_Register)->Name("register")->Arg(50)->Arg(200)->Arg(800)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
