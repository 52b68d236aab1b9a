// B-Rep core throughput: building (weld + T-junctions + twins), validating and triangulating
// table scenes of growing size.
#include <benchmark/benchmark.h>

#include "facet/brep/geometry.hpp"
#include "facet/brep/shapes.hpp"

namespace {

using namespace facet::brep;

// n × n boxes on a table; each box adds 5 faces.
std::vector<FaceInput> gridScene(int n) {
  std::vector<shapes::TableObject> objects;
  const double pitch = 1.0 / n;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      objects.push_back({Polygon2{shapes::rectangle(0.6 * pitch, 0.5 * pitch), {}}, 0.05 + 0.01 * ((i + j) % 5),
                         -0.5 + (i + 0.5) * pitch, -0.5 + (j + 0.5) * pitch, 0.1 * (i % 3), std::nullopt});
    }
  }
  return shapes::tableScene(1.05, 1.05, objects);
}

void BM_Build(benchmark::State& state) {
  const auto faces = gridScene(static_cast<int>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(BRep::build(faces));
  state.counters["faces"] = static_cast<double>(faces.size());
}
void BM_Validate(benchmark::State& state) {
  const BRep b = BRep::build(gridScene(static_cast<int>(state.range(0))));
  for (auto _ : state) benchmark::DoNotOptimize(b.validate());
  state.counters["faces"] = static_cast<double>(b.faces().size());
}
void BM_Triangulate(benchmark::State& state) {
  const BRep b = BRep::build(gridScene(static_cast<int>(state.range(0))));
  for (auto _ : state) benchmark::DoNotOptimize(triangulate(b));
  state.counters["faces"] = static_cast<double>(b.faces().size());
}

BENCHMARK(BM_Build)->Name("brep/build")->Arg(2)->Arg(6)->Arg(20)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Validate)->Name("brep/validate")->Arg(2)->Arg(6)->Arg(20)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Triangulate)->Name("brep/triangulate")->Arg(2)->Arg(6)->Arg(20)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
