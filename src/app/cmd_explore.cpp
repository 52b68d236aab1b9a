// facet explore SCENARIO.json --out DIR [--budget N] [--random] [--seed N] [--sensor n10|consumer|FILE]
//               [--recognizer facet|oracle] [--calib DIR] [--data DIR] [--cpu] [--png] [--pose-error none|robot]
//               [--registration on|off]
#include <fmt/format.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>

#include "app/commands.hpp"
#include "app/report_html.hpp"
#include "app/sim_report.hpp"
#include "core/json_util.hpp"
#include "facet/brep/io.hpp"
#include "facet/core/error.hpp"
#include "facet/sim/run.hpp"

namespace facet::app {
namespace {

struct ExploreOptions {
  std::string scenario_path, out, calib, data, sensor = "n10", recognizer = "facet", pose_error = "none",
                                               registration = "on";
  std::uint64_t seed = 1;
  std::size_t budget = 12;
  bool random = false, cpu = false, png = false;
};

// "planned c17: score 2.213 = waiting 1.000 + unrecognised 0.500 + predicted 0.500 + table 0.020 + stale 0.500 - travel 0.307 (...)".
std::string describeChoice(const sim::ViewResult& v) {
  if (!v.planned) return "listed in the scenario";
  const sim::PlannedView& p = *v.planned;
  if (p.random) return fmt::format("random {}", p.candidate);
  const nbv::ScoreTerms& t = p.terms;
  return fmt::format(
      "planned {}: score {:.3f} = waiting {:.3f} + unrecognised {:.3f} + predicted {:.3f} + table {:.3f} + stale {:.3f}"
      " - travel {:.3f}{} ({}); plan {:.0f} ms",
      p.candidate, t.total, t.waiting, t.unrecognised, t.predicted, t.unseen_table, t.stale, t.travel,
      p.stopOverruled() ? ", taken though the plan said stop (changes to come)" : "", p.plan.reason, p.planMs());
}

// One line per view, as it is taken.
void printView(const sim::ViewResult& v) {
  fmt::print("  view {} ({}): {}; A {} V {} R {} O {}, deleted {}, world {} -> {} faces, ghost {}; {:.0f} ms\n", v.view,
             v.label, describeChoice(v), v.added.size(), v.validated.size(), v.removed.size(), v.occluded.size(),
             v.deleted, v.world_faces_before, v.world_faces_after, v.ghost_faces, v.timings.pipeline_ms);
  std::fflush(stdout);
}

nlohmann::json viewJson(const sim::ViewResult& v) {
  std::vector<double> q;
  for (Eigen::Index k = 0; k < v.q_rad.size(); ++k) q.push_back(v.q_rad(k) * 180.0 / std::numbers::pi);
  nlohmann::json j = {
      {"view", v.view}, {"label", v.label}, {"q_deg", q}, {"T_world_cam", json::fromPose(v.T_world_cam)}};
  j["source"] = !v.planned ? "scenario" : v.planned->random ? "random" : "planned";
  if (!v.planned) return j;
  j.update(sim::toJson(*v.planned));  // the same record as result.json's
  return j;
}

// views.json: the views the exploration took and why.
std::string viewsJson(const sim::ScenarioResult& r, const sim::ExploreParams& params, std::size_t candidates) {
  nlohmann::json j;
  j["format"] = "facet.explore/1";
  j["scenario"] = r.name;
  j["mode"] = std::string(sim::exploreModeName(params.mode));
  j["budget"] = params.budget;
  j["candidates"] = candidates;
  j["stopped"] = r.stopped;
  j["views"] = nlohmann::json::array();
  for (const auto& v : r.views) j["views"].push_back(viewJson(v));
  return j.dump(2) + "\n";
}

void runExplore(const ExploreOptions& o) {
  const sim::Scenario scenario = sim::loadScenario(o.scenario_path);
  sim::RunParams params =
      sim::loadRunParams(o.calib.empty() ? sim::defaultCalibDir() : std::filesystem::path(o.calib), o.sensor);
  params.seed = o.seed;
  params.recognizer = sim::parseRecognizerKind(o.recognizer, "--recognizer");
  params.projector.backend = o.cpu ? gpu::Backend::kCpu : gpu::Backend::kVulkan;
  params.pose_error = sim::PoseErrorParams::forLevel(sim::parsePoseErrorLevel(o.pose_error, "--pose-error"));
  params.registration = o.registration == "on";
  const std::filesystem::path dir(o.out);
  if (o.png) params.png_dir = dir;
  std::filesystem::create_directories(dir);
  sim::Runner runner(params, sim::loadDatabase(o.data.empty() ? sim::defaultDataDir() : std::filesystem::path(o.data)));
  sim::ExploreParams explore;
  explore.budget = o.budget;
  explore.mode = o.random ? sim::ExploreMode::kRandom : sim::ExploreMode::kPlanned;
  explore.on_view = [](const sim::ViewResult& v, const brep::BRep&) { printView(v); };
  const std::size_t candidates = runner.candidates(scenario, explore.candidates).size();
  fmt::print(
      "scenario {} ({} views): {} objects; at most {} views, after the first {} among {} reachable candidates; "
      "simulated sensor '{}', recognizer {}, on {}\n",
      scenario.name, sim::viewModeName(scenario.mode), scenario.objects.size(), o.budget,
      sim::exploreModeName(explore.mode), candidates, params.sensor.name,
      sim::recognizerName(scenario.recognizer.value_or(params.recognizer)), runner.deviceName());
  const sim::ScenarioResult r = runner.explore(scenario, explore);
  const std::string result_json = r.toJson().dump(2);
  json::writeFileAtomic(dir / "result.json", result_json + "\n");
  json::writeFileAtomic(dir / "views.json", viewsJson(r, explore, candidates));
  brep::save(r.world, dir / "world.json");
  fmt::print("stopped after {} views: {}\n", r.views.size(), r.stopped);
  fmt::print("recognition ({}) over {} views: {}\n", sim::recognizerName(r.recognizer), r.views.size(),
             sim::describeRecognition(r.recognition()));
  fmt::print("{}\n", sim::describePoseError(r.pose_error));
  fmt::print("{}\n", verdict(r));
  fmt::print("wrote {0}/result.json, {0}/views.json, {0}/world.json{1}\n", o.out,
             o.png ? fmt::format(" and pictures under {}/{}/", o.out, r.name) : "");
  report::Page page{fmt::format("facet explore: {}", r.name),
                    {{"scenario", o.scenario_path},
                     {"mode", std::string(sim::exploreModeName(explore.mode))},
                     {"stopped", r.stopped},
                     {"seed", std::to_string(o.seed)},
                     {"device", runner.deviceName()}},
                    {},
                    {}};
  page.scenarios.push_back({"result.json", "", scenario.description,
                            o.png ? std::filesystem::path(r.name) : std::filesystem::path(),
                            "facet explore writes them with --png", report::worldMesh(r)});
  fmt::print("report: {}\n", report::write(dir, page, {{"result.json", nlohmann::json::parse(result_json)}}).string());
  if (!r.passed()) throw Error(fmt::format("scenario {}: expectations of its first view not met", r.name));
}

}  // namespace

void addExploreCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("explore",
                                 "Run a scenario with the view planner choosing every view after the first "
                                 "(active vision); writes result.json, views.json, world.json");
  static ExploreOptions o;
  cmd->add_option("scenario", o.scenario_path, "scenario JSON, fixed or \"mode\": \"planned\" (docs/simulation.md)")
      ->required();
  cmd->add_option("--out", o.out, "output folder")->required();
  cmd->add_option("--budget", o.budget, "views at most, the first included")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  cmd->add_flag("--random", o.random, "the random baseline: views drawn among the same candidates instead of planned");
  cmd->add_option("--seed", o.seed, "sensor noise, recogniser and random-view seed")->capture_default_str();
  cmd->add_option("--calib", o.calib,
                  "calib folder (sim_n10.json, kuka_lwr4.json, hand_eye.json); found upwards by default");
  cmd->add_option("--sensor", o.sensor, "simulated sensor: n10, consumer or a sim sensor JSON file")
      ->capture_default_str();
  cmd->add_option("--recognizer", o.recognizer,
                  "whose hypotheses the tracker deletes by: facet or oracle; a scenario's "
                  "\"recognizer\" overrides it")
      ->capture_default_str()
      ->check(CLI::IsMember({"facet", "oracle"}));
  cmd->add_option("--data", o.data, "data folder with objects/ (found upwards by default; built-in objects otherwise)");
  cmd->add_flag("--cpu", o.cpu, "project with the CPU reference instead of Vulkan");
  cmd->add_flag("--png", o.png, "pictures per view under DIR/<scenario>/ (as facet run writes them)");
  addSimPoseOptions(cmd, o.pose_error, o.registration);
  cmd->callback([] { runExplore(o); });
}

}  // namespace facet::app
