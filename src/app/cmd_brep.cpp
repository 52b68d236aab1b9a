// facet brep validate FILE | facet brep export FILE [--ply OUT] [--obj OUT] [--stl OUT]
// | facet brep import MODEL.stl|.obj|.ply --out MODEL.json [--scale S | --units m|cm|mm]
//   [--angle-tol-deg D] [--distance-tol-mm D]: a closed CAD or scanned mesh to a database B-Rep
#include <fmt/format.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <string>

#include "app/commands.hpp"
#include "facet/brep/io.hpp"
#include "facet/brep/mesh_import.hpp"
#include "facet/core/error.hpp"

namespace facet::app {
namespace {

void addValidate(CLI::App* brep) {
  auto* validate = brep->add_subcommand("validate", "Check every invariant; exit 1 with a list when any fails");
  static std::string validate_file;
  validate->add_option("FILE", validate_file, "B-Rep JSON file")->required();
  validate->callback([] {
    std::vector<brep::Violation> violations;
    brep::BRep b;
    try {
      b = brep::load(validate_file);
    } catch (const Error& e) {
      throw e.withContext(fmt::format("{} is not a valid B-Rep", validate_file));
    }
    violations = b.validate();
    if (!violations.empty()) {
      std::string list;
      for (const auto& v : violations) list += fmt::format("\n  [{}] {}", brep::toString(v.kind), v.message);
      throw Error(fmt::format("{}: {} invariant(s) violated:{}", validate_file, violations.size(), list));
    }
    fmt::print("{}: valid B-Rep: {} faces, {} edges, {} vertices\n", validate_file, b.faces().size(), b.numEdges(),
               b.vertices().size());
  });
}

void addExport(CLI::App* brep) {
  auto* exp = brep->add_subcommand("export", "Export a B-Rep to PLY (per-face colours), OBJ and/or binary STL");
  static std::string export_file, ply, obj, stl;
  exp->add_option("FILE", export_file, "B-Rep JSON file")->required();
  exp->add_option("--ply", ply, "output PLY file");
  exp->add_option("--obj", obj, "output OBJ file");
  exp->add_option("--stl", stl, "output binary STL file (metres; `facet brep import` reads it back)");
  exp->callback([] {
    if (ply.empty() && obj.empty() && stl.empty()) {
      throw Error("brep export: give --ply OUT.ply, --obj OUT.obj and/or --stl OUT.stl");
    }
    const brep::BRep b = brep::load(export_file);
    if (!ply.empty()) {
      brep::exportPly(b, ply);
      fmt::print("wrote {} ({} faces)\n", ply, b.faces().size());
    }
    if (!obj.empty()) {
      brep::exportObj(b, obj);
      fmt::print("wrote {} ({} faces)\n", obj, b.faces().size());
    }
    if (!stl.empty()) {
      brep::exportStl(b, stl);
      fmt::print("wrote {} ({} faces)\n", stl, b.faces().size());
    }
  });
}

// 1204 → "1,204".
std::string grouped(std::size_t n) {
  const std::string digits = std::to_string(n);
  std::string out;
  for (std::size_t i = 0; i < digits.size(); ++i) {
    if (i > 0 && (digits.size() - i) % 3 == 0) out += ',';
    out += digits[i];
  }
  return out;
}

// What an imported model looks like against the database's conventions: its size (a model metres
// across, or smaller than a bolt head, was most likely read in the wrong units) and whether it stands
// on the plane z = 0.
void reportImport(const std::string& file, const std::string& out, const brep::BRep& b,
                  const brep::MeshImportStats& stats) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (const auto& v : b.vertices()) {
    lo = lo.cwiseMin(v.position);
    hi = hi.cwiseMax(v.position);
  }
  const Eigen::Vector3d size = hi - lo;
  std::size_t holes = 0;
  for (const auto& f : b.faces()) holes += f.holes.size();
  fmt::print("{}: {} triangles → {} planar faces ({} holes), extents {:.3f} × {:.3f} × {:.3f} m; wrote {}\n", file,
             grouped(stats.triangles), grouped(b.faces().size()), grouped(holes), size.x(), size.y(), size.z(), out);
  const double largest_m = size.maxCoeff();
  if (largest_m > 5.0 || largest_m < 0.005) {
    fmt::print(stderr,
               "warning: the model is {:.4g} m across: the units look wrong (facet works in metres); give the "
               "file's units with --units mm (or cm, m) or --scale S (metres per file unit)\n",
               largest_m);
  }
  if (std::abs(lo.z()) <= 1e-3) {
    fmt::print("{} rests on z = 0 (the database convention: a model stands on the plane z = 0, extending to +z)\n",
               out);
  } else {
    fmt::print(stderr,
               "warning: the lowest vertex lies at z = {:.4f} m, not 0: database models rest on the plane z = 0 and "
               "extend to +z; move the model in its source (CAD) so that it stands on z = 0\n",
               lo.z());
  }
}

void addImport(CLI::App* brep) {
  auto* imp = brep->add_subcommand(
      "import", "Turn a closed triangle mesh (STL, OBJ, PLY; CAD or scan) into a B-Rep for the object database");
  static std::string mesh_file, out, units;
  static double scale = 1.0;
  static double angle_tol_deg = brep::MeshImportParams{}.angle_tol_rad * 180.0 / std::numbers::pi;
  static double distance_tol_mm = brep::MeshImportParams{}.distance_tol_m * 1000.0;
  imp->add_option("MODEL", mesh_file, "mesh file: .stl (ASCII or binary), .obj or .ply")->required();
  imp->add_option("--out", out, "output B-Rep JSON file")->required();
  auto* scale_opt = imp->add_option("--scale", scale, "metres per file unit (default 1: the file is in metres)");
  auto* units_opt =
      imp->add_option("--units", units, "the file's units: m, cm or mm")->check(CLI::IsMember({"m", "cm", "mm"}));
  scale_opt->excludes(units_opt);
  imp->add_option("--angle-tol-deg", angle_tol_deg,
                  "largest angle between a triangle's normal and its face's for the triangle to join the face")
      ->capture_default_str();
  imp->add_option("--distance-tol-mm", distance_tol_mm,
                  "largest distance of a triangle's vertex from its face's plane for the triangle to join the face")
      ->capture_default_str();
  imp->callback([] {
    brep::MeshImportParams params;
    params.scale = units.empty() ? scale : units == "mm" ? 0.001 : units == "cm" ? 0.01 : 1.0;
    params.angle_tol_rad = angle_tol_deg * std::numbers::pi / 180.0;
    params.distance_tol_m = distance_tol_mm / 1000.0;
    brep::MeshImportStats stats;
    const brep::BRep b = brep::importMesh(mesh_file, params, &stats);
    brep::save(b, out);
    reportImport(mesh_file, out, b, stats);
  });
}

}  // namespace

void addBrepCommand(CLI::App& app) {
  auto* brep = app.add_subcommand("brep", "Inspect, export and import B-Rep files (JSON)");
  brep->require_subcommand(1);
  addValidate(brep);
  addExport(brep);
  addImport(brep);
}

}  // namespace facet::app
