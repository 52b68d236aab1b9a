// facet recognize --world W.json --objects DIR [--view C.json --pose T.txt] [--calib F | --intrinsics K --size WxH]
//                 [--table auto|none] --out H.json [--overlay O.png]
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <optional>

#include "app/commands.hpp"
#include "core/image_io.hpp"
#include "core/json_util.hpp"
#include "facet/brep/database.hpp"
#include "facet/brep/io.hpp"
#include "facet/core/error.hpp"
#include "facet/gpu/projector.hpp"
#include "facet/recog/recognizer.hpp"
#include "facet/recon/io.hpp"
#include "facet/sensor/camera.hpp"

namespace facet::app {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

brep::BRep loadValid(const std::string& path, const char* option) {
  if (!std::filesystem::is_regular_file(path)) {
    throw Error(fmt::format("{} {}: no such file", option, path), ErrorCode::kInvalidFile);
  }
  brep::BRep b = brep::load(path);
  if (const auto v = b.validate(); !v.empty()) {
    throw Error(
        fmt::format("{} {}: invalid B-Rep ({} violations), first: {}", option, path, v.size(), v.front().message),
        ErrorCode::kInvalidModel);
  }
  if (b.empty()) throw Error(fmt::format("{} {}: the B-Rep has no faces", option, path), ErrorCode::kInvalidModel);
  return b;
}

const brep::Face* workingSurface(const brep::BRep& world) {
  for (const auto& f : world.faces()) {
    if (f.working_surface) return &f;
  }
  return nullptr;
}

// Yaw of the model's x axis about the table normal `up`, from the world x axis projected into the
// table plane (world y where x is nearly vertical): the usual yaw when the table is z = 0.
double yawDeg(const Eigen::Isometry3d& T_world_model, const Eigen::Vector3d& up) {
  Eigen::Vector3d e1 = Eigen::Vector3d::UnitX() - up * up.x();
  if (e1.norm() < 0.1) e1 = Eigen::Vector3d::UnitY() - up * up.y();
  e1.normalize();
  const Eigen::Vector3d e2 = up.cross(e1);
  const Eigen::Vector3d x = T_world_model.linear().col(0);
  return std::atan2(x.dot(e2), x.dot(e1)) / kDeg;
}

// A camera above the world, looking down at 45° at its vertex centroid, far enough back that what
// stands on the working surface and the placed models fit the image (the whole world where nothing
// does: a table of 2 m would leave a 10 cm object a few pixels).
Eigen::Isometry3d overviewPose(const brep::BRep& world, const std::vector<brep::BRep>& placed,
                               const sensor::PinholeCamera& K, const Eigen::Vector3d& up) {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& v : world.vertices()) centroid += v.position;
  centroid /= static_cast<double>(std::max<std::size_t>(1, world.vertices().size()));
  double radius = 0.0;
  for (const auto& f : world.faces()) {
    if (f.working_surface) continue;
    for (const auto& p : world.loopPoints(f.outer)) radius = std::max(radius, (p - centroid).norm());
  }
  for (const auto& b : placed) {
    for (const auto& v : b.vertices()) radius = std::max(radius, (v.position - centroid).norm());
  }
  if (radius == 0.0) {
    for (const auto& v : world.vertices()) radius = std::max(radius, (v.position - centroid).norm());
  }
  radius = std::max(radius, 0.05);
  const double half_fov = std::min(std::atan(0.5 * K.width / K.fx), std::atan(0.5 * K.height / K.fy));
  const double distance = 1.2 * radius / std::sin(half_fov);
  // Look along +y of the table plane (world y when the table is z = 0), as pose_oblique does.
  Eigen::Vector3d forward = Eigen::Vector3d::UnitY() - up * up.y();
  if (forward.norm() < 0.1) forward = Eigen::Vector3d::UnitX() - up * up.x();
  forward.normalize();
  const Eigen::Vector3d eye = centroid + distance * (std::sqrt(0.5) * up - std::sqrt(0.5) * forward);
  return sensor::lookAt(eye, centroid);
}

