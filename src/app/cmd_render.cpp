// facet render --world W.json --pose T.txt [--calib F] --out DIR [--cpu]
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>

#include "app/commands.hpp"
#include "core/image_io.hpp"
#include "facet/brep/io.hpp"
#include "facet/core/error.hpp"
#include "facet/recon/io.hpp"
#include "facet/gpu/projector.hpp"

namespace facet::app {

void writeProjectionPngs(const scene::Projection& p, const std::filesystem::path& dir) {
  const std::size_t n = p.face_id.size();
  std::vector<std::uint8_t> ids(3 * n, 0), valid(3 * n, 0);
  std::vector<std::uint16_t> depth(n, 0);
  float zmin = std::numeric_limits<float>::infinity(), zmax = 0;
  for (float z : p.depth_m) {
    if (std::isfinite(z)) {
      zmin = std::min(zmin, z);
      zmax = std::max(zmax, z);
    }
  }
  for (std::size_t k = 0; k < n; ++k) {
    if (p.face_id[k] == brep::kNoFace) continue;
    const auto c = brep::faceColor(p.face_id[k]);
    std::copy(c.begin(), c.end(), ids.begin() + static_cast<std::ptrdiff_t>(3 * k));
    // Near is bright; the full 16-bit range spans the depths in view.
    const float t = zmax > zmin ? (p.depth_m[k] - zmin) / (zmax - zmin) : 0.0f;
    depth[k] = static_cast<std::uint16_t>(std::lround(65535.0f * (1.0f - 0.8f * t)));
    std::array<std::uint8_t, 3> v{255, 255, 255};  // measurable
    if (p.flags[k] & scene::kStereoShadow) v = {40, 90, 230};
    if (p.flags[k] & scene::kGrazing) v = {240, 150, 20};
    if (p.flags[k] & scene::kOutOfRange) v = {200, 30, 30};
    if (p.flags[k] & scene::kTooSmall) v = {200, 40, 200};
    std::copy(v.begin(), v.end(), valid.begin() + static_cast<std::ptrdiff_t>(3 * k));
  }
  io::writePngRgb(dir / "face_id.png", p.width, p.height, ids);
  io::writePngGray16(dir / "depth.png", p.width, p.height, depth);
  io::writePngRgb(dir / "valid.png", p.width, p.height, valid);
}

void addRenderCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("render", "Project a B-Rep from a camera pose: face_id.png, depth.png, valid.png");
  static std::string world, pose, calib = "calib/ensenso_n10.json", out;
  static bool cpu = false;
  cmd->add_option("--world", world, "B-Rep JSON file (world frame)")->required();
  cmd->add_option("--pose", pose, "T_world_cam: 4 lines of 4 numbers")->required();
  cmd->add_option("--calib", calib, "sensor file (camera + limits)")->capture_default_str();
  cmd->add_option("--out", out, "output folder")->required();
  cmd->add_flag("--cpu", cpu, "use the CPU reference instead of Vulkan");
  cmd->callback([] {
    const brep::BRep b = brep::load(world);
    const Eigen::Isometry3d T = recon::loadPoseTxt(pose);
    const sensor::SensorConfig config = sensor::loadSensorConfig(calib);
    std::filesystem::create_directories(out);
    const auto t0 = std::chrono::steady_clock::now();
    const auto projector = gpu::makeProjector({.backend = cpu ? gpu::Backend::kCpu : gpu::Backend::kVulkan});
    const std::string device = projector->deviceName();
    const scene::Projection p = projector->project(b, config.camera, T, config.limits);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    writeProjectionPngs(p, out);
    std::size_t seen = 0, measurable = 0;
    for (std::size_t k = 0; k < p.face_id.size(); ++k) {
      seen += p.face_id[k] != brep::kNoFace ? 1 : 0;
      measurable += p.measurable(k) ? 1 : 0;
    }
    std::size_t faces_seen = 0;
    for (auto c : p.face_pixels) faces_seen += c > 0 ? 1 : 0;
    fmt::print(
        "rendered {} faces on {} ({} x {}, {:.1f} ms incl. setup): {} pixels show a face, {} measurable, "
        "{} faces measurable\n",
        b.faces().size(), device, p.width, p.height, ms, seen, measurable, faces_seen);
    fmt::print(
        "wrote {0}/face_id.png {0}/depth.png {0}/valid.png (valid: white measurable, red out of range, "
        "orange grazing, blue stereo shadow, magenta too small)\n",
        out);
  });
}

}  // namespace facet::app
