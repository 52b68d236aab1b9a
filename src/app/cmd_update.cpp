// facet update --world W.json --current C.json --pose T.txt [--hypotheses H.json] [--objects DIR]
//              [--policy P] [--calib F | --intrinsics K --size WxH] [--registration on|off]
//              [--registration-params R.json] --out W2.json --report report.json [--state S.json] [--png DIR]
#include <fmt/format.h>

#include <filesystem>
#include <fstream>

#include "app/commands.hpp"
#include "core/image_io.hpp"
#include "core/json_util.hpp"
#include "facet/brep/io.hpp"
#include "facet/core/error.hpp"
#include "facet/recon/io.hpp"
#include "facet/tracker/tracker.hpp"

namespace facet::app {

void addUpdateCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("update", "Integrate one view into a world model (classify, merge, delete)");
  static std::string world, current, pose, hypotheses, objects, policy = "paper", calib = "calib/ensenso_n10.json", out,
                                                                report, png, intrinsics, size, state;
  cmd->add_option("--world", world,
                  "world model B-Rep JSON, or a tracker state file (facet track --state, --state "
                  "here): then the face history and hypotheses go on from it")
      ->required();
  cmd->add_option("--current", current, "current view B-Rep JSON (world frame)")->required();
  cmd->add_option("--pose", pose, "T_world_cam: 4 lines of 4 numbers")->required();
  cmd->add_option("--hypotheses", hypotheses, "object hypotheses JSON: [{id, model, T_world_model}]");
  cmd->add_option("--objects", objects, "object database folder (model B-Reps, file stem = name)");
  cmd->add_option("--policy", policy, "deletion policy: paper, removed-only, rings, aging")->capture_default_str();
  auto* calib_opt = cmd->add_option("--calib", calib, "sensor file (camera + limits)")->capture_default_str();
  auto* k_opt = cmd->add_option("--intrinsics", intrinsics, "3 x 3 matrix K in a text file (nominal limits)");
  cmd->add_option("--size", size, "image size WxH with --intrinsics");
  k_opt->excludes(calib_opt);
  cmd->add_option("--out", out, "updated world model B-Rep JSON")->required();
  cmd->add_option("--report", report, "view report JSON")->required();
  cmd->add_option("--png", png, "folder for the classification overlay");
  cmd->add_option("--state", state,
                  "also write the whole tracker state here (world, face history, hypotheses), for the "
                  "next view's --world");
  static RegistrationOptions reg;
  addRegistrationOptions(cmd, reg);
  cmd->callback([] {
    TrackerConfig config;
    config.registration = reg.params();
    config.sensor = sensorFromOptions(intrinsics.empty() ? calib : "", intrinsics, size, "update");
    config.update.policy = update::deletionPolicyFromString(policy);
    brep::ObjectDatabase db = objects.empty() ? brep::ObjectDatabase{} : brep::ObjectDatabase::load(objects);
    const std::vector<scene::Hypothesis> hyps =
        hypotheses.empty() ? std::vector<scene::Hypothesis>{} : scene::loadHypotheses(hypotheses);
    SceneTracker tracker(config, std::move(db));
    tracker.load(world);
    const std::size_t faces_before = tracker.world().faces().size();
    const brep::BRep c = brep::load(current);
    const Eigen::Isometry3d T = recon::loadPoseTxt(pose);
    const ViewReport r = tracker.integrate(c, T, hyps);
    brep::save(tracker.world(), out);
    if (!state.empty()) tracker.save(state);
    json::writeFileAtomic(report, r.toJson().dump(1) + "\n");
    fmt::print("{} -> {} world faces: {} added, {} validated, {} removed, {} occluded; {} deleted ({:.1f} ms)\n",
               faces_before, tracker.world().faces().size(), r.changes.added.size(), r.changes.validated.size(),
               r.changes.removed.size(), r.changes.occluded.size(), r.update.deleted.size(), r.timings.total_ms);
    fmt::print("wrote {}\nwrote {}\n", out, report);
    if (!state.empty()) fmt::print("wrote {}\n", state);
    if (!png.empty()) {
      std::filesystem::create_directories(png);
      change::writeOverlayPng(r.changes, tracker.lastWorldProjection(), tracker.lastCurrentProjection(),
                              std::filesystem::path(png) / "overlay.png");
      fmt::print("wrote {}/overlay.png\n", png);
    }
  });
}

}  // namespace facet::app
