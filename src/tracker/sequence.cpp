// Recorded sequences: a folder of frames (depth PNG or PCD cloud + pose per frame) or a manifest.
#include "facet/tracker/sequence.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <regex>

#include "core/json_util.hpp"
#include "facet/core/error.hpp"
#include "facet/recon/io.hpp"

namespace facet::sequence {
namespace {

namespace fs = std::filesystem;

[[noreturn]] void refuse(const std::string& what) { throw Error(what, ErrorCode::kInvalidFile); }

// The frames of a folder by number: which of depth, cloud, colour and pose each has.
struct FrameFiles {
  fs::path depth, cloud, color, pose;
};

Sequence openFolder(const fs::path& dir) {
  static const std::regex kFrame(R"(frame-(\d+)\.(depth\.png|color\.png|pose\.txt|pcd))");
  std::map<std::uint64_t, FrameFiles> frames;
  std::map<std::uint64_t, std::string> stems;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    std::smatch m;
    if (!std::regex_match(name, m, kFrame)) continue;
    const std::uint64_t n = std::stoull(m[1].str());
    FrameFiles& f = frames[n];
    stems[n] = "frame-" + m[1].str();
    const std::string kind = m[2].str();
    (kind == "depth.png"   ? f.depth
     : kind == "color.png" ? f.color
     : kind == "pose.txt"  ? f.pose
                           : f.cloud) = entry.path();
  }
  Sequence seq;
  seq.root = dir;
  if (frames.empty()) {
    refuse(fmt::format("{}: no frames (frame-NNNNNN.depth.png or frame-NNNNNN.pcd, each with frame-NNNNNN.pose.txt)",
                       dir.string()));
  }
  for (const auto& [n, f] : frames) {
    const std::string& stem = stems[n];
    if (f.pose.empty()) {
      if (f.depth.empty() && f.cloud.empty()) continue;  // a colour image alone is not a view
      refuse(fmt::format("{}: has no pose file {}.pose.txt", (f.depth.empty() ? f.cloud : f.depth).string(),
                         (dir / stem).string()));
    }
    if (f.depth.empty() && f.cloud.empty()) {
      refuse(fmt::format("{}: has no depth image {}.depth.png nor cloud {}.pcd: the view is missing", f.pose.string(),
                         (dir / stem).string(), (dir / stem).string()));
    }
    if (!f.depth.empty() && !f.cloud.empty()) {
      refuse(fmt::format("{}: has both a depth image and a cloud; keep one", (dir / stem).string()));
    }
    View v;
    v.name = stem;
    v.depth = f.depth;
    v.cloud = f.cloud;
    v.color = f.color;
    v.pose_file = f.pose;
    v.T_world_cam = recon::loadPoseTxt(f.pose);
    seq.views.push_back(std::move(v));
  }
  if (seq.views.empty()) refuse(fmt::format("{}: no frame has a pose file", dir.string()));
  if (fs::exists(dir / "intrinsics.txt")) seq.intrinsics = dir / "intrinsics.txt";
  return seq;
}

Sequence openManifest(const fs::path& file) {
  const std::string ctx = file.string();
  const nlohmann::json j = json::readFile(file);
  json::expectKeys(j, {"intrinsics", "depth_scale_m", "views"}, ctx);
  const fs::path base = file.parent_path();
  Sequence seq;
  seq.root = file;
  if (auto it = j.find("intrinsics"); it != j.end()) {
    if (!it->is_string()) refuse(fmt::format("{}: 'intrinsics' must name a file", ctx));
    seq.intrinsics = base / it->get<std::string>();
  }
  if (j.contains("depth_scale_m")) {
    const double s = json::numberOr(j, "depth_scale_m", 0.0, ctx);
    if (!(s > 0) || !std::isfinite(s)) refuse(fmt::format("{}: 'depth_scale_m' must be a positive number", ctx));
    seq.depth_scale_m = s;
  }
  const nlohmann::json& views = json::field(j, "views", ctx);
  if (!views.is_array() || views.empty()) refuse(fmt::format("{}: 'views' must be a non-empty array", ctx));
  for (std::size_t k = 0; k < views.size(); ++k) {
    const std::string c = fmt::format("{}: views[{}]", ctx, k);
    const nlohmann::json& e = views[k];
    json::expectKeys(e, {"depth", "cloud", "pose", "color", "time_s"}, c);
    const auto path = [&](const char* key) -> fs::path {
      auto it = e.find(key);
      if (it == e.end()) return {};
      if (!it->is_string()) refuse(fmt::format("{}: '{}' must name a file", c, key));
      return base / it->get<std::string>();
    };
    View v;
    v.name = fmt::format("view {}", k + 1);
    v.depth = path("depth");
    v.cloud = path("cloud");
    v.color = path("color");
    if (v.depth.empty() == v.cloud.empty()) refuse(fmt::format("{}: give exactly one of 'depth' and 'cloud'", c));
    const nlohmann::json& pose = json::field(e, "pose", c);
    if (pose.is_string()) {
      v.pose_file = base / pose.get<std::string>();
      v.T_world_cam = recon::loadPoseTxt(v.pose_file);
    } else {
      v.T_world_cam = json::toPose(pose, c + ".pose");
    }
    if (e.contains("time_s")) {
      const double t = json::numberOr(e, "time_s", 0.0, c);
      if (!std::isfinite(t)) refuse(fmt::format("{}: 'time_s' must be a finite number", c));
      v.time_s = t;
    }
    seq.views.push_back(std::move(v));
  }
  return seq;
}

}  // namespace

Sequence open(const fs::path& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) return openFolder(path);
  if (!fs::exists(path, ec)) refuse(fmt::format("{}: no such sequence folder or manifest", path.string()));
  return openManifest(path);
}

recon::OrganizedCloud loadCloud(const View& view, const sensor::PinholeCamera& camera, double depth_scale_m) {
  if (!view.cloud.empty()) {
    recon::OrganizedCloud cloud = recon::loadPcd(view.cloud);
    if (cloud.width != camera.width || cloud.height != camera.height) {
      refuse(fmt::format("{}: the cloud is {} x {}, the camera {} x {}", view.cloud.string(), cloud.width, cloud.height,
                         camera.width, camera.height));
    }
    return cloud;
  }
  const recon::DepthImage16 img = recon::loadDepthPng(view.depth);
  if (img.width != camera.width || img.height != camera.height) {
    refuse(fmt::format("{}: the depth image is {} x {}, the camera {} x {} (intrinsics for another size?)",
                       view.depth.string(), img.width, img.height, camera.width, camera.height));
  }
  if (!(depth_scale_m > 0) || !std::isfinite(depth_scale_m)) {
    throw Error(fmt::format("{}: a depth image needs a positive depth scale (metres per unit), got {}",
                            view.depth.string(), depth_scale_m));
  }
  return recon::cloudFromDepth(img.data, img.width, img.height, camera, depth_scale_m);
}

std::pair<int, int> imageSize(const View& view) {
  if (!view.cloud.empty()) {
    const recon::OrganizedCloud cloud = recon::loadPcd(view.cloud);
    return {cloud.width, cloud.height};
  }
  const recon::DepthImage16 img = recon::loadDepthPng(view.depth);
  return {img.width, img.height};
}

}  // namespace facet::sequence
