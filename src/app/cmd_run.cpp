// facet run SCENARIO.json --out DIR [--seed N] [--sensor n10|consumer|FILE] [--recognizer facet|oracle] [--calib DIR]
//           [--data DIR] [--cpu] [--pose-error none|robot] [--registration on|off]
#include <fmt/format.h>

#include <filesystem>
#include <fstream>

#include "app/commands.hpp"
#include "app/report_html.hpp"
#include "app/sim_report.hpp"
#include "core/json_util.hpp"
#include "facet/brep/io.hpp"
#include "facet/core/error.hpp"
#include "facet/sim/run.hpp"

namespace facet::app {

void addRunCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("run",
                                 "Run a scenario (objects, views, changes) through the simulated N10 and the "
                                 "pipeline; writes result.json, world.json and pictures per view");
  static std::string scenario_path, out, calib, data, sensor = "n10", recognizer = "facet", pose_error = "none",
                                                      registration = "on";
  static std::uint64_t seed = 1;
  static bool cpu = false;
  cmd->add_option("scenario", scenario_path, "scenario JSON (docs/simulation.md)")->required();
  cmd->add_option("--out", out, "output folder")->required();
  cmd->add_option("--seed", seed, "sensor noise and recogniser seed")->capture_default_str();
  cmd->add_option("--calib", calib,
                  "calib folder (sim_n10.json, kuka_lwr4.json, hand_eye.json); found upwards by default");
  cmd->add_option("--sensor", sensor,
                  "simulated sensor: n10 (calib/sim_n10.json), consumer (calib/sim_consumer.json) or a "
                  "sim sensor JSON file")
      ->capture_default_str();
  cmd->add_option("--recognizer", recognizer,
                  "whose hypotheses the tracker deletes by: facet (its recogniser stage) or oracle "
                  "(the simulated recogniser, from the ground truth); a scenario's \"recognizer\" overrides it")
      ->capture_default_str()
      ->check(CLI::IsMember({"facet", "oracle"}));
  cmd->add_option("--data", data, "data folder with objects/ (found upwards by default; built-in objects otherwise)");
  cmd->add_flag("--cpu", cpu, "project with the CPU reference instead of Vulkan");
  addSimPoseOptions(cmd, pose_error, registration);
  cmd->callback([] {
    const sim::Scenario scenario = sim::loadScenario(scenario_path);
    sim::RunParams params =
        sim::loadRunParams(calib.empty() ? sim::defaultCalibDir() : std::filesystem::path(calib), sensor);
    params.seed = seed;
    params.recognizer = sim::parseRecognizerKind(recognizer, "--recognizer");
    params.projector.backend = cpu ? gpu::Backend::kCpu : gpu::Backend::kVulkan;
    params.png_dir = out;
    params.pose_error = sim::PoseErrorParams::forLevel(sim::parsePoseErrorLevel(pose_error, "--pose-error"));
    params.registration = registration == "on";
    std::filesystem::create_directories(out);
    sim::Runner runner(params, sim::loadDatabase(data.empty() ? sim::defaultDataDir() : std::filesystem::path(data)));
    fmt::print("scenario {}: {} objects, {} views, simulated sensor '{}', recognizer {}, on {}\n", scenario.name,
               scenario.objects.size(), scenario.views.size(), params.sensor.name,
               sim::recognizerName(scenario.recognizer.value_or(params.recognizer)), runner.deviceName());
    const sim::ScenarioResult r = runner.run(scenario);
    for (const auto& v : r.views) {
      fmt::print("  {}\n", describeView(v));
      fmt::print("    {}\n", describeRecognitions(v));
    }
    const auto dir = std::filesystem::path(out);
    const std::string result_json = r.toJson().dump(2);
    json::writeFileAtomic(dir / "result.json", result_json + "\n");
    brep::save(r.world, dir / "world.json");
    fmt::print("recognition ({}) over {} views: {}\n", sim::recognizerName(r.recognizer), r.views.size(),
               sim::describeRecognition(r.recognition()));
    fmt::print("{}\n", sim::describePoseError(r.pose_error));
    fmt::print("{}\n", verdict(r));
    report::Page page{fmt::format("facet run: {}", r.name),
                      {{"scenario", scenario_path},
                       {"seed", std::to_string(seed)},
                       {"sensor", params.sensor.name},
                       {"device", runner.deviceName()}},
                      {},
                      {}};
    page.scenarios.push_back({"result.json", "", scenario.description, r.name, "", report::worldMesh(r)});
    const auto html = report::write(dir, page, {{"result.json", nlohmann::json::parse(result_json)}});
    fmt::print("wrote {0}/result.json, {0}/world.json and pictures under {0}/{1}/\n", out, r.name);
    fmt::print("report: {}\n", html.string());
    if (!r.passed()) throw Error(fmt::format("scenario {}: expectations not met", r.name));
  });
}

}  // namespace facet::app
