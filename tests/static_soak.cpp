// Static soak: a scene that never changes, looked at from the arm's reachable views over and over
// (drawn at random among sim::Runner::candidates), with the robot's pose error (the sensor captures at
// the true pose, facet is told the reported one) and the tracker's registration on or off. Nothing
// changes, so every deletion of a face of a present object or of the table is a false removal (by
// the simulation's bookkeeping, ViewResult::false_removals). Prints one JSON document; exit status 0
// when there was no false removal, no refused view and the world stayed valid.
//   facet_static_soak --views 2000 --pose-error robot --registration on
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <fstream>
#include <map>
#include <random>

#include "facet/core/error.hpp"
#include "facet/sim/objects.hpp"
#include "facet/sim/run.hpp"
#include "facet/sim/scene.hpp"
#include "facet/update/update.hpp"

int main(int argc, char** argv) {
  using namespace facet;
  CLI::App app{"facet static soak: an unchanging scene, many views, the robot's pose error; counts false removals"};
  int views = 2000, objects = 7;
  std::uint64_t seed = 1;
  std::string pose_error = "robot", registration = "on", sensor_file, json_path;
  app.add_option("--views", views, "views to integrate")->check(CLI::PositiveNumber);
  app.add_option("--objects", objects, "objects on the table")->check(CLI::Range(1, 12));
  app.add_option("--seed", seed, "scene, view draws, sensor noise and the robot's errors");
  app.add_option("--pose-error", pose_error, "none or robot")->check(CLI::IsMember({"none", "robot"}));
  app.add_option("--registration", registration, "on or off")->check(CLI::IsMember({"on", "off"}));
  app.add_option("--sensor", sensor_file, "sim sensor JSON (default: the nominal N10)");
  app.add_option("--json", json_path, "write the figures here too");
  CLI11_PARSE(app, argc, argv);
  try {
    const brep::ObjectDatabase db = sim::builtinObjects();
    sim::RunParams params;
    params.seed = seed;
    params.pose_error = sim::PoseErrorParams::forLevel(sim::parsePoseErrorLevel(pose_error, "--pose-error"));
    params.registration = registration == "on";
    if (!sensor_file.empty()) params.sensor = sim::loadSimSensorConfig(sensor_file);
    sim::Runner runner(params, db);
    sim::Scenario scenario;
    scenario.name = "static_soak";
    scenario.objects = sim::randomObjects(db, objects, seed);
    const std::vector<nbv::Candidate>& candidates = runner.candidates(scenario);
    std::mt19937_64 rng(seed);
    for (int v = 0; v < views; ++v) {
      const nbv::Candidate& c = candidates[rng() % candidates.size()];
      sim::ViewSpec spec;
      spec.label = c.label;
      spec.q_rad = c.q_rad;
      scenario.views.push_back(std::move(spec));
    }
    const auto t0 = std::chrono::steady_clock::now();
    nlohmann::json out = {
        {"views", views},           {"objects", objects},           {"seed", seed},
        {"pose_error", pose_error}, {"registration", registration}, {"candidates", candidates.size()}};
    std::size_t false_removals = 0, removed = 0, deleted = 0, unrecorded = 0;
    std::map<std::string, std::size_t> by_rule;  // the deletions by rule: in an unchanging scene only merges
    bool ok = true;
    try {
      const sim::ScenarioResult r = runner.run(scenario);
      for (const auto& v : r.views) {
        false_removals += v.false_removals.size();
        removed += v.removed.size();
        deleted += v.deleted;
        unrecorded += v.unrecorded_deletions.size();
        for (const auto& d : v.update.deleted) ++by_rule[update::toString(d.rule)];
      }
      out["pose_error_applied"] = sim::describePoseError(r.pose_error);
      out["world_faces"] = r.world.faces().size();
      out["world_valid"] = r.world.validate().empty();
      ok = out["world_valid"].get<bool>();
    } catch (const Error& e) {  // a refused view or a failed step: the soak stops there and says so
      out["error"] = e.what();
      ok = false;
    }
    out["false_removals"] = false_removals;
    out["removed"] = removed;
    out["deleted"] = deleted;  // merges included
    out["deleted_by_rule"] = by_rule;
    out["unrecorded_deletions"] = unrecorded;
    // Nothing moves: every deletion is a face merged into another (or superseded by a better fit of the
    // same surface); a deletion by any removal rule, or one the bookkeeping cannot judge, fails.
    std::size_t removal_deletions = 0;
    for (const auto& [rule, n] : by_rule) {
      if (rule != update::toString(update::DeletionRule::kMerged) &&
          rule != update::toString(update::DeletionRule::kSuperseded))
        removal_deletions += n;
    }
    out["removal_deletions"] = removal_deletions;
    out["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ok = ok && false_removals == 0 && unrecorded == 0 && removal_deletions == 0;
    out["passed"] = ok;
    fmt::print("{}\n", out.dump(1));
    if (!json_path.empty()) std::ofstream(json_path) << out.dump(1) << "\n";
    return ok ? 0 : 1;
  } catch (const Error& e) {
    fmt::print(stderr, "facet_static_soak: {}\n", e.what());
    return 2;
  }
}