// Distinct colours for the placed models, with a name for the legend.
struct Swatch {
  const char* name;
  std::array<std::uint8_t, 3> rgb;
};
constexpr std::array<Swatch, 10> kSwatches{{{"red", {230, 25, 75}},
                                            {"green", {60, 180, 75}},
                                            {"blue", {0, 130, 200}},
                                            {"orange", {245, 130, 48}},
                                            {"purple", {145, 30, 180}},
                                            {"cyan", {70, 240, 240}},
                                            {"magenta", {240, 50, 230}},
                                            {"lime", {210, 245, 60}},
                                            {"teal", {0, 128, 128}},
                                            {"brown", {170, 110, 40}}}};

// Per face 0..1: lit by a light above the camera's left shoulder, so neighbouring faces differ.
std::vector<double> faceShades(const brep::BRep& b, const Eigen::Isometry3d& T_world_cam) {
  const Eigen::Vector3d light = (T_world_cam.linear() * Eigen::Vector3d(-0.4, -0.8, -1.0)).normalized();
  std::vector<double> shade(b.faces().size(), 0.5);
  for (std::size_t i = 0; i < b.faces().size(); ++i) shade[i] = std::max(0.0, light.dot(b.faces()[i].plane.normal));
  return shade;
}

// Pixels whose right or lower neighbour shows another face: the face boundaries.
bool onBoundary(const scene::Projection& p, int i, int j) {
  const brep::FaceId id = p.face_id[p.index(i, j)];
  return (i + 1 < p.width && p.face_id[p.index(i + 1, j)] != id) ||
         (j + 1 < p.height && p.face_id[p.index(i, j + 1)] != id);
}

// The world in grey shades, each placed model in its own colour on top (the nearest model where
// they overlap), boundaries dark.
void writeOverlay(const std::filesystem::path& path, const brep::BRep& world, const std::vector<brep::BRep>& placed,
                  gpu::Projector& projector, const sensor::StereoCamera& camera, const Eigen::Isometry3d& T_world_cam) {
  // Wide limits: the picture shows every face in the image, measurable or not.
  sensor::SensorLimits limits;
  limits.range_min_m = 0.0;
  limits.range_max_m = 1e3;
  limits.incidence_max_rad = 89.9 * kDeg;
  limits.stereo_check = false;
  limits.min_face_pixels = 0;
  const scene::Projection pw = projector.project(world, camera, T_world_cam, limits);
  const std::size_t n = pw.face_id.size();
  std::vector<std::uint8_t> rgb(3 * n, 255);
  const std::vector<double> world_shade = faceShades(world, T_world_cam);
  for (int j = 0; j < pw.height; ++j) {
    for (int i = 0; i < pw.width; ++i) {
      const std::size_t k = pw.index(i, j);
      if (pw.face_id[k] == brep::kNoFace) continue;
      const brep::Index fi = world.findFace(pw.face_id[k]);
      double g =
          60.0 + 150.0 * world_shade[static_cast<std::size_t>(fi)] + static_cast<double>(pw.face_id[k] * 37 % 25);
      if (onBoundary(pw, i, j)) g *= 0.5;
      std::fill_n(rgb.begin() + static_cast<std::ptrdiff_t>(3 * k), 3,
                  static_cast<std::uint8_t>(std::clamp(g, 0.0, 255.0)));
    }
  }
  std::vector<float> model_depth(n, std::numeric_limits<float>::infinity());
  for (std::size_t r = 0; r < placed.size(); ++r) {
    const scene::Projection pm = projector.project(placed[r], camera, T_world_cam, limits);
    const std::vector<double> shade = faceShades(placed[r], T_world_cam);
    const auto& colour = kSwatches[r % kSwatches.size()].rgb;
    for (int j = 0; j < pm.height; ++j) {
      for (int i = 0; i < pm.width; ++i) {
        const std::size_t k = pm.index(i, j);
        if (pm.face_id[k] == brep::kNoFace || !(pm.depth_m[k] < model_depth[k])) continue;
        model_depth[k] = pm.depth_m[k];
        double s = 0.45 + 0.55 * shade[static_cast<std::size_t>(placed[r].findFace(pm.face_id[k]))];
        if (onBoundary(pm, i, j)) s *= 0.45;
        for (int c = 0; c < 3; ++c) {
          rgb[3 * k + static_cast<std::size_t>(c)] =
              static_cast<std::uint8_t>(std::clamp(s * colour[static_cast<std::size_t>(c)], 0.0, 255.0));
        }
      }
    }
  }
  io::writePngRgb(path, pw.width, pw.height, rgb);
}

