// facet eval [--scenes 5] [--seeds 10] [--sensor n10|consumer|FILE] --out DIR [--cpu]   (and --write-data DIR:
// regenerate data/)
#include <fmt/format.h>

#include <filesystem>
#include <numeric>

#include "app/commands.hpp"
#include "core/json_util.hpp"
#include "facet/core/error.hpp"
#include "facet/sim/run.hpp"

namespace facet::app {

void addEvalCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("eval", "The paper's evaluation (4.1): dynamic vs static reconstruction of the "
                                         "evaluation scenes over several seeds; writes eval.json");
  static int scenes = 5, seeds = 10;
  static std::string out, calib, data, write_data, sensor = "n10";
  static bool cpu = false;
  cmd->add_option("--scenes", scenes, "number of evaluation scenes (1..5)")->capture_default_str()->check(CLI::Range(1, 5));
  cmd->add_option("--seeds", seeds, "seeds per scene (1, 2, ...)")->capture_default_str()->check(CLI::Range(1, 1000));
  cmd->add_option("--out", out, "output folder");
  cmd->add_option("--calib", calib, "calib folder; found upwards by default");
  cmd->add_option("--sensor", sensor, "simulated sensor: n10 (calib/sim_n10.json), consumer (calib/sim_consumer.json: "
                                      "a noisier consumer depth camera with holes at grazing walls) or a sim sensor JSON file")
      ->capture_default_str();
  cmd->add_option("--data", data, "data folder (objects/, scenarios/); found upwards by default");
  cmd->add_option("--write-data", write_data, "write the object database and the built-in scenarios into this folder and stop");
  cmd->add_flag("--cpu", cpu, "project with the CPU reference instead of Vulkan");
  cmd->callback([] {
    if (!write_data.empty()) {
      const auto objects = sim::builtinObjects();
      objects.save(std::filesystem::path(write_data) / "objects");
      const auto dir = std::filesystem::path(write_data) / "scenarios";
      std::filesystem::create_directories(dir);
      for (const auto& s : sim::validationScenarios()) sim::saveScenario(s, dir / (s.name + ".json"));
      for (int i = 0; i < 5; ++i) {
        const auto s = sim::evaluationScene(i, objects, static_cast<std::uint64_t>(i + 1));
        sim::saveScenario(s, dir / (s.name + ".json"));
      }
      fmt::print("wrote {} objects and 10 scenarios under {}\n", objects.size(), write_data);
      return;
    }
    if (out.empty()) throw Error("eval: --out DIR is required");
    const std::filesystem::path data_dir = data.empty() ? sim::defaultDataDir() : std::filesystem::path(data);
    sim::RunParams params = sim::loadRunParams(calib.empty() ? sim::defaultCalibDir() : std::filesystem::path(calib), sensor);
    params.projector.backend = cpu ? gpu::Backend::kCpu : gpu::Backend::kVulkan;
    const auto database = sim::loadDatabase(data_dir);
    const auto list = sim::evaluationScenes(data_dir, database, scenes);
    std::vector<std::uint64_t> seed_list(static_cast<std::size_t>(seeds));
    std::iota(seed_list.begin(), seed_list.end(), 1);
    sim::Runner runner(params, database);
    fmt::print("evaluation: {} scenes x {} seeds, simulated sensor '{}', on {}\n", list.size(), seeds, params.sensor.name,
               runner.deviceName());
    const sim::EvaluationResult r = sim::evaluate(runner, list, seed_list, [](const sim::SceneEvaluation& e, std::size_t done, std::size_t total) {
      fmt::print("  [{:>3}/{}] {} seed {}: dynamic {} / static {} faces, residual {}, ghost {}, missing {}, false removals {}, "
                 "unattributed {} ({:.1f} s)\n",
                 done, total, e.scene, e.seed, e.comparison.dynamic_faces, e.comparison.static_faces, e.comparison.residual,
                 e.comparison.ghost_faces, e.comparison.missing_faces, e.comparison.false_removals, e.comparison.unexplained_faces,
                 e.seconds);
      if (!e.error.empty()) fmt::print("        FAILED: {}\n", e.error);
      std::fflush(stdout);
    });
    std::filesystem::create_directories(out);
    json::writeFileAtomic(std::filesystem::path(out) / "eval.json", r.toJson());
    fmt::print("\n{}", sim::paperTable(r));
    for (const auto& [stage, v] : r.stage_ms) {
      const auto p = sim::percentiles(v);
      fmt::print("  {:<12} median {:7.1f} ms   p95 {:7.1f} ms\n", stage, p.median, p.p95);
    }
    for (const auto& n : r.total.notes) fmt::print("  note: {}\n", n);
    fmt::print("wrote {}/eval.json\n", out);
  });
}

}  // namespace facet::app
