// facet classify --world W.json --current C.json --pose T.txt [--calib F | --intrinsics K --size WxH]
//                [--cloud V.pcd | --depth V.png --depth-scale S] [--params P.json]
//                [--registration on|off] [--registration-params R.json] --out DIR
#include <fmt/format.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <vector>

#include "app/commands.hpp"
#include "core/image_io.hpp"
#include "core/json_util.hpp"
#include "facet/brep/io.hpp"
#include "facet/change/change.hpp"
#include "facet/change/params_json.hpp"
#include "facet/core/error.hpp"
#include "facet/recon/io.hpp"
#include "facet/gpu/projector.hpp"
#include "facet/registration/registration.hpp"

namespace facet::app {

void addClassifyCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("classify", "Classify faces of W and C into added / validated / removed / occluded");
  static std::string world, current, pose, calib = "calib/ensenso_n10.json", intrinsics, size, params, out;
  static std::string cloud, depth;
  static double depth_scale_m = 0.0;
  cmd->add_option("--world", world, "world model B-Rep JSON (world frame)")->required();
  cmd->add_option("--current", current, "current view B-Rep JSON (world frame)")->required();
  cmd->add_option("--pose", pose, "T_world_cam: 4 lines of 4 numbers")->required();
  auto* calib_opt = cmd->add_option("--calib", calib, "sensor file (camera + limits)")->capture_default_str();
  auto* k_opt = cmd->add_option("--intrinsics", intrinsics, "3 x 3 matrix K in a text file (nominal limits)");
  cmd->add_option("--size", size, "image size WxH with --intrinsics");
  k_opt->excludes(calib_opt);
  cmd->add_option("--cloud", cloud,
                  "the view's organized cloud (PCD, camera frame) that C was reconstructed from: the world faces' "
                  "evidence then reads its depth, not C's faces");
  cmd->add_option("--depth", depth, "the same as a 16-bit depth PNG (with --intrinsics and --depth-scale)");
  cmd->add_option("--depth-scale", depth_scale_m, "metres per unit of --depth (0.001 for mm, 0.0001 for 0.1 mm)");
  cmd->add_option("--params", params, "change parameters JSON (eta, phi)");
  cmd->add_option("--out", out, "output folder")->required();
  static RegistrationOptions reg;
  addRegistrationOptions(cmd, reg);
  cmd->callback([] {
    const brep::BRep w = brep::load(world);
    const brep::BRep reported = brep::load(current);
    const Eigen::Isometry3d T_reported = recon::loadPoseTxt(pose);
    // The view is registered to the world first (as the tracker does); one that fits only far off is refused.
    const registration::RegistrationResult r = registration::registerView(w, reported, T_reported, reg.params());
    if (r.refused) {
      throw Error(
          fmt::format("classify: registration refused the view: {} (--registration off classifies at the given pose)",
                      *r.refused),
          ErrorCode::kRefused);
    }
    if (r.used) {
      fmt::print(
          "registration: camera corrected by {:.2f} mm / {:.3f}° (1σ {:.2f} mm / {:.3f}°); {} of {} current faces lie "
          "on the world\n",
          r.translation_m * 1e3, r.rotation_deg, r.sigma.tail<3>().norm() * 1e3,
          r.sigma.head<3>().norm() * 180.0 / std::numbers::pi, r.matched_faces, r.current_faces);
    }
    const brep::BRep c =
        r.correction.matrix() == Eigen::Matrix4d::Identity() ? reported : reported.transformed(r.correction);
    const Eigen::Isometry3d T = r.T_world_cam;
    const sensor::SensorConfig config =
        sensorFromOptions(intrinsics.empty() ? calib : "", intrinsics, size, "classify");
    const change::ChangeParams p = params.empty() ? change::ChangeParams{} : change::loadParams(params);
    const auto projector = gpu::makeProjector();
    const auto [pw, pc] = projector->projectPair(w, c, config.camera, T, config.limits);
    // The view's measured depth, when given: camera z per pixel of the camera's grid.
    std::vector<float> measured;
    if (!cloud.empty() || !depth.empty()) {
      const recon::OrganizedCloud view = loadViewCloud(cloud, depth, intrinsics, depth_scale_m, "classify");
      if (view.width != pw.width || view.height != pw.height) {
        throw Error(fmt::format("classify: the view's cloud is {} x {}, the camera {} x {}", view.width, view.height,
                                pw.width, pw.height));
      }
      recon::depthOf(view, measured);
    }
    change::ChangeDetector detector(p);
    change::ChangeSet changes;
    detector.classify(w, c, pw, pc, measured, changes);
    std::filesystem::create_directories(out);
    const auto json_path = std::filesystem::path(out) / "changes.json";
    const auto png_path = std::filesystem::path(out) / "overlay.png";
    nlohmann::json doc = changes.toJson();
    doc["registration"] = r.toJson();
    json::writeFileAtomic(json_path, doc.dump(1) + "\n");
    change::writeOverlayPng(changes, pw, pc, png_path);
    fmt::print(
        "{} world faces, {} current faces on {}: {} added, {} validated, {} removed, {} occluded "
        "({} current faces explained by the world)\n",
        w.faces().size(), c.faces().size(), projector->deviceName(), changes.added.size(), changes.validated.size(),
        changes.removed.size(), changes.occluded.size(), changes.explained.size());
    fmt::print(
        "wrote {}\nwrote {} (validated green, added blue, removed red, occluded dark grey, explained light "
        "grey, face boundaries dark)\n",
        json_path.string(), png_path.string());
  });
}

}  // namespace facet::app
