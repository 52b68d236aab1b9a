// facet eval [--scenes 5] [--seeds 10] [--arm boxes|round] [--touching N] [--stacks N] [--sensor n10|consumer|n10_independent|FILE] [--recognizer both|facet|oracle] --out DIR [--cpu]
//            [--explore [--budget N]] [--pose-error none|robot] [--registration on|off] [--save-worlds DIR] [--against DIR]
// (and --write-data DIR: regenerate data/)
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <numeric>
#include <vector>

#include "app/commands.hpp"
#include "app/report_html.hpp"
#include "core/json_util.hpp"
#include "facet/core/error.hpp"
#include "facet/sim/run.hpp"

namespace facet::app {
namespace {

void printProgress(const std::string& who, const sim::SceneEvaluation& e, std::size_t done, std::size_t total) {
  fmt::print(
      "  {:<7} [{:>3}/{}] {} seed {}: dynamic {} / static {} faces, residual {}, ghost {}, missing {}, "
      "false removals {}, unattributed {}; {} views, recognised after {} (without the curved {}); recognition "
      "precision {:.2f} recall {:.2f} ({:.1f} s)\n",
      who, done, total, e.scene, e.seed, e.comparison.dynamic_faces, e.comparison.static_faces, e.comparison.residual,
      e.comparison.ghost_faces, e.comparison.missing_faces, e.comparison.false_removals, e.comparison.unexplained_faces,
      e.views, e.views_until_recognised ? std::to_string(*e.views_until_recognised) : "never",
      e.views_until_polyhedral_recognised ? std::to_string(*e.views_until_polyhedral_recognised) : "never",
      e.recognition.precision(), e.recognition.recall(), e.seconds);
  if (!e.error.empty()) fmt::print("        FAILED: {}\n", e.error);
  std::fflush(stdout);
}

void printStageTimes(const std::vector<const sim::EvaluationResult*>& results, bool by_protocol) {
  for (const auto* e : results) {
    fmt::print("stage times ({}):\n", by_protocol ? e->protocol : std::string(sim::recognizerName(e->recognizer)));
    for (const auto& [stage, v] : e->stage_ms) {
      const auto p = sim::percentiles(v);
      fmt::print("  {:<12} median {:7.1f} ms   p95 {:7.1f} ms\n", stage, p.median, p.p95);
    }
  }
}

// --explore: the fixed six views, the planner's and random ones (as many as the planner took), one
// recogniser; eval.json (fixed), eval_planned.json, eval_random.json.
// Exits non-zero (facet::Error, after every output is written) on failed runs, false removals or
// deletions nobody can judge, naming each; figures short of the paper's are goals and only printed.
void failIfAny(const std::vector<const sim::EvaluationResult*>& results) {
  std::vector<std::string> failures;
  for (const auto* e : results) {
    for (auto& f : sim::evaluationFailures(*e)) failures.push_back(std::move(f));
  }
  if (failures.empty()) return;
  throw Error(fmt::format("eval: the evaluation failed: {}", fmt::join(failures, "; ")), ErrorCode::kInvalidModel);
}

void evaluateProtocols(sim::Runner& runner, const std::vector<sim::Scenario>& list,
                       const std::vector<std::uint64_t>& seeds, const std::filesystem::path& out, std::size_t budget) {
  const auto progress = [](const char* who) {
    return [who](const sim::SceneEvaluation& e, std::size_t done, std::size_t total) {
      printProgress(who, e, done, total);
    };
  };
  sim::ExploreParams params;
  params.budget = budget;
  const sim::EvaluationResult fixed = sim::evaluate(runner, list, seeds, progress("fixed"));
  const sim::EvaluationResult planned = sim::evaluateExplore(runner, list, seeds, params, progress("planned"));
  params.mode = sim::ExploreMode::kRandom;
  const sim::EvaluationResult random = sim::evaluateExplore(runner, list, seeds, params, progress("random"), &planned);
  std::filesystem::create_directories(out);
  std::map<std::string, nlohmann::json> files;
  for (const auto& [file, e] : {std::pair{"eval.json", &fixed}, std::pair{"eval_planned.json", &planned},
                                std::pair{"eval_random.json", &random}}) {
    files[file] = e->toJson();
    json::writeFileAtomic(out / file, files[file].dump(2) + "\n");
  }
  const std::vector<const sim::EvaluationResult*> all{&fixed, &planned, &random};
  fmt::print("\n{}", sim::protocolTable(all));
  printStageTimes(all, true);
  for (const auto* e : all) fmt::print("{} ({})\n", sim::describePoseError(e->pose_error), e->protocol);
  for (const auto* e : all) {
    for (const auto& n : e->total.notes) fmt::print("  note ({}): {}\n", e->protocol, n);
  }
  const report::Page page{"facet eval: fixed, planned and random views",
                          {{"sensor", fixed.sensor},
                           {"recognizer", std::string(sim::recognizerName(fixed.recognizer))},
                           {"budget", std::to_string(budget)}},
                          {},
                          {{"fixed: the six views", "eval.json", ""},
                           {"planned: the view planner's", "eval_planned.json", ""},
                           {"random: as many random views", "eval_random.json", ""}}};
  const auto html = report::write(out, page, files);
  fmt::print("wrote {0}/eval.json, {0}/eval_planned.json, {0}/eval_random.json\nreport: {1}\n", out.string(),
             html.string());
  failIfAny(all);
}

// --against: both revisions' dynamic worlds judged against each static world (mean per seed).
void printAgainst(const sim::EvaluationResult& r, const std::string& dir) {
  const double n = static_cast<double>(std::max<std::size_t>(1, r.seeds));
  const sim::Comparison& c = r.total;
  const auto m = [n](std::size_t v) { return static_cast<double>(v) / n; };
  fmt::print("\nagainst the worlds in {} (mean per seed; both dynamic worlds judged against each static world):\n",
             dir);
  fmt::print("  {:<40} {:>14} {:>16}\n", "", "our static", "their static");
  fmt::print("  {:<40} {:>14.1f} {:>16.1f}\n", "residual, our dynamic world", m(c.residual), m(c.our_dynamic_residual));
  fmt::print("  {:<40} {:>14.1f} {:>16.1f}\n", "residual, their dynamic world", m(c.their_dynamic_residual),
             m(c.their_own_residual));
  fmt::print("  {:<40} {:>14.1f} {:>16.1f}\n", "missing faces, our dynamic world", m(c.missing_faces),
             m(c.our_dynamic_missing));
  fmt::print("  {:<40} {:>14.1f} {:>16.1f}\n", "missing faces, their dynamic world", m(c.their_dynamic_missing),
             m(c.their_own_missing));
  fmt::print("  faces of present objects found, dynamic / static: ours {:.1f} / {:.1f}, theirs {:.1f} / {:.1f}\n",
             m(c.found_dynamic), m(c.found_static), m(c.their_found_dynamic), m(c.their_found_static));
}

// What facet eval's options hold (CLI11 writes into them).
struct EvalOptions {
  int scenes = 5, seeds = 10;
  std::string out, calib, data, write_data, sensor = "n10", recognizer = "both", pose_error = "none",
                                            registration = "on";
  bool cpu = false, explore = false;
  std::string save_worlds, against;
  std::size_t budget = 12;
  // The harder scene kinds: generated instead of the stored eval_*.json when any is asked for.
  std::string arm = "boxes";
  int touching = 0, stacks = 0;
};

// --write-data DIR: the object database and the built-in scenarios, written into DIR.
void writeData(const std::string& write_data) {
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
}

// The run's parameters: the sensor (the hard setting is hard on both counts: the robot's pose error
// with a sensor that phi does not predict, unless --sensor names one), the projector, the pose error
// and the registration.
sim::RunParams runParams(const EvalOptions& o, sim::PoseErrorLevel level, bool sensor_given) {
  const std::string sensor_name = level == sim::PoseErrorLevel::kRobot && !sensor_given ? "n10_independent" : o.sensor;
  sim::RunParams params =
      sim::loadRunParams(o.calib.empty() ? sim::defaultCalibDir() : std::filesystem::path(o.calib), sensor_name);
  params.projector.backend = o.cpu ? gpu::Backend::kCpu : gpu::Backend::kVulkan;
  params.pose_error = sim::PoseErrorParams::forLevel(level);
  params.registration = o.registration == "on";
  return params;
}

// The evaluation scenes: the stored ones, or generated where a harder kind is asked for.
std::vector<sim::Scenario> evaluationList(const EvalOptions& o, const std::filesystem::path& data_dir,
                                          const brep::ObjectDatabase& database) {
  const sim::EvaluationSceneOptions kinds_of_scene{sim::parseArmShape(o.arm, "--arm"), o.touching, o.stacks};
  std::vector<sim::Scenario> list;
  if (kinds_of_scene.arm_shape == sim::ArmShape::kBoxes && o.touching == 0 && o.stacks == 0) {
    list = sim::evaluationScenes(data_dir, database, o.scenes);
  } else {
    for (int i = 0; i < o.scenes; ++i)
      list.push_back(sim::evaluationScene(i, database, static_cast<std::uint64_t>(i + 1), kinds_of_scene));
  }
  return list;
}

// The fixed views, once per recogniser; the first recogniser's run saves and compares the worlds.
std::vector<sim::EvaluationResult> evaluateFixed(const EvalOptions& o, sim::Runner& runner,
                                                 const std::vector<sim::RecognizerKind>& kinds,
                                                 const std::vector<sim::Scenario>& list,
                                                 const std::vector<std::uint64_t>& seed_list) {
  std::vector<sim::EvaluationResult> results;
  for (const sim::RecognizerKind kind : kinds) {
    runner.params().recognizer = kind;
    const sim::EvaluationWorlds worlds =
        results.empty() ? sim::EvaluationWorlds{o.save_worlds, o.against} : sim::EvaluationWorlds{};
    results.push_back(sim::evaluate(
        runner, list, seed_list,
        [kind](const sim::SceneEvaluation& e, std::size_t done, std::size_t total) {
          printProgress(std::string(sim::recognizerName(kind)), e, done, total);
        },
        worlds));
  }
  return results;
}

// eval.json (the first recogniser's, the second's figures beside and in eval_<recogniser>.json), the
// report, the paper's table and the notes; throws on failed runs, false removals or unjudged deletions.
void writeFixedResults(const EvalOptions& o, const std::vector<sim::EvaluationResult>& results) {
  const sim::EvaluationResult& r = results.front();
  std::filesystem::create_directories(o.out);
  nlohmann::json doc = r.toJson();
  report::Page page{"facet eval: dynamic vs static",
                    {{"sensor", r.sensor}},
                    {},
                    {{fmt::format("recognizer {}", sim::recognizerName(r.recognizer)), "eval.json", ""}}};
  std::map<std::string, nlohmann::json> files;
  if (results.size() == 2) {
    // eval.json keeps its layout (the first recogniser's); the second's figures beside, in full in their own file.
    const sim::EvaluationResult& b = results.back();
    const std::string file = fmt::format("eval_{}.json", sim::recognizerName(b.recognizer));
    const nlohmann::json other = b.toJson();
    const std::string text = other.dump(2) + "\n";
    json::writeFileAtomic(std::filesystem::path(o.out) / file, text);
    doc["beside"] = {{"file", file}};
    for (const char* key : {"recognizer", "failed_runs", "total", "mean_per_seed", "recognition"})
      doc["beside"][key] = other[key];
    files[file] = other;
    page.evaluation.push_back({fmt::format("recognizer {}", sim::recognizerName(b.recognizer)), file, ""});
  }
  json::writeFileAtomic(std::filesystem::path(o.out) / "eval.json", doc.dump(2) + "\n");
  files["eval.json"] = doc;
  const auto html = report::write(o.out, page, files);
  fmt::print("\n{}", results.size() == 2 ? sim::paperTable(r, results.back()) : sim::paperTable(r));
  std::vector<const sim::EvaluationResult*> all;
  for (const auto& e : results) all.push_back(&e);
  if (!o.against.empty()) printAgainst(r, o.against);
  printStageTimes(all, false);
  for (const auto& e : results)
    fmt::print("{} ({})\n", sim::describePoseError(e.pose_error), sim::recognizerName(e.recognizer));
  for (const auto& e : results) {
    for (const auto& n : e.total.notes) fmt::print("  note ({}): {}\n", sim::recognizerName(e.recognizer), n);
  }
  if (results.size() == 2)
    fmt::print("wrote {0}/eval_{1}.json\n", o.out, sim::recognizerName(results.back().recognizer));
  fmt::print("wrote {}/eval.json\nreport: {}\n", o.out, html.string());
  failIfAny(all);
}

// facet eval: the scenes run with and without their changes, per recogniser (or, with --explore, per
// protocol); `sensor_given`: --sensor was on the command line.
void runEval(const EvalOptions& o, bool sensor_given) {
  if (!o.write_data.empty()) {
    writeData(o.write_data);
    return;
  }
  if (o.out.empty()) throw Error("eval: --out DIR is required");
  if (o.explore && (!o.save_worlds.empty() || !o.against.empty()))
    throw Error("eval: --save-worlds and --against go with the fixed views, not --explore");
  const std::filesystem::path data_dir = o.data.empty() ? sim::defaultDataDir() : std::filesystem::path(o.data);
  const sim::PoseErrorLevel level = sim::parsePoseErrorLevel(o.pose_error, "--pose-error");
  sim::RunParams params = runParams(o, level, sensor_given);
  const auto database = sim::loadDatabase(data_dir);
  std::vector<sim::Scenario> list = evaluationList(o, data_dir, database);
  std::vector<std::uint64_t> seed_list(static_cast<std::size_t>(o.seeds));
  std::iota(seed_list.begin(), seed_list.end(), 1);
  std::vector<sim::RecognizerKind> kinds;
  if (o.recognizer == "both")
    kinds = {sim::RecognizerKind::kFacet, sim::RecognizerKind::kOracle};
  else
    kinds = {sim::parseRecognizerKind(o.recognizer, "--recognizer")};
  sim::Runner runner(params, database);
  if (o.explore) {
    runner.params().recognizer = kinds.front();  // "both" means facet here
    fmt::print(
        "evaluation: {} scenes x {} seeds, views fixed, planned (budget {}) and random, simulated sensor '{}' "
        "(measurability {}), pose error {}, registration {}, recognizer {}, on {}\n",
        list.size(), o.seeds, o.budget, params.sensor.name, sim::measurabilityName(params.sensor.params.measurability),
        o.pose_error, o.registration, sim::recognizerName(kinds.front()), runner.deviceName());
    evaluateProtocols(runner, list, seed_list, o.out, o.budget);
    return;
  }
  fmt::print(
      "evaluation: {} scenes x {} seeds, simulated sensor '{}' (measurability {}), pose error {}, registration {}, "
      "recognizer {}, on {}\n",
      list.size(), o.seeds, params.sensor.name, sim::measurabilityName(params.sensor.params.measurability),
      o.pose_error, o.registration, o.recognizer, runner.deviceName());
  writeFixedResults(o, evaluateFixed(o, runner, kinds, list, seed_list));
}

}  // namespace

void addEvalCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("eval",
                                 "The paper's evaluation (4.1): dynamic vs static reconstruction of the "
                                 "evaluation scenes over several seeds; writes eval.json");
  static EvalOptions o;
  cmd->add_option("--scenes", o.scenes, "number of evaluation scenes (1..5)")
      ->capture_default_str()
      ->check(CLI::Range(1, 5));
  cmd->add_option("--arm", o.arm,
                  "the arm of view 1: boxes (the stored scenes) or round (forearm and hand as tessellated "
                  "cylinders, drawn resting on the table and holding an object)")
      ->capture_default_str()
      ->check(CLI::IsMember({"boxes", "round"}));
  cmd->add_option("--touching", o.touching, "objects put down touching another (gap 0-2 mm) per scene")
      ->capture_default_str()
      ->check(CLI::Range(0, 4));
  cmd->add_option("--stacks", o.stacks, "objects stacked on another's top per scene")
      ->capture_default_str()
      ->check(CLI::Range(0, 3));
  cmd->add_option("--seeds", o.seeds, "seeds per scene (1, 2, ...)")->capture_default_str()->check(CLI::Range(1, 1000));
  cmd->add_option("--out", o.out, "output folder");
  cmd->add_option("--calib", o.calib, "calib folder; found upwards by default");
  auto* sensor_opt =
      cmd->add_option("--sensor", o.sensor,
                      "simulated sensor: n10 (calib/sim_n10.json), consumer (calib/sim_consumer.json: "
                      "a noisier consumer depth camera with holes at grazing walls), n10_independent "
                      "(calib/sim_n10_independent.json: the N10 deciding what it measures with its own model, "
                      "not phi's; the default with --pose-error robot) or a sim sensor JSON file")
          ->capture_default_str();
  addSimPoseOptions(cmd, o.pose_error, o.registration);
  cmd->add_option("--recognizer", o.recognizer,
                  "whose hypotheses the tracker deletes by: facet (its recogniser stage), oracle "
                  "(the simulated recogniser, from the ground truth) or both, side by side "
                  "(eval.json: facet, eval_oracle.json: oracle)")
      ->capture_default_str()
      ->check(CLI::IsMember({"both", "facet", "oracle"}));
  cmd->add_option("--data", o.data, "data folder (objects/, scenarios/); found upwards by default");
  cmd->add_option("--write-data", o.write_data,
                  "write the object database and the built-in scenarios into this folder and stop");
  cmd->add_flag("--cpu", o.cpu, "project with the CPU reference instead of Vulkan");
  cmd->add_flag("--explore", o.explore,
                "beside the fixed six views, the view planner's views and random ones (as many as the "
                "planner took), with one recogniser (facet unless --recognizer oracle)");
  cmd->add_option("--budget", o.budget, "--explore: views per run at most")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--save-worlds", o.save_worlds,
                  "write each run's final dynamic and static worlds into this folder "
                  "(<scene>_seed<k>_dynamic.json, _static.json; the first recogniser's)");
  cmd->add_option("--against", o.against,
                  "compare with the worlds another revision saved in this folder (--save-worlds): "
                  "both dynamic worlds judged against each static world, so that a better or worse "
                  "static run does not move the figures (the first recogniser's)")
      ->check(CLI::ExistingDirectory);
  cmd->callback([sensor_opt] { runEval(o, sensor_opt->count() > 0); });
}

}  // namespace facet::app
