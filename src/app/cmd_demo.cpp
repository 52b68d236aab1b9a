// facet demo: builds the sample scene (objects on a table), validates it and writes JSON + PLY.
#include <fmt/format.h>

#include <filesystem>

#include "app/commands.hpp"
#include "facet/brep/io.hpp"
#include "facet/brep/shapes.hpp"
#include "facet/core/error.hpp"

namespace facet::app {

void addDemoCommand(CLI::App& app) {
  auto* demo = app.add_subcommand("demo", "Build the sample table scene, validate it, export JSON and PLY");
  static std::string out_dir = "out/demo";
  demo->add_option("--out", out_dir, "output folder")->capture_default_str();
  demo->callback([] {
    std::filesystem::create_directories(out_dir);
    const auto objects = brep::shapes::sampleObjects();
    const brep::BRep scene = brep::BRep::build(brep::shapes::tableScene(1.2, 0.8, objects));
    const auto violations = scene.validate();
    if (!violations.empty()) throw Error(fmt::format("sample scene is invalid: {}", violations.front().message));
    std::size_t twinned = 0;
    for (const auto& he : scene.halfedges()) twinned += he.twin != brep::kInvalid ? 1 : 0;
    const auto& table = scene.faces().front();
    fmt::print("sample scene: table {:.2f} m² with {} holes, {} objects, {} faces, {} edges, {} vertices\n",
               table.area_m2, table.holes.size(), objects.size(), scene.faces().size(), scene.numEdges(),
               scene.vertices().size());
    fmt::print("validate(): no violations; {} of {} half-edges have a twin; the table neighbours {} faces\n",
               twinned, scene.halfedges().size(), scene.neighbors(table.id).size());
    const auto json_path = std::filesystem::path(out_dir) / "sample_scene.json";
    const auto ply_path = std::filesystem::path(out_dir) / "sample_scene.ply";
    brep::save(scene, json_path);
    brep::exportPly(scene, ply_path);
    fmt::print("wrote {}\nwrote {}\n", json_path.string(), ply_path.string());
  });
}

}  // namespace facet::app
