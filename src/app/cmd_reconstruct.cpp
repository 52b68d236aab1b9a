// facet reconstruct: one view (PCD cloud, or depth PNG + intrinsics) → B-Rep JSON (+ segment picture).
#include <fmt/format.h>

#include <filesystem>
#include <optional>

#include "app/commands.hpp"
#include "core/json_util.hpp"
#include "facet/recon/params_json.hpp"
#include "facet/brep/io.hpp"
#include "facet/core/error.hpp"
#include "facet/recon/io.hpp"
#include "facet/recon/reconstruct.hpp"

namespace facet::app {

recon::OrganizedCloud loadViewCloud(const std::string& cloud, const std::string& depth, const std::string& intrinsics,
                                    double depth_scale_m, const char* who) {
  if (cloud.empty() == depth.empty()) {
    throw Error(fmt::format("{}: give either a CLOUD.pcd or --depth D.png (with --intrinsics and --depth-scale)", who));
  }
  if (!cloud.empty()) return recon::loadPcd(cloud);
  if (intrinsics.empty()) throw Error(fmt::format("{}: --depth needs --intrinsics K", who));
  if (!(depth_scale_m > 0))
    throw Error(fmt::format("{}: --depth needs a positive --depth-scale (metres per unit)", who));
  const recon::DepthImage16 img = recon::loadDepthPng(depth);
  return recon::cloudFromDepth(img.data, img.width, img.height, recon::loadIntrinsics(intrinsics), depth_scale_m);
}

void addReconstructCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "reconstruct", "Reconstruct a B-Rep from one view: CLOUD.pcd, or --depth D.png --intrinsics K --depth-scale S");
  struct Options {
    std::string cloud, depth, intrinsics, pose, table, out, png_dir, params_file;
    double depth_scale_m = 0.0;
    double sigma_k_per_m = recon::SegmentationParams{}.sigma_k_per_m;
  };
  static Options o;
  cmd->add_option("cloud", o.cloud, "organized point cloud (PCD, camera frame, metres)");
  cmd->add_option("--depth", o.depth, "16-bit depth PNG (instead of a cloud)");
  cmd->add_option("--intrinsics", o.intrinsics, "3 x 3 matrix K in a text file, or a JSON file with K or fx/fy/cx/cy");
  cmd->add_option("--depth-scale", o.depth_scale_m, "metres per depth unit (0.001 for mm, 0.0001 for 0.1 mm)");
  cmd->add_option("--pose", o.pose,
                  "T_world_cam as four lines of four numbers; the B-Rep is then written in the world frame");
  cmd->add_option("--table", o.table, "table config JSON (plane and extent, world frame) to flag the working surface");
  cmd->add_option("--out", o.out, "B-Rep JSON to write")->required();
  cmd->add_option("--png", o.png_dir, "folder for a PNG of the segments over the depth image");
  cmd->add_option("--params", o.params_file,
                  "reconstruction parameters JSON (recon::paramsToJson's document, any field optional)");
  cmd->add_option("--sigma-k", o.sigma_k_per_m, "depth noise growth: sigma(z) = sigma_min + k z^2 (1/m)")
      ->capture_default_str();
  cmd->callback([] {
    const recon::OrganizedCloud cloud = loadViewCloud(o.cloud, o.depth, o.intrinsics, o.depth_scale_m, "reconstruct");
    std::optional<Eigen::Isometry3d> T_world_cam;
    if (!o.pose.empty()) T_world_cam = recon::loadPoseTxt(o.pose);
    std::optional<recon::TableConfig> table;
    if (!o.table.empty()) table = recon::loadTableConfig(o.table);
    recon::ReconstructParams params;
    if (!o.params_file.empty()) params = recon::loadParams(o.params_file);
    if (o.sigma_k_per_m != recon::SegmentationParams{}.sigma_k_per_m)
      params.segmentation.sigma_k_per_m = o.sigma_k_per_m;
    const recon::ReconstructResult r = recon::reconstruct(cloud, params, table, T_world_cam);
    std::size_t with_neighbour = 0, working = 0;
    for (const auto& s : r.stats) {
      with_neighbour += s.neighbours > 0 ? 1 : 0;
      working += s.working_surface ? 1 : 0;
    }
    fmt::print(
        "reconstruct: {} x {} cloud -> {} faces ({} with neighbours, {} working surface), {} edges; "
        "dropped {} small, {} invalid; coverage {:.1f} % of {} measured pixels ({} holes bridged); {:.1f} ms "
        "segmentation + "
        "{:.1f} ms faces; frame: {}\n",
        cloud.width, cloud.height, r.brep.faces().size(), with_neighbour, working, r.brep.numEdges(), r.dropped_small,
        r.dropped_invalid, 100.0 * r.coverage, r.measured_px, r.bridged_px, r.segment_ms, r.faces_ms,
        T_world_cam ? "world" : "camera");
    for (const auto& s : r.stats) {
      const auto& f = r.brep.face(s.id);
      fmt::print(
          "  face {:3}: {:7} px  area {:.4f} m2  rms {:.2f} mm  depth {:.2f} m  n=({:+.3f} {:+.3f} {:+.3f})  "
          "{} neighbours{}\n",
          s.id, s.pixel_count, f.area_m2, 1e3 * s.rms_m, s.mean_depth_m, f.plane.normal.x(), f.plane.normal.y(),
          f.plane.normal.z(), s.neighbours, s.working_surface ? "  [working surface]" : "");
    }
    const auto violations = r.brep.validate();
    if (!violations.empty()) throw Error(fmt::format("reconstruct: B-Rep is invalid: {}", violations.front().message));
    const std::filesystem::path out(o.out);
    if (out.has_parent_path()) std::filesystem::create_directories(out.parent_path());
    brep::save(r.brep, out);
    fmt::print("validate(): no violations\nwrote {}\n", out.string());
    if (!o.png_dir.empty()) {
      std::filesystem::create_directories(o.png_dir);
      const auto png = std::filesystem::path(o.png_dir) / (out.stem().string() + "_segments.png");
      recon::saveSegmentsPng(cloud, r, png);
      fmt::print("wrote {}\n", png.string());
    }
  });
}

}  // namespace facet::app