// The object database of --objects: a folder with at least one model.
brep::ObjectDatabase loadDatabase(const std::string& objects) {
  if (!std::filesystem::is_directory(objects)) {
    throw Error(fmt::format("--objects {}: no such folder", objects), ErrorCode::kInvalidFile);
  }
  brep::ObjectDatabase db = brep::ObjectDatabase::load(objects);
  if (db.empty()) {
    throw Error(fmt::format("--objects {}: no object models in the folder (expected model B-Rep files *.json or an "
                            "index.json)",
                            objects),
                ErrorCode::kInvalidFile);
  }
  return db;
}

// The camera and limits: --intrinsics (nominal limits), --calib, or the nominal N10.
sensor::SensorConfig sensorConfig(const std::string& calib, const std::string& intrinsics, const std::string& size) {
  sensor::SensorConfig config = sensor::nominalEnsensoN10();
  if (!intrinsics.empty()) {
    config.camera = sensor::StereoCamera::rectified(readIntrinsics(intrinsics, size), config.camera.baseline_m());
  } else if (!calib.empty()) {
    config = sensor::loadSensorConfig(calib);
  }
  return config;
}

// One line for the scene, then one per hypothesis with its overlay colour.
void printRecognitions(const std::vector<recog::Recognition>& found, const brep::BRep& w,
                       const brep::ObjectDatabase& db, const brep::Face* surface, bool table_off,
                       const std::string& view, const Eigen::Vector3d& up) {
  const std::string table_text = table_off            ? "none (--table none)"
                                 : surface != nullptr ? fmt::format("face {} (working surface)", surface->id)
                                                      : "none (no working-surface face)";
  fmt::print("{} scene faces, {} models, table: {}, view: {}\n", w.faces().size(), db.size(), table_text,
             view.empty() ? "none" : view);
  for (std::size_t r = 0; r < found.size(); ++r) {
    const recog::Recognition& rec = found[r];
    const Eigen::Vector3d p_mm = 1000.0 * rec.hypothesis.T_world_model.translation();
    fmt::print(
        "#{} {}: at ({:.0f}, {:.0f}, {:.0f}) mm, yaw {:.1f} deg, coverage {:.0f} %, {} model faces, explained "
        "faces [{}], overlay {}\n",
        rec.hypothesis.id, rec.hypothesis.model, p_mm.x(), p_mm.y(), p_mm.z(), yawDeg(rec.hypothesis.T_world_model, up),
        100.0 * rec.score.coverage, rec.score.explained_model_faces, fmt::join(rec.explained_faces, " "),
        kSwatches[r % kSwatches.size()].name);
  }
}

}  // namespace

void addRecognizeCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("recognize",
                                 "Recognise database objects in a world B-Rep: hypotheses (model, pose) "
                                 "that `facet update --hypotheses` reads");
  static std::string world, objects, view, pose, calib, intrinsics, size, table = "auto", out, overlay;
  cmd->add_option("--world", world, "scene B-Rep JSON (world frame)")->required();
  cmd->add_option("--objects", objects, "object database folder (model B-Reps, file stem = name; e.g. data/objects)")
      ->required();
  auto* view_opt =
      cmd->add_option("--view", view, "current view B-Rep JSON (world frame): enables the see-through check");
  auto* pose_opt = cmd->add_option("--pose", pose, "T_world_cam of the view: 4 lines of 4 numbers");
  view_opt->needs(pose_opt);
  pose_opt->needs(view_opt);
  auto* calib_opt =
      cmd->add_option("--calib", calib, "sensor file (camera + limits); default: the nominal ENSENSO N10");
  auto* k_opt = cmd->add_option("--intrinsics", intrinsics, "3 x 3 matrix K in a text file (nominal limits)");
  auto* size_opt = cmd->add_option("--size", size, "image size WxH with --intrinsics");
  k_opt->excludes(calib_opt);
  k_opt->needs(size_opt);
  size_opt->needs(k_opt);
  cmd->add_option("--table", table, "working surface prior: auto (the world's working-surface face) or none")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "none"}));
  cmd->add_option("--out", out, "hypotheses JSON to write")->required();
  cmd->add_option("--overlay", overlay, "overlay PNG (default: <out stem>_overlay.png next to --out)");
  cmd->callback([] {
    const brep::BRep w = loadValid(world, "--world");
    const brep::ObjectDatabase db = loadDatabase(objects);
    const sensor::SensorConfig config = sensorConfig(calib, intrinsics, size);

    recog::RecognizerParams params;
    params.use_table = table != "none";
    const brep::Face* surface = workingSurface(w);
    const Eigen::Vector3d up =
        params.use_table && surface != nullptr ? surface->plane.normal : Eigen::Vector3d::UnitZ();

    const auto projector = gpu::makeProjector({.cpu_fallback = true});
    std::optional<brep::BRep> current;
    scene::Projection current_projection;
    std::optional<recog::ViewEvidence> evidence;
    Eigen::Isometry3d T_world_cam = Eigen::Isometry3d::Identity();
    if (!view.empty()) {
      current = loadValid(view, "--view");
      T_world_cam = recon::loadPoseTxt(pose);
      current_projection = projector->project(*current, config.camera, T_world_cam, config.limits);
      evidence =
          recog::ViewEvidence{.current = &current_projection, .camera = config.camera.left, .T_world_cam = T_world_cam};
    }

    const recog::Recognizer recognizer(db, params);
    const auto t0 = std::chrono::steady_clock::now();
    const std::vector<recog::Recognition> found =
        recognizer.recognize(w, std::nullopt, evidence ? &*evidence : nullptr);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();

    const std::filesystem::path out_path(out);
    if (out_path.has_parent_path()) std::filesystem::create_directories(out_path.parent_path());
    json::writeFileAtomic(out_path, recog::recognitionsToJson(found).dump(1) + "\n");
    const std::filesystem::path overlay_path =
        overlay.empty() ? out_path.parent_path() / (out_path.stem().string() + "_overlay.png")
                        : std::filesystem::path(overlay);
    if (overlay_path.has_parent_path()) std::filesystem::create_directories(overlay_path.parent_path());
    std::vector<brep::BRep> placed;
    for (const auto& r : found)
      placed.push_back(db.at(r.hypothesis.model).brep.transformed(r.hypothesis.T_world_model));
    if (view.empty()) T_world_cam = overviewPose(w, placed, config.camera.left, up);
    writeOverlay(overlay_path, w, placed, *projector, config.camera, T_world_cam);

    printRecognitions(found, w, db, surface, !params.use_table, view, up);
    fmt::print("{} hypotheses in {:.1f} ms ({})\n", found.size(), ms, projector->deviceName());
    fmt::print("wrote {}\nwrote {} (world grey, each hypothesis in its colour)\n", out_path.string(),
               overlay_path.string());
  });
}

}  // namespace facet::app
