// facet demo [--out DIR] [--quick] [--recognizer facet|oracle]: the paper's validation scenarios and the five-scene evaluation in
// simulation, printed as the paper's table with one verdict per scenario; report.json and pictures.
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "app/commands.hpp"
#include "app/report_html.hpp"
#include "app/sim_report.hpp"
#include "core/json_util.hpp"
#include "facet/brep/io.hpp"
#include "facet/brep/shapes.hpp"
#include "facet/core/error.hpp"
#include "facet/sim/run.hpp"

namespace facet::app {
namespace {

// The demo's explored runs stop at this many views (the planner usually stops before).
constexpr std::size_t kDemoBudget = 10;

// The static sample scene (kept: `facet brep validate` and `export` are tested on its file).
void writeSampleScene(const std::filesystem::path& dir) {
  const auto objects = brep::shapes::sampleObjects();
  const brep::BRep scene = brep::BRep::build(brep::shapes::tableScene(1.2, 0.8, objects));
  const auto violations = scene.validate();
  if (!violations.empty()) throw Error(fmt::format("sample scene is invalid: {}", violations.front().message));
  brep::save(scene, dir / "sample_scene.json");
  brep::exportPly(scene, dir / "sample_scene.ply");
}

// Active vision: the planner's views beside the fixed six on the evaluation scenes, one seed. Its
// figures are informative; its failures (sim::evaluationFailures) are added to `failures`.
nlohmann::json exploreBeside(sim::Runner& runner, const std::vector<sim::Scenario>& scenes,
                             const sim::EvaluationResult& fixed, std::vector<std::string>& failures) {
  sim::ExploreParams params;
  params.budget = kDemoBudget;
  fmt::print(
      "\nActive vision: the view planner picks every view after the first (at most {}), same scenes and changes, "
      "seed 1\n",
      params.budget);
  const sim::EvaluationResult planned = sim::evaluateExplore(
      runner, scenes, {1}, params, [](const sim::SceneEvaluation& x, std::size_t done, std::size_t total) {
        fmt::print(
            "  [{}/{}] {} seed {}: {} views, dynamic {} / static {} faces, residual {}, ghost {}, missing {} "
            "({:.1f} s)\n",
            done, total, x.scene, x.seed, x.views, x.comparison.dynamic_faces, x.comparison.static_faces,
            x.comparison.residual, x.comparison.ghost_faces, x.comparison.missing_faces, x.seconds);
        if (!x.error.empty()) fmt::print("        FAILED: {}\n", x.error);
        std::fflush(stdout);
      });
  fmt::print("\n{}", sim::protocolTable({&fixed, &planned}));
  for (auto& f : sim::evaluationFailures(planned)) failures.push_back(std::move(f));
  return planned.toJson();
}

// What facet demo's options hold (CLI11 writes into them).
struct DemoOptions {
  std::string out_dir = "facet-demo";
  bool quick = false, cpu = false;
  int seeds = 1;
  std::string recognizer = "facet";
};

// Validation (paper 4.2), one scenario per kind of change: each run, its views printed, its verdict
// added to `verdicts`, its record to the report and its section to the page. True when every
// scenario's expectations were met.
bool runValidation(sim::Runner& runner, const std::filesystem::path& data_dir, bool quick, nlohmann::json& report,
                   report::Page& page, std::vector<std::string>& verdicts) {
  std::vector<sim::Scenario> validation;
  for (const auto& s : sim::validationScenarios()) {
    const auto path = data_dir / "scenarios" / (s.name + ".json");
    validation.push_back(std::filesystem::exists(path) ? sim::loadScenario(path) : s);
  }
  if (quick) validation.resize(2);
  bool all_passed = true;
  fmt::print("Validation (paper 4.2), one scenario per kind of change:\n");
  for (const auto& s : validation) {
    const sim::ScenarioResult r = runner.run(s);
    fmt::print("  {}: {}\n", s.name, s.description);
    for (const auto& v : r.views) fmt::print("    {}\n      {}\n", describeView(v), describeRecognitions(v));
    verdicts.push_back(verdict(r));
    all_passed = all_passed && r.passed();
    page.scenarios.push_back({"report.json", fmt::format("/scenarios/{}", report["scenarios"].size()), s.description,
                              std::filesystem::path("pictures") / r.name, "", report::worldMesh(r)});
    report["scenarios"].push_back(r.toJson());
  }
  return all_passed;
}

// Evaluation (paper 4.1): each scene with its changes against a static run of its final scene, per seed.
sim::EvaluationResult evaluateScenes(sim::Runner& runner, const std::vector<sim::Scenario>& scenes, int seeds) {
  std::vector<std::uint64_t> seed_list;
  for (int s = 1; s <= seeds; ++s) seed_list.push_back(static_cast<std::uint64_t>(s));
  fmt::print("\nEvaluation (paper 4.1): {} scene(s) x {} seed(s), dynamic run vs static run of the final scene\n",
             scenes.size(), seed_list.size());
  return sim::evaluate(
      runner, scenes, seed_list, [](const sim::SceneEvaluation& x, std::size_t done, std::size_t total) {
        fmt::print("  [{}/{}] {} seed {}: dynamic {} / static {} faces, residual {}, ghost {}, missing {} ({:.1f} s)\n",
                   done, total, x.scene, x.seed, x.comparison.dynamic_faces, x.comparison.static_faces,
                   x.comparison.residual, x.comparison.ghost_faces, x.comparison.missing_faces, x.seconds);
        if (!x.error.empty()) fmt::print("        FAILED: {}\n", x.error);
        std::fflush(stdout);
      });
}

// The paper's table, the stage times, the notes and the verdicts (the scenarios', then the
// evaluation's); returns the evaluation's failures.
std::vector<std::string> printEvaluation(const sim::EvaluationResult& e, const std::vector<std::string>& verdicts) {
  fmt::print("\n{}", sim::paperTable(e));
  fmt::print("\nper view (ms):");
  for (const char* stage : {"reconstruct", "project", "classify", "update", "pipeline"}) {
    const auto it = e.stage_ms.find(stage);  // absent when every run failed
    const auto p = sim::percentiles(it == e.stage_ms.end() ? std::vector<double>{} : it->second);
    fmt::print("  {} {:.1f} (p95 {:.1f})", stage, p.median, p.p95);
  }
  fmt::print("\n");
  for (const auto& n : e.total.notes) fmt::print("  note: {}\n", n);
  fmt::print("\nVerdicts:\n");
  for (const auto& v : verdicts) fmt::print("  {}\n", v);
  // A failure (a failed run, a false removal, a deletion nobody can judge, a scenario's expectation
  // not met) ends the demo non-zero; a residual or ghost faces above zero fall short of the paper's
  // figures (its residual is 1 face): a goal, printed, not a failure.
  std::vector<std::string> failures = sim::evaluationFailures(e);
  const sim::EvaluationVerdict verdict = sim::evaluationVerdict(e);
  fmt::print(
      "  {} evaluation             residual {}, ghost faces {}, missing faces {}, failed runs {}, false removals {}\n",
      sim::toString(verdict), e.total.residual, e.total.ghost_faces, e.total.missing_faces, e.errors,
      e.total.false_removals);
  if (verdict == sim::EvaluationVerdict::kGoal)
    fmt::print("       (GOAL: no failure, but the figures are short of the paper's; its residual is 1 face per run)\n");
  for (const auto& f : failures) fmt::print("       FAILED: {}\n", f);
  return failures;
}

// facet demo: the sample scene, the validation scenarios, the evaluation and the planner's views beside
// it; report.json and report.html. Throws (after every output is written) when anything failed.
void runDemo(const DemoOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::filesystem::path out(o.out_dir);
  std::filesystem::create_directories(out);
  writeSampleScene(out);
  const std::filesystem::path data_dir = sim::defaultDataDir();
  sim::RunParams params = sim::loadRunParams(sim::defaultCalibDir());
  params.projector.backend = o.cpu ? gpu::Backend::kCpu : gpu::Backend::kVulkan;
  params.png_dir = out / "pictures";
  params.recognizer = sim::parseRecognizerKind(o.recognizer, "--recognizer");
  const auto database = sim::loadDatabase(data_dir);
  sim::Runner runner(params, database);
  fmt::print(
      "facet demo: simulated ENSENSO N10 on a KUKA LWR 4 ({} objects in the database), recognizer {}, "
      "projector on {}\n\n",
      database.size(), o.recognizer, runner.deviceName());

  nlohmann::json report;
  report["format"] = "facet.demo/1";
  report["device"] = runner.deviceName();
  report["recognizer"] = o.recognizer;
  report["scenarios"] = nlohmann::json::array();
  std::vector<std::string> verdicts;
  report::Page page{"facet demo: the paper's validation scenarios and evaluation in simulation", {}, {}, {}};
  const bool all_passed = runValidation(runner, data_dir, o.quick, report, page, verdicts);

  runner.params().png_dir.clear();  // the evaluation runs many views; pictures only for validation
  const auto scenes = sim::evaluationScenes(data_dir, database, o.quick ? 1 : 5);
  const sim::EvaluationResult e = evaluateScenes(runner, scenes, o.seeds);
  report["evaluation"] = e.toJson();

  std::vector<std::string> failures = printEvaluation(e, verdicts);
  report["explore"] = exploreBeside(runner, scenes, e, failures);
  const bool eval_clean = failures.empty();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  report["seconds"] = seconds;
  report["passed"] = all_passed && eval_clean;
  json::writeFileAtomic(out / "report.json", report.dump(2) + "\n");
  page.facts = {{"device", runner.deviceName()},
                {"recognizer", o.recognizer},
                {"seeds", std::to_string(o.seeds)},
                {"verdict", report["passed"].get<bool>() ? "PASS" : "FAIL"},
                {"seconds", fmt::format("{:.1f}", seconds)}};
  page.evaluation = {{"fixed: the six views", "report.json", "/evaluation"},
                     {"planned: the view planner's, seed 1", "report.json", "/explore"}};
  const auto html = report::write(out, page, {{"report.json", report}});
  fmt::print(
      "\n{}; {:.1f} s. Wrote {}/report.json, pictures under {}/pictures/ (per view: world before/after, "
      "overlay: validated green, added blue, removed red, occluded dark grey, explained light grey, "
      "faces outlined, legend; the simulated cloud)\n",
      all_passed && eval_clean ? "all scenarios as expected, no violations" : "some expectations NOT met", seconds,
      out.string(), out.string());
  fmt::print("report: {}\n", html.string());
  if (!all_passed || !eval_clean) {
    std::vector<std::string> why = failures;
    if (!all_passed) why.insert(why.begin(), "a scenario's expectations were not met (FAIL above)");
    throw Error(fmt::format("demo: {}", fmt::join(why, "; ")), ErrorCode::kInvalidModel);
  }
}

}  // namespace

void addDemoCommand(CLI::App& app) {
  auto* demo = app.add_subcommand("demo",
                                  "The paper's validation scenarios and evaluation in simulation "
                                  "(simulated ENSENSO N10 on an LWR 4): table, verdicts, report.json, pictures");
  static DemoOptions o;
  demo->add_option("--out", o.out_dir, "output folder")->capture_default_str();
  demo->add_option("--seeds", o.seeds, "seeds for the evaluation")->capture_default_str()->check(CLI::Range(1, 100));
  demo->add_flag("--quick", o.quick, "two validation scenarios and one evaluation scene (for tests)");
  demo->add_option("--recognizer", o.recognizer,
                   "whose hypotheses the tracker deletes by: facet (its recogniser stage) or "
                   "oracle (the simulated recogniser, from the ground truth)")
      ->capture_default_str()
      ->check(CLI::IsMember({"facet", "oracle"}));
  demo->add_flag("--cpu", o.cpu, "project with the CPU reference instead of Vulkan");
  demo->callback([] { runDemo(o); });
}

}  // namespace facet::app
